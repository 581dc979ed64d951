"""The renderer leaves no temporary folders behind: not on close, not at exit, not on SIGTERM (a CI
cancel, `timeout`), and a new renderer sweeps those of processes that died (SIGKILL).

Each check runs a real renderer in a subprocess whose TMPDIR is the test's own tmp_path, so that
nothing depends on what else lies in /tmp.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

pytestmark = pytest.mark.slow

RENDERER = ("from sfaloc.world.scene import make_scene\n"
            "from sfaloc.world.render import Renderer\n"
            "r = Renderer(make_scene(0), resolution=72, spp=1, seed=0, camera_height=0.4)\n"
            "r.render_view(0.0, 0.0, 0.0)\n")


def _env(tmp_path):
    return {**os.environ, "TMPDIR": str(tmp_path)}


def _leftovers(tmp_path):
    return sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(("sfaloc-render-", "blender_")))


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


@pytest.mark.blender
def test_sigterm_removes_the_temp_folders(tmp_path):
    stale = tmp_path / f"sfaloc-render-{_dead_pid()}-abcdefgh"  # left by a killed process
    (stale / "blender_x").mkdir(parents=True)
    code = RENDERER + (
        "import bpy, json, time\n"
        "print(json.dumps({'ours': r._tmpdir, 'blender': bpy.app.tempdir}), flush=True)\n"
        "time.sleep(120)\n")
    proc = subprocess.Popen([sys.executable, "-c", code], env=_env(tmp_path), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        line = " "
        while line and not line.startswith("{"):  # Blender may print a line of its own first
            line = proc.stdout.readline()
        assert line, proc.stderr.read()[-2000:]
        where = json.loads(line)
        assert os.path.isdir(where["ours"]) and os.path.isdir(where["blender"])
        assert os.path.basename(where["ours"]).startswith(f"sfaloc-render-{proc.pid}-")
        assert where["blender"].startswith(where["ours"])  # Blender's temp folder inside ours
        assert not stale.exists(), "the stale folder of a dead process was not swept"
        proc.send_signal(signal.SIGTERM)
        rc = proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert rc == 143, proc.stderr.read()[-2000:]
    assert not os.path.exists(where["ours"]) and not os.path.exists(where["blender"])
    assert _leftovers(tmp_path) == []


@pytest.mark.blender
def test_normal_exit_and_close_remove_the_temp_folders_and_restore_sigterm(tmp_path):
    code = RENDERER + (
        "import json, os, signal\n"
        "out = {'installed': signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL, 'folder': r._tmpdir}\n"
        "r.close()\n"
        "out['restored'] = signal.getsignal(signal.SIGTERM) is signal.SIG_DFL\n"
        "out['removed'] = not os.path.exists(out['folder'])\n"
        "def mine(signum, frame): pass\n"
        "signal.signal(signal.SIGTERM, mine)\n"  # a handler of the application's stays its own
        "r2 = Renderer(make_scene(0), resolution=72, spp=1, seed=0, camera_height=0.4)\n"
        "out['kept_theirs'] = signal.getsignal(signal.SIGTERM) is mine\n"
        "out['unclosed'] = r2._tmpdir\n"
        "print(json.dumps(out), flush=True)\n")  # exits with r2 open: atexit removes its folder
    out = subprocess.run([sys.executable, "-c", code], env=_env(tmp_path), capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["installed"] and got["restored"] and got["removed"] and got["kept_theirs"]
    assert not os.path.exists(got["unclosed"])
    assert _leftovers(tmp_path) == []


def test_sweep_removes_only_the_folders_of_dead_processes(tmp_path):
    from sfaloc.world.render import engine

    dead = tmp_path / f"sfaloc-render-{_dead_pid()}-abcdefgh"
    alive = tmp_path / f"sfaloc-render-{os.getppid()}-abcdefgh"
    mine = tmp_path / f"sfaloc-render-{os.getpid()}-abcdefgh"
    legacy_old = tmp_path / "sfaloc-render-k2j4h5g6"  # named before the pid was in the name
    legacy_new = tmp_path / "sfaloc-render-q9w8e7r6"
    other = tmp_path / "unrelated-123-abc"
    for p in (dead, alive, mine, legacy_old, legacy_new, other):
        (p / "blender_x").mkdir(parents=True)
    file_like = tmp_path / f"sfaloc-render-{_dead_pid()}-file"
    file_like.write_text("not a folder")
    two_days = time.time() - 2 * 86400
    os.utime(legacy_old, (two_days, two_days))

    removed = engine.sweep_stale_folders(tmp_path)
    assert sorted(removed) == sorted([dead, legacy_old])
    assert all(p.exists() for p in (alive, mine, legacy_new, other, file_like))


def test_a_stop_just_after_the_folder_is_made_still_removes_it(tmp_path):
    """SIGTERM or Ctrl-C that comes right after the renderer's temporary folder exists, before it
    is registered for removal: the process still stops (143) and the folder is gone."""
    code = ("import signal, tempfile\n"
            "from sfaloc.process import exit_on_sigterm\n"
            "from sfaloc.world.render import engine\n"
            "real = tempfile.mkdtemp\n"
            "def mkdtemp_then_stop(*a, **k):\n"
            "    made = real(*a, **k)\n"
            "    signal.raise_signal(signal.SIGTERM)\n"
            "    return made\n"
            "engine.tempfile.mkdtemp = mkdtemp_then_stop\n"
            "exit_on_sigterm()\n"
            "engine.make_temp_folder()\n"
            "print('not stopped')\n")
    done = subprocess.run([sys.executable, "-c", code], env=_env(tmp_path), capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 143 and "not stopped" not in done.stdout, done.stderr
    assert _leftovers(tmp_path) == []
