"""The life of a command's process: its command line, its end on SIGTERM, and which pids live.

Every command of the project (``python -m sfaloc.world.dataset``, ``...artefact.runbook``,
``...artefact.report``, ``...artefact.student``, the tools) parses with :class:`ArgumentParser`
and turns SIGTERM (a cancelled CI job, ``timeout``, ``make`` stopped) into an exception with
:func:`exit_on_sigterm`, so that ``finally`` blocks and context managers remove their temporary
files and folders before the process ends with status 143.
"""
from __future__ import annotations

import argparse
import contextlib
import os
import signal
from typing import Iterator


class ArgumentParser(argparse.ArgumentParser):
    """argparse, with the house's one-line errors: ``error: <what>; see <prog> --help`` and exit 2
    (argparse prints its usage first)."""

    def error(self, message: str):
        self.exit(2, f"error: {message}; see {self.prog} --help\n")


class Terminated(SystemExit):
    """Raised by :func:`on_sigterm`: the process was asked to stop; exit status 143 (128 + 15)."""

    def __init__(self):
        super().__init__(128 + signal.SIGTERM)


_deferred = 0  # depth of sigterm_deferred() sections
_pending = False  # a SIGTERM came during one


def on_sigterm(signum, frame):
    """The SIGTERM handler :func:`exit_on_sigterm` installs: raise :class:`Terminated` (inside a
    :func:`sigterm_deferred` section: as the section ends); a second SIGTERM during the clean-up
    kills at once (the default action is put back first)."""
    global _pending
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if _deferred:
        _pending = True
        return
    raise Terminated()


@contextlib.contextmanager
def sigterm_deferred() -> Iterator[None]:
    """A section in which :func:`on_sigterm` must not raise: it notes the request, and
    :class:`Terminated` is raised as the section ends.

    For calls into a library that runs Python code of its own and takes an exception raised there
    for its own failure: Blender's operators end the process at once on one (no ``finally``, no
    message). Blocking the signal cannot do this: a render thread of the library receives it."""
    global _deferred, _pending
    _deferred += 1
    try:
        yield
    finally:
        _deferred -= 1
        if not _deferred and _pending:
            _pending = False
            raise Terminated()


def exit_on_sigterm():
    """Install :func:`on_sigterm` for SIGTERM (only possible in the main thread) and return the
    handler it replaced, for ``signal.signal(signal.SIGTERM, old)``."""
    return signal.signal(signal.SIGTERM, on_sigterm)


def pid_alive(pid: int) -> bool:
    """Whether process ``pid`` exists on this machine (one of another user's counts as alive)."""
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    except (OverflowError, ValueError):
        return False
    return True
