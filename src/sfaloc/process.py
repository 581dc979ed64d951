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
import threading
from typing import Iterator


class ArgumentParser(argparse.ArgumentParser):
    """argparse, with the house's one-line errors: ``error: <what>; see <prog> --help`` and exit 2
    (argparse prints its usage first)."""

    def error(self, message: str):
        self.exit(2, f"error: {message}; see {self.prog} --help\n")


class Terminated(SystemExit):
    """Raised by :func:`on_sigterm`: the process was asked to stop; exit status 143 (128 + 15),
    or 130 (128 + 2) for Ctrl-C (SIGINT, handled the same way: :func:`exit_on_sigterm`)."""

    def __init__(self, signum: int = signal.SIGTERM):
        super().__init__(128 + int(signum))
        self.signum = int(signum)

    @property
    def how(self) -> str:
        """The stop in words, for the one line a command prints: ``"stopped by SIGTERM"``, ``"interrupted (Ctrl-C)"``."""
        return "interrupted (Ctrl-C)" if self.signum == signal.SIGINT else "stopped by SIGTERM"


_deferred = 0  # depth of sigterm_deferred() sections
_pending = 0  # the signal (SIGTERM or SIGINT) that came during one, 0: none


def on_sigterm(signum, frame):
    """The SIGTERM handler :func:`exit_on_sigterm` installs: raise :class:`Terminated` (inside a
    :func:`sigterm_deferred` section: as the section ends); a second SIGTERM during the clean-up
    kills at once (the default action is put back first)."""
    global _pending
    signal.signal(signum, signal.SIG_DFL)
    if _deferred:
        _pending = signum
        return
    raise Terminated(signum)


@contextlib.contextmanager
def sigterm_deferred() -> Iterator[None]:
    """A section in which :func:`on_sigterm` must not raise: it notes the request, and
    :class:`Terminated` is raised as the section ends.

    For calls into a library that runs Python code of its own and takes an exception raised there
    for its own failure: Blender's operators end the process at once on one (no ``finally``, no
    message). Blocking the signal cannot do this: a render thread of the library receives it.

    Only a section of the main thread defers: the handler runs there, so no other thread is ever
    interrupted by it, and a worker's section must not hold back the main thread's stop."""
    global _deferred, _pending
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _deferred += 1
    try:
        yield
    finally:
        _deferred -= 1
        if not _deferred and _pending:
            signum, _pending = _pending, False
            raise Terminated(signum)


_saved_sigint: list = []  # the SIGINT handlers exit_on_sigterm replaced, innermost last


def exit_on_sigterm():
    """Install :func:`on_sigterm` for SIGTERM and for SIGINT (Ctrl-C: the same clean stop, status
    130, instead of a traceback or a signal a library swallows; only possible in the main thread)
    and return the SIGTERM handler it replaced, for :func:`restore_signals`."""
    _saved_sigint.append(signal.signal(signal.SIGINT, on_sigterm))
    return signal.signal(signal.SIGTERM, on_sigterm)


def restore_signals(previous) -> None:
    """Put back the handlers :func:`exit_on_sigterm` replaced (``previous``: what it returned)."""
    signal.signal(signal.SIGTERM, previous)
    if _saved_sigint:
        signal.signal(signal.SIGINT, _saved_sigint.pop())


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
