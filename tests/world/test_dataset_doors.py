"""The dataset command's doors against huge, hostile or unlucky input (issue 27): the estimate of
memory, disk and time made before any folder is claimed, a scheduler reached before anything is
written, bounded cluster options, a full disk, two renders of one folder, stale temporaries in a
complete dataset, and JSON records of the wrong shape."""
import errno
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from sfaloc import atomic
from sfaloc.world.dataset import DatasetSpec, generate_dataset, profile_spec
from sfaloc.world.dataset import budget
from sfaloc.world.dataset.generate import lock_file

TINY = DatasetSpec(seed=3, n_conditions=2, n_poses=3, resolution=96, spp=1)
TINY_YAML = "dataset: {name: tiny, seed: 3, n_conditions: 2, n_poses: 3, resolution: 96, spp: 1}\n"


def _files(folder: Path) -> dict:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def _env(tmp_path: Path, text: str = TINY_YAML) -> dict:
    (tmp_path / "params").mkdir(exist_ok=True)
    (tmp_path / "params" / "mine.yaml").write_text(text)
    return {"SFALOC_PARAMS": str(tmp_path / "params"), "SFALOC_DATA": str(tmp_path / "data"), "TQDM_DISABLE": "1"}


def _cli(*args, env=None, timeout=120):
    return subprocess.run([sys.executable, "-m", "sfaloc.world.dataset", *args], capture_output=True, text=True,
                          env={**os.environ, **(env or {})}, timeout=timeout)


def _one_error_line(proc, *culprits, code=2):
    err = proc.stderr.strip()
    assert proc.returncode == code, proc.stdout + proc.stderr
    assert "Traceback" not in err and len(err.splitlines()) == 1 and err.startswith("error: "), err
    for c in culprits:
        assert c in err, f"{c!r} not in: {err}"
    return err


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """One tiny dataset, rendered once for the module: (folder, its files)."""
    root = tmp_path_factory.mktemp("ref")
    generate_dataset("tiny", TINY, show_progress=False, root=root)
    return root / "tiny", _files(root / "tiny")


# --- 1. upper bounds, estimated before any folder is claimed ----------------------------------
@pytest.mark.parametrize("fields, culprits", [
    ("n_poses: 100000000", ("100000000 poses", "of memory", "available", "lower n_poses")),
    ("n_conditions: 100000", ("n_conditions 100000", "at most 1000")),
    ("spp: 100000000", ("100000000 spp", "to render here", "limit of 24 h", "--max-hours", "lower spp")),
    ("seed: 2147483648", ("seed 2147483648", "2**31 - 1", "0..2147483647")),
    ("seed: 1099511627776", ("seed 1099511627776", "Blender")),
    ("n_conditions: 1001", ("n_conditions 1001",)),
    ("resolution: 2048, n_poses: 20000000", ("of memory", "of disk")),
])
def test_a_spec_beyond_this_machine_is_refused_before_any_folder(tmp_path, fields, culprits):
    proc = _cli("--profile", "mine", env=_env(tmp_path, f"dataset: {{name: huge, {fields}}}\n"))
    _one_error_line(proc, *culprits)
    assert not (tmp_path / "data").exists()


@pytest.mark.parametrize("hours, culprits", [("0.0001", ("limit of 0.0001 h", "raise --max-hours")),
                                             ("-1", ("--max-hours must be a number of hours > 0",)),
                                             ("nan", ("--max-hours must be",))])
def test_the_time_limit_is_an_option(tmp_path, hours, culprits):
    proc = _cli("--profile", "mine", "--max-hours", hours, env=_env(tmp_path))
    _one_error_line(proc, *culprits)
    assert not (tmp_path / "data").exists()


@pytest.mark.parametrize("limit, says", [("available_memory", "of memory"), ("free_disk", "of disk")])
def test_too_little_memory_or_disk_is_refused_before_the_plan_is_drawn(tmp_path, monkeypatch, limit, says):
    import sfaloc.world.dataset.generate as generate

    monkeypatch.setattr(budget, limit, lambda *a: 1000)  # 1 kB left
    monkeypatch.setattr(generate, "make_plan", lambda *a: pytest.fail("the plan was drawn"))
    with pytest.raises(ValueError, match=f"would need ~.* {says}.*(available|free there)"):
        generate_dataset("tiny", TINY, show_progress=False, root=tmp_path / "data")
    assert not (tmp_path / "data").exists()


def test_every_dataset_of_the_profiles_passes_the_check_here(tmp_path):
    from sfaloc.profiles import dataset_names

    for profile in ("quick", "paper"):
        for name in dataset_names(profile):
            _, spec = profile_spec(profile, name)
            est = budget.check_budget(spec, tmp_path / name)
            assert est.memory < 4e9 and est.disk < 4e9 and est.seconds < 3600, (profile, name, est)
            budget.check_budget(spec, tmp_path / name, threads=1, workers=2)
    assert list(tmp_path.iterdir()) == []


def test_the_estimate_grows_with_what_a_dataset_holds():
    base = budget.estimate(TINY)
    more = budget.estimate(DatasetSpec(**{**TINY.to_dict(), "n_poses": 300}))
    own = budget.estimate(DatasetSpec(**{**TINY.to_dict(), "n_poses": 300, "route_noise": 0.3}))
    assert base.memory < more.memory < own.memory and base.disk < more.disk < own.disk
    # a recording that drives its own path at half speed takes twice the views: bounded by twice
    assert own.disk - budget.estimate(TINY).disk > 1.9 * (more.disk - base.disk)
    workers = budget.estimate(TINY, threads=1, workers=2)
    assert workers.memory >= base.memory + 2 * budget.PROCESS_BYTES and workers.seconds < base.seconds * 2


@pytest.mark.slow
@pytest.mark.blender
def test_the_estimate_bounds_a_real_renders_peak_memory_and_disk(tmp_path):
    """A small real render (in its own process, seconds): its peak resident memory (ru_maxrss) and
    its folder's bytes stay under what the estimate said before it started."""
    spec = DatasetSpec(seed=3, n_conditions=2, n_poses=12, resolution=192, spp=1)
    script = ("import json, resource, sys\n"
              "from sfaloc.world.dataset import DatasetSpec, generate_dataset\n"
              "generate_dataset('small', DatasetSpec(**json.loads(sys.argv[1])), root=sys.argv[2], show_progress=False)\n"
              "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024)\n")
    proc = subprocess.run([sys.executable, "-c", script, json.dumps(spec.to_dict()), str(tmp_path)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    peak = int(proc.stdout.split()[-1])
    est = budget.estimate(spec)
    on_disk = budget.folder_bytes(tmp_path / "small")
    print(f"peak {peak / 2**20:.0f} MiB <= estimate {est.memory / 2**20:.0f} MiB; "
          f"disk {on_disk / 2**20:.1f} MiB <= {est.disk / 2**20:.1f} MiB")
    assert peak <= est.memory and on_disk <= est.disk


# --- 2. the scheduler, reached before anything is written -------------------------------------
def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("address, says", [
    ("tcp://host:notaport", "the port 'notaport' is not a number"),
    ("http://x", "http:// is not a Dask scheduler's protocol"),
    ("", "no address"),
    ("tcp://127.0.0.1", "not HOST:PORT"),
    ("tcp://:8786", "not HOST:PORT"),
    ("tcp://127.0.0.1:99999", "not a number in 1..65535"),
    ("tcp://127.0.0.1:8786/status", "not HOST:PORT"),
])
def test_a_malformed_scheduler_address_names_the_option(tmp_path, address, says):
    proc = _cli("--profile", "mine", "--scheduler", address, env=_env(tmp_path))
    _one_error_line(proc, f"--scheduler {address!r}", says, "tcp://HOST:PORT")
    assert not (tmp_path / "data").exists()


def test_a_closed_port_is_refused_before_the_folder_is_claimed(tmp_path):
    env = {**_env(tmp_path), "DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "1s"}
    proc = _cli("--profile", "mine", "--scheduler", f"tcp://127.0.0.1:{_closed_port()}", env=env)
    _one_error_line(proc, "cannot reach the Dask scheduler", "refused for 1 s", "leave --scheduler out")
    assert not (tmp_path / "data").exists()


def test_scheduler_addresses_that_are_well_formed():
    from sfaloc.world.dataset.cluster import scheduler_address

    assert scheduler_address("tcp://10.0.0.2:8786") == ("10.0.0.2", 8786)
    assert scheduler_address("node7:8786") == ("node7", 8786)
    assert scheduler_address("tls://head:8786") == ("head", 8786)
    assert scheduler_address("tcp://[::1]:8786") == ("::1", 8786)


# --- 3. bounded cluster options, no scratch space left behind ---------------------------------
@pytest.mark.parametrize("args, says", [
    (["--workers", "1000"], "--workers 1000 is more than 2 per core"),
    (["--shared-fs"], "--shared-fs/--no-shared-fs only apply to rendering on a Dask cluster"),
    (["--no-shared-fs"], "give --workers N or --scheduler ADDRESS with it"),
])
def test_cluster_options_that_cannot_apply_are_refused(tmp_path, args, says):
    proc = _cli("--profile", "mine", *args, env=_env(tmp_path))
    _one_error_line(proc, says)
    assert not (tmp_path / "data").exists()


@pytest.mark.slow
def test_a_local_cluster_leaves_no_dask_scratch_space(tmp_path, monkeypatch):
    pytest.importorskip("distributed")
    from sfaloc.world.dataset.cluster import cluster_client

    temp, work = tmp_path / "tmp", tmp_path / "work"
    temp.mkdir(), work.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(temp))
    monkeypatch.chdir(work)
    with cluster_client(workers=1) as client:
        assert client.submit(sum, [1, 2]).result() == 3
        assert [p.name.startswith("sfaloc-dask-") for p in temp.iterdir()] == [True]
    assert list(temp.iterdir()) == [] and list(work.iterdir()) == []


# --- 4. a full disk names the file and the space left -----------------------------------------
@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EDQUOT])
def test_a_full_disk_names_the_file_and_the_free_space(tmp_path, monkeypatch, code):
    from sfaloc.world.dataset.store import write_bytes

    target = tmp_path / "f000.png"
    target.write_bytes(b"old")

    def full(self, data):
        raise OSError(code, os.strerror(code))

    monkeypatch.setattr(Path, "write_bytes", full)
    with pytest.raises(atomic.DiskFullError) as info:
        write_bytes(target, b"new")
    line = atomic.one_line(info.value)
    assert str(target) in line and "no space left" in line and "MB free there" in line, line
    assert info.value.errno == code
    monkeypatch.undo()
    assert target.read_bytes() == b"old" and sorted(p.name for p in tmp_path.iterdir()) == ["f000.png"]


def test_the_command_says_which_file_found_the_disk_full(tmp_path, monkeypatch, capsys):
    from sfaloc.world.dataset.__main__ import main

    for k, v in _env(tmp_path).items():
        monkeypatch.setenv(k, v)
    import sfaloc.paths

    monkeypatch.setattr(sfaloc.paths, "PARAMS", tmp_path / "params")
    monkeypatch.setattr(sfaloc.paths, "DATA", tmp_path / "data")

    def full(self, *a, **k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(Path, "write_text", full)
    assert main(["--profile", "mine"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("error: ") and "spec.json" in err, err
    assert "no space left on its file system" in err and "MB free there" in err
    assert not lock_file(tmp_path / "data" / "tiny").exists()


# --- 5. two renders of one folder ------------------------------------------------------------
HOLD = ("import sys, time\n"
        "from sfaloc import atomic\n"
        "with atomic.exclusive_lock(sys.argv[1]):\n"
        "    print('locked', flush=True)\n"
        "    time.sleep(60)\n")


def test_a_second_render_of_a_folder_is_refused_and_a_killed_ones_lock_blocks_nothing(tmp_path):
    env = _env(tmp_path)
    (tmp_path / "data").mkdir()
    lock = lock_file(tmp_path / "data" / "tiny")
    holder = subprocess.Popen([sys.executable, "-c", HOLD, str(lock)], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        proc = _cli("--profile", "mine", env=env)
        _one_error_line(proc, "another render of", "data/tiny", f"(pid {holder.pid})", "wait for it or stop it")
        assert not (tmp_path / "data" / "tiny").exists()
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    assert lock.exists()  # a killed holder cannot remove its file, but the kernel let go of its lock
    with atomic.exclusive_lock(lock):
        assert lock.read_text().strip() == str(os.getpid())
    assert not lock.exists()


def test_one_lock_at_a_time_even_within_a_process(tmp_path):
    with atomic.exclusive_lock(tmp_path / "x.lock"):
        with pytest.raises(atomic.Busy) as info:
            with atomic.exclusive_lock(tmp_path / "x.lock"):
                pass
        assert info.value.pid == os.getpid()
    assert list(tmp_path.iterdir()) == []


def test_verify_runs_beside_a_render(tmp_path):
    """--verify only reads, so it does not wait for (or refuse beside) a render holding the lock."""
    env = _env(tmp_path)
    (tmp_path / "data").mkdir()
    holder = subprocess.Popen([sys.executable, "-c", HOLD, str(lock_file(tmp_path / "data" / "tiny"))],
                              stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        proc = _cli("--profile", "mine", "--verify", env=env)
        assert proc.returncode == 1 and "NOT OK" in proc.stdout and "another render" not in proc.stderr
    finally:
        holder.kill()
        holder.wait()


# --- 6. stale temporaries in a complete dataset ----------------------------------------------
def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


@pytest.mark.slow
def test_a_rerun_of_a_complete_dataset_sweeps_dead_writers_temporaries(reference, tmp_path, monkeypatch):
    import sfaloc.world.render

    folder, files = reference
    shutil.copytree(folder, tmp_path / "tiny")
    pid = _dead_pid()
    stale = [tmp_path / "tiny" / f".manifest.abcd1234.{pid}.tmp.json",
             tmp_path / "tiny" / "omni" / "c01" / f".f002.efgh5678.{pid}.tmp.png"]
    for p in stale:
        p.write_bytes(b"half a write")
    live = tmp_path / "tiny" / "omni" / "c00" / f".f000.ijkl9012.{os.getpid()}.tmp.png"  # a writer still at it
    live.write_bytes(b"being written")
    monkeypatch.setattr(sfaloc.world.render, "Renderer", lambda *a, **k: pytest.fail("rendered again"))
    generate_dataset("tiny", TINY, show_progress=False, root=tmp_path)
    assert not any(p.exists() for p in stale) and live.exists()
    live.unlink()
    assert _files(tmp_path / "tiny") == files and not lock_file(tmp_path / "tiny").exists()


# --- 7. JSON records of the wrong shape ------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("record, text, named", [
    ("omni/c00/frames.json", "[]", "omni/c00/frames.json"),
    ("omni/c00/frames.json", '"f000.png"', "omni/c00/frames.json"),
    ("omni/c01/frames.json", '{"f000.png": 5, "f001.png": ["x"], "": "y"}', "omni/c01/frames.json"),
    ("manifest.json", "n_frames", "manifest.json"),
    ("manifest.json", "top_view", "manifest.json"),
    ("spec.json", '{"spec": [1, 2]}', None),
    ("spec.json", "[]", None),
])
def test_a_record_of_the_wrong_shape_is_reported_and_repaired(reference, tmp_path, record, text, named):
    folder, files = reference
    shutil.copytree(folder, tmp_path / "data" / "tiny")
    path = tmp_path / "data" / "tiny" / record
    if record == "manifest.json":  # one field of the real manifest of the wrong shape
        m = json.loads(path.read_text())
        m[text] = "abc"
        text = json.dumps(m)
    path.write_text(text)
    env = _env(tmp_path)
    proc = _cli("--profile", "mine", "--verify", env=env)
    assert "Traceback" not in proc.stderr, proc.stderr
    if named is None:  # the claim record: the verified dataset is intact, the rerun rewrites it
        assert proc.returncode == 0, proc.stderr
    else:
        assert proc.returncode == 1 and "NOT OK" in proc.stdout and named in proc.stderr, proc.stderr
    proc = _cli("--profile", "mine", env=env)
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stderr
    assert _files(tmp_path / "data" / "tiny") == files


def test_a_spec_of_the_wrong_shape_is_a_value_error():
    from sfaloc.world.dataset.spec import recorded_identity

    for bad in ([1, 2], "x", 3):
        with pytest.raises(ValueError, match="must be a mapping"):
            DatasetSpec.from_dict(bad)
    assert recorded_identity({"spec": ["n_poses"], "format_version": 1}) == {"spec": ["n_poses"], "format_version": 1}
