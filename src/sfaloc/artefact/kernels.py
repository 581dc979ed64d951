"""A notebook kernel that dies while it starts is started once more, with a new kernel manager and
so new ports, instead of failing its notebook: for the runbook (papermill, ``make reproduce``) and,
as a pytest plugin (``-p sfaloc.artefact.kernels``), for ``make test``'s nbmake runs.

Why: jupyter_client picks a kernel's five TCP ports in the calling process (free at that moment)
and the kernel binds them about a second later. Two notebooks start side by side (``make
reproduce``'s two at a time, ``make test``'s two pytest workers), and another process may take one
of the ports in between; the kernel then stops with ZMQ's "Address already in use" before it
answers (seen once in a fresh clone's ``make test`` here, 2026-12-25). Only that failure ("Kernel
died before replying to kernel_info") is retried, once; a failing cell is never run again.
"""
from __future__ import annotations

from nbclient.client import NotebookClient
from nbclient.util import run_sync

_START_KERNEL = NotebookClient.async_start_new_kernel
_START_CLIENT = NotebookClient.async_start_new_kernel_client
DIED_STARTING = "Kernel died before replying to kernel_info"


async def _start_kernel(self, **kwargs) -> None:
    self._start_kwargs = kwargs  # the same options for a second start
    await _START_KERNEL(self, **kwargs)


async def _start_client(self):
    try:
        return await _START_CLIENT(self)
    except RuntimeError as err:
        if DIED_STARTING not in str(err):
            raise
        # nbclient has shut the dead kernel's manager down (km is None): a new one, new ports
        self.log.warning("the kernel died while it started (%s); starting it once more", err)
        self.create_kernel_manager()
        await _START_KERNEL(self, **getattr(self, "_start_kwargs", {}))
        return await _START_CLIENT(self)


#: NotebookClient's methods as :func:`install` sets them: the async ones (nbclient's own
#: execute, nbmake) and their sync wrappers (papermill's client calls those)
PATCHES = {"async_start_new_kernel": _start_kernel, "async_start_new_kernel_client": _start_client,
           "start_new_kernel": run_sync(_start_kernel), "start_new_kernel_client": run_sync(_start_client)}


def install() -> None:
    """Every NotebookClient of this process (papermill's and nbmake's included) retries so."""
    for name, fn in PATCHES.items():
        setattr(NotebookClient, name, fn)


def pytest_configure(config) -> None:
    """Loaded as a pytest plugin (``-p sfaloc.artefact.kernels``): the run's clients retry so."""
    install()
