"""One numeric configuration whatever the machine and the user's environment say (sfaloc.numerics):
the same fit gives the same bytes under other BLAS kernels, thread counts and SIMD settings."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from sfaloc import numerics

ROOT = Path(__file__).resolve().parents[1]
PROBE = ROOT / "tools" / "numerics_probe.py"
PINNABLE, WHY = numerics.can_pin()
#: another machine, as the user's environment can make one: other kernels, threads, SIMD
OTHER_MACHINE = {"OPENBLAS_CORETYPE": "Sandybridge", "OPENBLAS_NUM_THREADS": "2", "OMP_NUM_THREADS": "2",
                 "NPY_DISABLE_CPU_FEATURES": "AVX2 FMA3"}


def _env(**extra) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in numerics.PINS and not k.startswith("SFALOC_NUMERICS")
           and k != "OPENBLAS_L2_SIZE"}
    env["SFALOC_NUMERICS_NOTE_SHOWN"] = "1"
    env.update(extra)
    return env


def _probe(env: dict) -> dict:
    proc = subprocess.run([sys.executable, str(PROBE), "fit"], env=env, capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


#: The session was started with the pins off on purpose (``SFALOC_NUMERICS=native``): what it
#: runs is the machine's own, so the tests of this session's own kernels do not apply to it.
NATIVE = os.environ.get(numerics.SWITCH) == "native"


@pytest.mark.skipif(NATIVE, reason="SFALOC_NUMERICS=native: this session runs without the pins, on purpose")
def test_this_session_runs_the_pinned_kernels():
    mode = numerics.pin()
    if not PINNABLE:
        assert mode == "unpinnable", WHY
        return
    assert mode == "pinned"
    eff = numerics.effective()
    assert eff["blas_coretypes"] == ["Haswell"] and eff["blas_threads"] == [1], eff
    assert eff["numpy_avx512"] is False


def test_a_fit_gives_the_same_bytes_under_another_machines_environment():
    """Linear, two-step and a small hierarchical SFA through the project's entry point: the pinned
    runs agree byte for byte; with the pins off the same environment changes them (the control:
    the sources are real, so the test could fail)."""
    default = _probe(_env())
    other = _probe(_env(**OTHER_MACHINE))
    if not PINNABLE:
        pytest.fail(f"this CPU cannot run the pinned kernels ({WHY}); the byte-identity of results across "
                    "machines is not available here")
    assert other["config"]["numerics"] == "pinned"
    assert {b["coretype"] for b in other["config"]["blas"]} == {"Haswell"}
    assert other["outputs"] == default["outputs"]
    native = _probe(_env(SFALOC_NUMERICS="native", **OTHER_MACHINE))
    assert {b["coretype"] for b in native["config"]["blas"]} == {"Sandybridge"}
    changed = {k for k in ("linear", "two_step", "hierarchical") if native["outputs"][k] != default["outputs"][k]}
    assert changed, "Sandybridge kernels gave the pinned bytes: the probe no longer sees the source it guards"


def test_numpy_imported_first_still_gets_one_thread_and_a_note():
    code = ("import numpy, scipy.linalg, sfaloc, sfaloc.numerics as n; "
            "print(n.pin(), n.effective()['blas_threads'])")
    env = _env(OPENBLAS_CORETYPE="Sandybridge", OPENBLAS_NUM_THREADS="2")
    env.pop("SFALOC_NUMERICS_NOTE_SHOWN")
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    if not PINNABLE:
        assert proc.stdout.split()[0] == "unpinnable"
        return
    assert proc.stdout.split()[0] == "late" and "[1]" in proc.stdout
    assert "imported before sfaloc" in proc.stderr and "import sfaloc first" in proc.stderr


def test_a_cpu_without_the_kernels_says_so_once_and_carries_on(monkeypatch, capsys):
    monkeypatch.setattr(numerics, "_state", {})
    monkeypatch.setattr(numerics, "can_pin", lambda: (False, "this CPU (test) lacks avx2"))
    monkeypatch.delenv("SFALOC_NUMERICS_NOTE_SHOWN", raising=False)
    monkeypatch.delenv(numerics.SWITCH, raising=False)  # the default, whatever the session was started with
    before = {k: os.environ.get(k) for k in numerics.PINS}
    assert numerics.pin() == "unpinnable"
    assert numerics.pin() == "unpinnable"
    err = capsys.readouterr().err
    assert err.count("note:") == 1 and "lacks avx2" in err and "may differ" in err
    assert {k: os.environ.get(k) for k in numerics.PINS} == before  # nothing forced


def test_same_configuration_compares_kernels_not_names():
    a = numerics.describe()
    b = {**a, "cpu": "another CPU of the same kernels"}
    assert numerics.same_configuration(a, b) == (a["numerics"] == "pinned")
    c = {**a, "blas": [{**x, "coretype": "SkylakeX"} for x in a["blas"]]}
    assert not numerics.same_configuration(a, c)
    assert not numerics.same_configuration({**a, "numerics": "native"}, {**a, "numerics": "native"})


def test_the_notebook_kernel_imports_sfaloc_first(tmp_path):
    from sfaloc.kernel import install

    spec = json.loads(install(prefix=str(tmp_path)).read_text())
    assert spec["argv"][1:3] == ["-m", "sfaloc.kernel"] and "{connection_file}" in spec["argv"]
    # and the kernel make installed is that one
    venv_spec = Path(sys.prefix) / "share" / "jupyter" / "kernels" / "python3" / "kernel.json"
    assert json.loads(venv_spec.read_text())["argv"][1:3] == ["-m", "sfaloc.kernel"], \
        f"{venv_spec} does not start sfaloc.kernel: rebuild the venv (make venv)"


def test_a_child_that_imports_numpy_first_is_still_pinned():
    """A pinned process's child inherits the pins: loaded under them, numpy runs the pinned kernels
    even when imported before sfaloc, and the child says "pinned" (the experiment cache's key)."""
    code = "import numpy, sfaloc.numerics as n; print(n.pin(), n.configuration_key())"
    env = _env(**numerics.PINS)
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    if not PINNABLE:
        assert proc.stdout.split()[0] == "unpinnable"
        return
    mode, key = proc.stdout.split()
    assert mode == "pinned" and (NATIVE or key == numerics.configuration_key())  # a native session has its own key
    assert "too late" not in proc.stderr
