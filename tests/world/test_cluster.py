"""Rendering on a Dask cluster: byte-identical to a serial render, a worker killed mid-task, the
scheduler lost, and the command line's answers to bad cluster options."""
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from conftest import SESSION_SMALL  # tests/conftest.py: the session's small world
from sfaloc.world.dataset import DatasetError, DatasetSpec, generate_dataset
from sfaloc.world.dataset.views import blocks

distributed = pytest.importorskip("distributed")

# Three recordings (so that a worker changes condition between tasks) of 12 views: long enough
# (~2-4 s on two workers) for a worker to be killed while there is work left.
SMALL = DatasetSpec(**SESSION_SMALL)


def _files(folder: Path) -> dict:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def _journaled(folder: Path) -> int:
    total = 0
    for j in folder.glob("omni/c*/frames.json"):
        try:
            total += len(json.loads(j.read_text()))
        except ValueError:  # being replaced right now
            pass
    return total


@pytest.fixture(scope="module")
def serial(small_world):
    """The small dataset rendered in-process (the session's, tests/conftest.py): what every cluster
    render must equal."""
    assert small_world.spec == SMALL and small_world.path.name == "small"
    return _files(small_world.path)


@pytest.fixture(scope="module")
def cluster():
    """A LocalCluster of two single-threaded worker processes, each restarted by its nanny when killed."""
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cl:
        yield cl


def test_blocks_are_contiguous_views_of_one_recording():
    todo = [(0, 0), (0, 1), (0, 2), (0, 4), (1, 0), (1, 1), (1, 2)]
    assert blocks(todo, 2) == [(0, [0, 1]), (0, [2]), (0, [4]), (1, [0, 1]), (1, [2])]
    assert blocks([], 3) == []
    for bad in (0, -1, 2.5, True):
        with pytest.raises(ValueError, match="block"):
            blocks(todo, bad)


def test_a_worker_of_another_checkout_is_refused_before_it_renders():
    from sfaloc.world.dataset.cluster import _renderer_for
    from sfaloc.world.dataset.spec import identity

    ident = {**identity(SMALL), "render_version": -1}
    with pytest.raises(DatasetError, match="same checkout"):
        _renderer_for(SMALL.to_dict(), ident, 1)


@pytest.mark.slow
@pytest.mark.blender
def test_workers_that_send_the_images_back_give_the_same_bytes(serial, cluster, tmp_path):
    path = generate_dataset("small", SMALL, root=tmp_path, scheduler=cluster.scheduler_address, block=4,
                            shared_fs=False, show_progress=False)
    assert _files(path) == serial


@pytest.mark.slow
@pytest.mark.blender
def test_a_worker_killed_mid_task_loses_nothing(serial, cluster, tmp_path):
    outcome = {}

    def render():
        try:
            outcome["path"] = generate_dataset("small", SMALL, root=tmp_path, scheduler=cluster.scheduler_address,
                                               block=2, shared_fs=True, show_progress=False)
        except BaseException as err:  # reported by the assertion below
            outcome["error"] = err

    with distributed.Client(cluster) as client:
        thread = threading.Thread(target=render)
        thread.start()
        killed, deadline = None, time.time() + 120
        while killed is None and thread.is_alive() and time.time() < deadline:
            busy = [addr for addr, keys in client.processing().items()
                    if any(str(k).startswith("render_block") for k in keys)]
            if busy and _journaled(tmp_path / "small") >= 1:
                pid = client.run(os.getpid, workers=[busy[0]])[busy[0]]
                os.kill(pid, signal.SIGKILL)  # a worker in the middle of its task
                killed = pid
            time.sleep(0.02)
        thread.join(300)
    assert killed is not None, "the render ended before a worker could be killed"
    assert "error" not in outcome, outcome.get("error")
    assert _files(outcome["path"]) == serial  # the task was done again elsewhere, nothing half-written
    assert [p.name for p in outcome["path"].rglob(".*")] == []  # no temporary file of the killed write


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]



def _scheduler_and_worker(worker_prefix: list[str] = ()) -> tuple[str, subprocess.Popen, subprocess.Popen]:
    """(address, scheduler, worker): a ``dask scheduler`` process on a free local port and one
    single-threaded ``dask worker`` of it, started behind ``worker_prefix`` (a command that runs
    the rest); the caller kills both."""
    address = f"tcp://127.0.0.1:{_free_port()}"
    scheduler = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                                  "--port", address.rsplit(":", 1)[1], "--dashboard-address", ":0"],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    worker = subprocess.Popen([*worker_prefix, sys.executable, "-m", "distributed.cli.dask_worker", address,
                               "--nthreads", "1", "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return address, scheduler, worker


def _private_mounts_work() -> bool:
    """Whether this machine lets a process have its own mounts (a user and mount namespace)."""
    try:
        return subprocess.run(["unshare", "-rm", "true"], capture_output=True, timeout=10).returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        return False


@pytest.mark.slow
@pytest.mark.blender
@pytest.mark.skipif(not _private_mounts_work(), reason="needs unshare -rm (user and mount namespaces)")
def test_workers_that_do_not_share_the_folder_are_told_to_send_the_images_back(serial, tmp_path):
    """A worker with a file system of its own (here: a private, empty tmpfs over the dataset root,
    in a mount namespace) cannot write where the client reads: the shared-file-system mode stops
    with the option that fixes it, and that option renders the serial dataset byte for byte."""
    private = ["unshare", "-rm", "sh", "-c", f'mount -t tmpfs none "{tmp_path}" && exec "$@"', "sh"]
    address, scheduler, worker = _scheduler_and_worker(worker_prefix=private)
    try:
        with pytest.raises(DatasetError, match="does not see the dataset folder.*--no-shared-fs"):
            generate_dataset("small", SMALL, root=tmp_path, scheduler=address, shared_fs=True, block=4,
                             show_progress=False)
        assert _journaled(tmp_path / "small") == 0 and not list((tmp_path / "small" / "omni").rglob("*.png"))
        path = generate_dataset("small", SMALL, root=tmp_path, scheduler=address, shared_fs=False, block=4,
                                show_progress=False)
    finally:
        for p in (scheduler, worker):
            p.kill()
            p.wait()
    assert _files(path) == serial


@pytest.mark.slow
@pytest.mark.blender
def test_a_lost_scheduler_stops_with_a_clear_error_and_the_next_run_resumes(serial, tmp_path):
    address, scheduler, worker = _scheduler_and_worker()
    outcome = {}

    def render():
        try:
            generate_dataset("small", SMALL, root=tmp_path, scheduler=address, block=2, show_progress=False)
        except BaseException as err:
            outcome["error"] = err

    try:
        thread = threading.Thread(target=render)
        thread.start()
        deadline = time.time() + 120
        while thread.is_alive() and _journaled(tmp_path / "small") < 2 and time.time() < deadline:
            time.sleep(0.02)
        scheduler.kill()
        thread.join(120)
    finally:
        for p in (scheduler, worker):
            p.kill()
            p.wait()
    err = outcome.get("error")
    assert isinstance(err, DatasetError), err
    assert "lost the connection to the Dask scheduler" in str(err) and "resume" in str(err)
    kept = _journaled(tmp_path / "small")
    assert 2 <= kept < 36 and not (tmp_path / "small" / "manifest.json").exists()
    path = generate_dataset("small", SMALL, root=tmp_path, show_progress=False)  # resumes here, in-process
    assert _files(path) == serial


def _cli(*args, env=None):
    return subprocess.run([sys.executable, "-m", "sfaloc.world.dataset", *args], capture_output=True, text=True,
                          env={**os.environ, **(env or {})}, timeout=120)


@pytest.mark.parametrize("args, says", [
    (["--workers", "0"], "--workers must be at least 1"),
    (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "not both"),
    (["--workers", "2", "--block", "0"], "block must be an integer >= 1"),
])
def test_the_command_line_refuses_bad_cluster_options(args, says, tmp_path):
    done = _cli("--profile", "quick", *args, env={"SFALOC_DATA": str(tmp_path)})
    assert done.returncode == 2 and says in done.stderr and "Traceback" not in done.stderr, done.stderr
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_an_unreachable_scheduler_is_one_line_with_the_way_out(tmp_path):
    done = _cli("--profile", "quick", "--scheduler", f"tcp://127.0.0.1:{_free_port()}",
                env={"SFALOC_DATA": str(tmp_path), "DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "0.5s"})
    assert done.returncode == 2, done.stderr
    assert "cannot reach the Dask scheduler" in done.stderr and "dask scheduler" in done.stderr
    assert "Traceback" not in done.stderr


def test_only_a_lost_scheduler_is_reported_as_lost():
    from types import SimpleNamespace

    from sfaloc.world.dataset.cluster import ClusterViews

    views = ClusterViews.__new__(ClusterViews)
    views.client = SimpleNamespace(status="running")
    assert not views._is_lost(OSError(28, "No space left on device"))  # a worker's own error: passed on as it is
    assert not views._is_lost(ValueError("a bug"))
    assert views._is_lost(distributed.client.FutureCancelledError("k", "scheduler-connection-lost"))
    views.client.status = "closed"
    assert views._is_lost(OSError("connection refused"))


@pytest.mark.slow
@pytest.mark.blender
def test_every_dataset_of_a_profile_on_a_local_cluster_from_the_command_line(serial, tmp_path):
    """`--all --workers 2`: two local workers render the profile's main dataset and its other world,
    each byte for byte as a serial render makes it (the PNGs, journals, recordings, top view,
    manifest), on one cluster. (The tests above give the cluster other block sizes.)"""
    (tmp_path / "params").mkdir()
    small = ", ".join(f"{k}: {v}" for k, v in SMALL.to_dict().items() if k in ("seed", "n_conditions", "n_poses",
                                                                                "resolution", "spp"))
    (tmp_path / "params" / "mine.yaml").write_text(
        f"dataset: {{name: small, {small}}}\ndatasets:\n  other: {{seed: 4, n_conditions: 2, n_poses: 3, "
        "resolution: 96, spp: 1}\n")
    done = _cli("--profile", "mine", "--all", "--workers", "2",
                env={"SFALOC_PARAMS": str(tmp_path / "params"), "SFALOC_DATA": str(tmp_path / "data")})
    assert done.returncode == 0, done.stderr
    # one cluster for both datasets (it is started for the first and kept for the second)
    assert done.stdout.count("local cluster of 2 worker") == 1 and "dashboard http" in done.stdout
    assert _files(tmp_path / "data" / "small") == serial
    ref = tmp_path / "ref"
    generate_dataset("other", DatasetSpec(seed=4, n_conditions=2, n_poses=3, resolution=96, spp=1), root=ref,
                     show_progress=False)
    assert _files(tmp_path / "data" / "other") == _files(ref / "other")
    again = _cli("--profile", "mine", "--all", "--workers", "2",
                 env={"SFALOC_PARAMS": str(tmp_path / "params"), "SFALOC_DATA": str(tmp_path / "data")})
    assert again.returncode == 0 and "local cluster" not in again.stdout  # nothing to render: no cluster started
