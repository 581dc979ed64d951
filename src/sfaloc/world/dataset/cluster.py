"""Rendering a dataset's views on a Dask cluster (``dask.distributed``) instead of in this process.

    python -m sfaloc.world.dataset --profile paper --workers 2          # a LocalCluster here
    python -m sfaloc.world.dataset --profile paper --scheduler tcp://host:8786   # a running cluster

What runs where:

* The **client** (this process) plans the dataset, hands out the views still missing in tasks of
  ``block`` contiguous views of one recording, and is the only writer of the journal
  (``omni/cNN/frames.json``), the recordings and the manifest; it writes in the same order and
  form as a serial render, so the dataset is byte-identical to one (``tests/world/test_cluster.py``).
* A **worker** process holds one :class:`~sfaloc.world.render.Renderer` (bpy has one scene per
  process): built for the first task of a dataset, kept for the next, its condition changed
  only when a task is of another recording. A lock keeps a worker started with more than one
  thread to one render at a time. Before its first render a worker checks that its code draws
  the same dataset (renderer version, plan hash) as the client's, so that a cluster running
  another checkout fails at once instead of mixing worlds.
* The images come back one of two ways (``shared_fs``): the worker sends the PNG bytes to the
  client, which writes them (the default with ``--scheduler``: the workers need not see the
  dataset folder; about 110 kB a paper view on the network, ``make bench``); or the worker
  writes the PNG into the dataset folder itself, atomically, and sends its checksum, which the
  client checks against the file it sees (the default with ``--workers``, where the workers share
  this machine's disk; a worker that cannot see the folder, or a file the client cannot see, is
  reported before any more is rendered, with the option that fixes it).

Faults: a worker that dies mid-task (killed, out of memory) loses nothing but that task, which
the scheduler gives to another worker (up to ``distributed.scheduler.allowed-failures`` times,
3 by default; then :class:`~sfaloc.world.dataset.spec.DatasetError`); its half-written PNG is a
temporary file, removed when the render ends. A scheduler that goes away stops the command
with a :class:`DatasetError` that says how many views are kept; the next run resumes from the
journal, with a cluster or without.
"""
from __future__ import annotations

import contextlib
import logging
import os
import shutil
import socket
import tempfile
import threading
from pathlib import Path
from typing import Iterator, Sequence

from sfaloc.world.dataset.spec import DatasetError, DatasetSpec, identity, make_plan
from sfaloc.world.dataset.store import write_bytes
from sfaloc.world.dataset.views import BLOCK, blocks, render_frames, render_top, spec_renderer

WORKER_WAIT_S = 120  # for the first worker to join it
#: How long the check before a render waits at most for the scheduler's port to answer (s; less
#: where ``distributed.comm.timeouts.connect`` says less): a scheduler that is up answers in
#: milliseconds, one just started within seconds; a dead address should not hold the command long.
CONNECT_TIMEOUT_S = 10.0
#: A local cluster has at most this many worker processes per core this process may use: each is
#: a Blender of its own (~0.4 GB), and more than the cores only compete for them.
MAX_WORKERS_PER_CORE = 2
#: The address forms of a Dask scheduler (``tcp://HOST:PORT``; ``HOST:PORT`` means tcp).
SCHEDULER_PROTOCOLS = ("tcp", "tls")


def _distributed():
    try:
        import distributed
    except ImportError as err:  # pragma: no cover - depends on the environment
        raise ImportError(f"rendering on a Dask cluster needs dask.distributed, which is not importable here "
                          f"({err}); run `make venv` (installs it from requirements.lock) and use "
                          ".venv/bin/python") from err
    return distributed


def check_workers(workers) -> int:
    """``workers`` (the number of a local cluster's worker processes), or ValueError naming
    ``--workers`` when it is not an integer in 1..:data:`MAX_WORKERS_PER_CORE` x the usable cores."""
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"--workers must be at least 1, got {workers!r}")
    cores = usable_cores()
    most = MAX_WORKERS_PER_CORE * cores
    if workers > most:
        raise ValueError(f"--workers {workers} is more than {MAX_WORKERS_PER_CORE} per core this process may use "
                         f"({cores} cores): each worker is a Blender process, and more only compete for the cores; "
                         f"give --workers {most} or fewer, or --scheduler ADDRESS for a cluster of machines")
    return workers


def scheduler_address(address) -> tuple[str, int]:
    """(host, port) of a Dask scheduler's address, ``tcp://HOST:PORT`` (or ``tls://``, or
    ``HOST:PORT``); ValueError naming ``--scheduler`` and the form expected otherwise."""
    form = "give the scheduler's address, tcp://HOST:PORT (e.g. tcp://127.0.0.1:8786)"
    if not isinstance(address, str) or not address.strip():
        raise ValueError(f"--scheduler {address!r}: no address; {form}")
    protocol, sep, rest = address.strip().partition("://")
    if not sep:
        protocol, rest = "tcp", address.strip()
    if protocol not in SCHEDULER_PROTOCOLS:
        raise ValueError(f"--scheduler {address!r}: {protocol}:// is not a Dask scheduler's protocol (the "
                         f"dashboard's http:// address is not the scheduler's); {form}")
    host, colon, port = rest.rpartition(":")
    host = host[1:-1] if host.startswith("[") and host.endswith("]") else host  # [::1]:8786
    if not colon or not host or "/" in rest:
        raise ValueError(f"--scheduler {address!r}: not HOST:PORT; {form}")
    if not port.isdigit() or not 1 <= int(port) <= 65535:
        raise ValueError(f"--scheduler {address!r}: the port {port!r} is not a number in 1..65535; {form}")
    return host, int(port)


def _unreachable(scheduler: str, why: str) -> DatasetError:
    return DatasetError(f"cannot reach the Dask scheduler at {scheduler!r} ({why}). Start one "
                        "(`dask scheduler`, then `dask worker ADDRESS --nthreads 1` on each machine; "
                        "docs/cluster.md), check the address, or leave --scheduler out to render here")


def check_scheduler(scheduler: str, timeout: float | None = None) -> None:
    """Check, before anything is written, that ``scheduler`` is a scheduler's address
    (:func:`scheduler_address`: ValueError) and that its port accepts a connection within
    ``timeout`` seconds (default :data:`CONNECT_TIMEOUT_S`, or Dask's connect timeout if
    shorter; a refused connection is tried again meanwhile: a scheduler may be starting), else
    DatasetError saying how to start one."""
    import time

    host, port = scheduler_address(scheduler)
    if timeout is None:
        from dask.config import get
        from dask.utils import parse_timedelta

        timeout = min(CONNECT_TIMEOUT_S, parse_timedelta(get("distributed.comm.timeouts.connect", "30s")))
    deadline = time.monotonic() + timeout
    while True:
        try:
            with socket.create_connection((host, port), timeout=max(0.1, deadline - time.monotonic())):
                return
        except socket.gaierror as err:
            raise _unreachable(scheduler, f"unknown host {host!r}: {err.strerror}") from None
        except ConnectionRefusedError as err:
            if time.monotonic() >= deadline:
                raise _unreachable(scheduler, f"{err.strerror} for {timeout:g} s") from None
            time.sleep(0.1)
        except OSError as err:  # timed out, no route
            raise _unreachable(scheduler, err.strerror or str(err) or type(err).__name__) from None


#: While :func:`one_local_cluster` is open: its worker count, the ExitStack that closes its
#: cluster, and the client (None until a dataset first needs the cluster).
_kept: dict = {}


@contextlib.contextmanager
def one_local_cluster(workers: int) -> Iterator[None]:
    """Inside the block every :func:`cluster_client` ``(workers=workers)`` uses one local cluster:
    started at the first call that needs one (none when nothing is rendered), closed when the
    block ends. For ``--all --workers N``: one cluster for every dataset of a profile, instead of
    a cluster (its workers each importing Blender) started and closed per dataset."""
    check_workers(workers)
    if _kept:
        raise RuntimeError("one_local_cluster is already open")
    with contextlib.ExitStack() as stack:
        _kept.update(workers=workers, stack=stack, client=None)
        try:
            yield
        finally:
            _kept.clear()


@contextlib.contextmanager
def cluster_client(workers: int | None = None, scheduler: str | None = None) -> Iterator[object]:
    """A ``distributed.Client``: of a new ``LocalCluster`` of ``workers`` single-threaded worker
    processes (closed again on exit, or at the end of :func:`one_local_cluster` when one is open
    for ``workers``), or of the running scheduler at ``scheduler`` (``tcp://host:8786``; the
    cluster is left running). Prints the dashboard's address. DatasetError when the scheduler
    cannot be reached or no worker joins it."""
    if (workers is None) == (scheduler is None):
        raise ValueError("give workers=N (a local cluster) or scheduler=ADDRESS, one of them")
    if scheduler is None and _kept.get("workers") == workers:
        if _kept["client"] is None:
            _kept["client"] = _kept["stack"].enter_context(_quiet_client(workers, None))
        yield _kept["client"]
        return
    with _quiet_client(workers, scheduler) as client:
        yield client


@contextlib.contextmanager
def _quiet_client(workers: int | None, scheduler: str | None) -> Iterator[object]:
    """:func:`cluster_client`'s client, its reconnection tracebacks not logged; closed on exit."""
    distributed = _distributed()
    cluster = None
    scratch = None
    if scheduler is None:
        check_workers(workers)
        # Dask's scheduler and workers keep their scratch space (lock files, spilled data) in a
        # folder of their own, removed with the cluster, instead of a dask-scratch-space/ left behind.
        import dask

        scratch = tempfile.mkdtemp(prefix="sfaloc-dask-")
        try:
            with dask.config.set({"temporary-directory": scratch}):
                # one task at a time per process: bpy has one scene per process
                cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                                   local_directory=scratch)
        except BaseException:
            shutil.rmtree(scratch, ignore_errors=True)
            raise
        client = distributed.Client(cluster)
        print(f"Dask: a local cluster of {workers} worker process(es); dashboard {client.dashboard_link}", flush=True)
    else:
        try:
            client = distributed.Client(scheduler)  # waits distributed.comm.timeouts.connect (30 s)
        except (OSError, TimeoutError) as err:
            raise _unreachable(scheduler, str(err)) from None
        print(f"Dask: scheduler {scheduler}; dashboard {client.dashboard_link}", flush=True)
        try:
            client.wait_for_workers(1, timeout=WORKER_WAIT_S)
        except (TimeoutError, OSError):
            client.close()
            raise DatasetError(f"no Dask worker joined the scheduler at {scheduler!r} within {WORKER_WAIT_S} s; "
                               f"start one on each machine: dask worker {scheduler} --nthreads 1") from None
    # The client logs a traceback of its attempts to reconnect when the scheduler is gone; the
    # command says that in one line of its own (ClusterViews), so those records are not shown.
    client_log = logging.getLogger("distributed.client")
    level = client_log.level
    client_log.setLevel(logging.CRITICAL)
    try:
        yield client
    finally:
        with contextlib.suppress(Exception):
            client.close()
        if cluster is not None:
            with contextlib.suppress(Exception):
                cluster.close()
        if scratch is not None:
            shutil.rmtree(scratch, ignore_errors=True)
        client_log.setLevel(level)


# --- in a worker ---------------------------------------------------------------------------------

_held: dict = {}  # this worker process's renderer: {"key", "renderer", "routes", "conditions"}
_one_render = threading.Lock()


def _renderer_for(spec_dict: dict, ident: dict, threads: int) -> dict:
    """This process's renderer for the dataset ``spec_dict`` (built on first use, kept after)."""
    key = (repr(sorted(spec_dict.items())), threads)
    if _held.get("key") != key:
        if _held.get("renderer") is not None:
            _held.pop("renderer").close()
        _held.clear()
        spec = DatasetSpec.from_dict(spec_dict)
        if identity(spec) != ident:
            raise DatasetError(f"the Dask worker on {os.uname().nodename} (pid {os.getpid()}) runs code that draws "
                               "another dataset from the same parameters (another renderer version or plan): "
                               "install the same checkout of this project on every worker")
        scene, routes, conditions, _ = make_plan(spec)
        renderer = spec_renderer(spec, scene, threads or usable_cores())
        _held.update(key=key, renderer=renderer, routes=routes, conditions=conditions)
    return _held


def usable_cores() -> int:
    """The cores this process may use: its CPU affinity (what a batch queue such as SLURM grants),
    not the machine's count."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - no affinity on this platform
        return os.cpu_count() or 1


def render_block(spec_dict: dict, ident: dict, c: int, frames: list[int], threads: int,
                 folder: str | None) -> tuple[int, list[tuple[int, bytes | None, str]]]:
    """A task: render ``frames`` of recording ``c``. Returns ``(c, [(frame, png bytes or None,
    sha256), ...])``; with ``folder`` (a shared file system) the PNGs are written there
    (atomically) and not sent back. ``threads`` 0: as many Blender threads as this worker may use
    cores (:func:`usable_cores`)."""
    import hashlib
    import socket

    if folder is not None and not Path(folder).is_dir():  # the client made it: this worker does not see it
        raise DatasetError(
            f"the Dask worker on {socket.gethostname()} does not see the dataset folder {folder}: the workers do "
            "not share this machine's file system; pass --no-shared-fs (the workers then send the images back)")
    with _one_render:
        held = _renderer_for(spec_dict, ident, threads)
        out = []
        for f, data in render_frames(held["renderer"], c, held["conditions"][c], held["routes"][c], frames):
            if folder is None:
                out.append((f, data, hashlib.sha256(data).hexdigest()))
            else:
                out.append((f, None, write_bytes(Path(folder) / f"f{f:03d}.png", data)))
        return c, out


def top_view_task(spec_dict: dict, ident: dict, threads: int) -> tuple[bytes, tuple[float, ...]]:
    """A task: the dataset's top view as (PNG bytes, extent) (:func:`~sfaloc.world.dataset.views.render_top`)."""
    with _one_render:
        held = _renderer_for(spec_dict, ident, threads)
        return render_top(held["renderer"], held["conditions"])


# --- in the client -------------------------------------------------------------------------------

def _lost(client, err: BaseException, address: str) -> DatasetError:
    return DatasetError(f"lost the connection to the Dask scheduler{' at ' + address if address else ''} "
                        f"({type(err).__name__}); every view finished so far is kept in the journal: run the same "
                        "command again to resume (with a cluster, or without --workers/--scheduler to render here)")


class ClusterViews:
    """The views of one dataset rendered on ``client``'s cluster (see the module docstring).

    ``folder`` is the dataset folder the workers write into when ``shared_fs``; ``threads`` the
    Blender threads per worker (0: each worker's core count)."""

    def __init__(self, client, spec: DatasetSpec, folder: Path, threads: int, shared_fs: bool, block: int = BLOCK):
        self.client, self.spec, self.folder = client, spec, Path(folder)
        self.threads, self.shared_fs, self.block = int(threads), bool(shared_fs), block
        self._args = (spec.to_dict(), identity(spec))
        self._address = getattr(getattr(client, "scheduler", None), "address", "") or ""

    def top_view(self) -> tuple[bytes, tuple[float, ...]]:
        """(PNG bytes, extent) of the top view, rendered by a worker."""
        try:
            return self.client.submit(top_view_task, *self._args, self.threads, pure=False).result()
        except Exception as err:
            if self._is_lost(err):
                raise _lost(self.client, err, self._address) from None
            raise

    def views(self, todo: Sequence[tuple[int, int]]) -> Iterator[tuple[int, int, bytes]]:
        """(recording, frame, PNG bytes) of every view of ``todo``, in the order they finish. In
        the shared-file-system mode the PNG is already in place: its bytes are read back (and
        checked against the worker's checksum) for the journal."""
        import hashlib

        distributed = _distributed()
        futures = [self.client.submit(render_block, *self._args, c, frames, self.threads,
                                      str(self.folder / "omni" / f"c{c:02d}") if self.shared_fs else None,
                                      pure=False)
                   for c, frames in blocks(todo, self.block)]
        try:
            for future in distributed.as_completed(futures):
                c, done = future.result()
                for f, data, digest in done:
                    if data is None:
                        path = self.folder / "omni" / f"c{c:02d}" / f"f{f:03d}.png"
                        try:
                            data = path.read_bytes()
                        except FileNotFoundError:
                            raise DatasetError(
                                f"a Dask worker wrote {path}, but this machine does not see it: the workers do not "
                                "share the dataset folder's file system; pass --no-shared-fs (the workers then "
                                "send the images back)") from None
                        if hashlib.sha256(data).hexdigest() != digest:
                            raise DatasetError(f"{path} differs from what the worker wrote (another writer, or a "
                                               "file system that does not share the folder); run again")
                    yield c, f, data
        except distributed.KilledWorker as err:
            raise DatasetError(f"a render task killed every worker that ran it ({err}); look at the workers' logs "
                               "(out of memory?). The views finished so far are kept: the next run resumes") from None
        except Exception as err:
            if self._is_lost(err):
                raise _lost(self.client, err, self._address) from None
            raise  # a task's own error (e.g. a worker of another checkout: DatasetError), as it is
        finally:
            with contextlib.suppress(Exception):
                self.client.cancel(futures)

    def _is_lost(self, err: BaseException) -> bool:
        """Whether ``err`` means the scheduler is gone (not a task's own error, which may be an
        OSError too: a worker's full disk)."""
        distributed = _distributed()
        if isinstance(err, distributed.client.FutureCancelledError):
            return True
        return isinstance(err, (OSError, TimeoutError)) and self.client.status != "running"
