"""A pytest plugin for `make test`'s notebook runs (nbmake, ``-p tests.nbmake_kernel_retry``):
a kernel that dies while it starts is started once more, with a new kernel manager and so new
ports, instead of failing its notebook.

Why: jupyter_client picks a kernel's five TCP ports in the test process (free at that moment)
and the kernel binds them about a second later. Two pytest workers start kernels side by side,
and another process may take one of the ports in between; the kernel then stops with ZMQ's
"Address already in use" before it answers, and nbmake reports an internal error for a notebook
that never ran (seen once in a fresh clone's `make test` here, 2026-12-25). Only that failure
("Kernel died before replying to kernel_info") is retried, once; a failing cell is never rerun.
"""
from __future__ import annotations

from nbclient.client import NotebookClient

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


PATCHES = {"async_start_new_kernel": _start_kernel, "async_start_new_kernel_client": _start_client}


def pytest_configure(config) -> None:
    """Loaded as a plugin (``-p``): every notebook client of the run retries so."""
    for name, fn in PATCHES.items():
        setattr(NotebookClient, name, fn)
