"""Atomic writes leave either the old or the new complete file, and npz bytes are reproducible."""
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from sfaloc import atomic


def test_npz_bytes_reproducible_and_loadable(tmp_path, rng):
    a = rng.integers(0, 255, (5, 6, 7), dtype=np.uint8)
    b = rng.standard_normal(4)
    p1 = atomic.write_npz(tmp_path / "one.npz", a=a, b=b)
    p2 = atomic.write_npz(tmp_path / "two.npz", b=b, a=a)
    assert p1.read_bytes() == p2.read_bytes()
    with np.load(p1, allow_pickle=False) as z:
        np.testing.assert_array_equal(z["a"], a)
        np.testing.assert_array_equal(z["b"], b)


def test_failed_write_leaves_old_file_and_no_temp(tmp_path):
    target = tmp_path / "t.json"
    atomic.write_json(target, {"v": 1})
    with pytest.raises(RuntimeError):
        with atomic.atomic_path(target) as tmp:
            tmp.write_text("half")
            raise RuntimeError("killed")
    assert target.read_text().strip().endswith("}")
    assert '"v": 1' in target.read_text()
    assert [p.name for p in tmp_path.iterdir()] == ["t.json"]


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_a_stop_while_the_temporary_is_made_leaves_no_temporary(tmp_path, monkeypatch, signum):
    """SIGTERM or Ctrl-C that comes just after the temporary file exists, before the writer holds
    its name: the command still stops (143 or 130), the old file is kept, and no temporary is left
    (a Ctrl-C in `make reproduce`'s dataset step once left one of a frame)."""
    from sfaloc import process

    target = tmp_path / "t.json"
    atomic.write_json(target, {"v": 1})
    real_mkstemp = atomic.tempfile.mkstemp

    def mkstemp_then_stop(*args, **kwargs):
        made = real_mkstemp(*args, **kwargs)
        signal.raise_signal(signum)  # the handler runs here, before mkstemp's caller sees the name
        return made

    monkeypatch.setattr(atomic.tempfile, "mkstemp", mkstemp_then_stop)
    previous = process.exit_on_sigterm()
    try:
        with pytest.raises(process.Terminated) as info:
            atomic.write_json(target, {"v": 2})
    finally:
        process.restore_signals(previous)
    assert info.value.code == 128 + signum
    assert [p.name for p in tmp_path.iterdir()] == ["t.json"] and '"v": 1' in target.read_text()


def _dead_pid() -> int:
    """The id of a process that has exited (ids are not reused this quickly)."""
    import subprocess
    import sys

    return int(subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                              text=True, check=True).stdout)


def test_temporary_name_holds_the_writer_pid_and_keeps_the_suffix(tmp_path):
    import os

    with atomic.atomic_path(tmp_path / "fig.png") as tmp:
        assert tmp.parent == tmp_path and tmp.name.startswith(".fig.") and tmp.name.endswith(f".{os.getpid()}.tmp.png")
        assert atomic.TEMP_NAME.match(tmp.name)
        assert atomic.sweep_stale(tmp_path) == [] and tmp.exists()  # a live writer's file stays
        tmp.write_bytes(b"png")
    assert [p.name for p in tmp_path.iterdir()] == ["fig.png"]


def test_a_writer_killed_mid_write_leaves_a_temporary_that_sweep_stale_removes(tmp_path):
    import subprocess
    import sys

    script = ("import os, signal, sys\nfrom sfaloc import atomic\n"
              "with atomic.atomic_path(sys.argv[1]) as tmp:\n"
              "    tmp.write_text('half')\n    os.kill(os.getpid(), signal.SIGKILL)\n")
    proc = subprocess.run([sys.executable, "-c", script, str(tmp_path / "result.json")])
    assert proc.returncode == -9
    left = list(tmp_path.iterdir())
    assert len(left) == 1 and left[0].name.startswith(".result.") and left[0].name.endswith(".tmp.json")
    assert atomic.sweep_stale(tmp_path) == left
    assert list(tmp_path.iterdir()) == []


def test_sweep_stale_removes_only_dead_writers_temporaries(tmp_path):
    import os

    dead, live = _dead_pid(), os.getpid()
    sub = tmp_path / "sub"
    sub.mkdir()
    stale = [tmp_path / f".a.abcd1234.{dead}.tmp.json", tmp_path / f".b.tar.x_9y8z7w.{dead}.tmp.gz",
             tmp_path / f".c.abcdefgh.{dead}.tmp"]
    keep = [tmp_path / f".d.abcd1234.{live}.tmp.json",  # a live writer
            tmp_path / "e.abcd1234.1.tmp.json",  # not hidden: not ours
            tmp_path / ".f.running.ipynb", tmp_path / ".g.tmp.json", tmp_path / "result.json",
            tmp_path / f".h.abcd1234.{dead}.json"]  # no .tmp
    deeper = sub / f".i.abcd1234.{dead}.tmp.npz"
    for p in stale + keep + [deeper]:
        p.write_text("x")
    (tmp_path / f".dir.abcd1234.{dead}.tmp").mkdir()  # a folder is never swept
    assert atomic.sweep_stale(tmp_path) == sorted(stale)
    assert all(p.exists() for p in keep + [deeper])
    assert atomic.sweep_stale(tmp_path, recursive=True) == [deeper]
    assert atomic.sweep_stale(tmp_path / "missing") == []


def test_check_target_and_the_folders_a_failed_command_made(tmp_path):
    (tmp_path / "afile").write_text("")
    with pytest.raises(atomic.TargetError, match="--out .*afile is a file, not a folder"):
        atomic.check_target(tmp_path / "afile" / "x" / "y.json", "--out")
    with pytest.raises(atomic.TargetError, match="--out .* is a folder; give the path of a file"):
        atomic.check_target(tmp_path, "--out")
    with pytest.raises(atomic.TargetError, match="--dir .*afile is a file, not a folder"):
        atomic.check_target(tmp_path / "afile", "--dir", folder=True)
    assert atomic.check_target(tmp_path / "new" / "x.json", "--out") == tmp_path / "new" / "x.json"
    made = atomic.make_dirs(tmp_path / "a" / "b" / "c")
    assert made == [tmp_path / "a", tmp_path / "a" / "b", tmp_path / "a" / "b" / "c"]
    (tmp_path / "a" / "kept.txt").write_text("another writer's file")
    atomic.remove_empty(made)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a", "afile"]
    assert [p.name for p in (tmp_path / "a").iterdir()] == ["kept.txt"]
    assert atomic.make_dirs(tmp_path / "a") == []


def test_one_line_names_the_file_of_an_os_error(tmp_path):
    err = FileNotFoundError(2, "No such file or directory", str(tmp_path / "x"))
    assert atomic.one_line(err) == f"{tmp_path / 'x'}: No such file or directory"
    assert atomic.one_line(ValueError("first\nsecond")) == "first"
    assert atomic.one_line(KeyError()) == "KeyError"


@pytest.mark.parametrize("where", ["npz", "temporary"])
def test_a_full_disk_in_any_write_names_the_file_and_the_free_space(tmp_path, monkeypatch, where):
    """ENOSPC while an npz is written, or when not even the temporary file can be made (no inode
    left): a DiskFullError that names the file and the space left, and no temporary file."""
    import errno
    import zipfile

    def full(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device")

    if where == "npz":
        monkeypatch.setattr(zipfile.ZipFile, "open", full)
    else:
        monkeypatch.setattr(atomic.tempfile, "mkstemp", full)
    with pytest.raises(atomic.DiskFullError) as info:
        atomic.write_npz(tmp_path / "r.npz", a=np.zeros(3))
    assert info.value.filename == str(tmp_path / "r.npz") and "MB free there" in atomic.one_line(info.value)
    assert list(tmp_path.iterdir()) == []


def test_other_os_errors_pass_unchanged(tmp_path, monkeypatch):
    import errno

    def refused(*a, **k):
        raise OSError(errno.EIO, "Input/output error")

    monkeypatch.setattr(atomic.tempfile, "mkstemp", refused)
    with pytest.raises(OSError) as info:
        atomic.write_text(tmp_path / "t.txt", "x")
    assert not isinstance(info.value, atomic.DiskFullError) and info.value.errno == errno.EIO


HOLDER = ("import sys, time\n"
          "from sfaloc import atomic\n"
          "with atomic.exclusive_lock(sys.argv[1]):\n"
          "    print('locked', flush=True)\n"
          "    time.sleep(float(sys.argv[2]))\n")


@pytest.mark.parametrize("ends", ["lets go", "is killed"])
def test_a_waiting_lock_says_whom_it_waits_for_and_takes_over_when_the_holder_ends(tmp_path, ends):
    lock = tmp_path / "entry.lock"
    holder = subprocess.Popen([sys.executable, "-c", HOLDER, str(lock), "1.0" if ends == "lets go" else "60"],
                              stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        told = []
        if ends == "is killed":
            def on_wait(pid):
                told.append(pid)
                holder.send_signal(signal.SIGKILL)  # the kernel lets go of a killed holder's lock
        else:
            on_wait = told.append
        t0 = time.monotonic()
        with atomic.exclusive_lock(lock, wait=True, on_wait=on_wait):
            waited = time.monotonic() - t0
            assert lock.read_text().strip() == str(os.getpid())
        assert told == [holder.pid]  # said once, naming the holder
        assert waited > (0.5 if ends == "lets go" else 0.0)
        assert not lock.exists()
    finally:
        holder.kill()
        holder.wait()
    with atomic.exclusive_lock(lock, wait=True, on_wait=told.append):  # free: no wait, nothing said
        pass
    assert told == [holder.pid]
