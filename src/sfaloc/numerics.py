"""One numeric configuration for every run that computes a result, whatever the machine says.

The same parameters and seed give the same bits only if the floating-point kernels are the same.
Three things pick them at run time from the CPU and the environment, and each was seen to change
an SFA fit (``tools/numerics_probe.py sources`` measures them; docs/numerics.md has the table):

* **OpenBLAS's kernel family.** numpy and scipy each bundle an OpenBLAS that chooses its kernels
  from the CPU (``Zen`` on an AMD EPYC, ``SkylakeX`` on an AVX-512 Xeon, ``Haswell`` on older
  Intel). Different kernels sum in a different order, so the Gram matrices and the eigensolver
  differ in their last bits, and an ill-conditioned fit amplifies that. We pin
  ``OPENBLAS_CORETYPE=Haswell``: AVX2 + FMA kernels, which every x86-64 CPU since 2013 (Intel
  Haswell, AMD Zen) runs.
* **OpenBLAS's thread count.** A threaded ``syrk``/``symv`` splits its sums between threads, so
  one and two threads give other bits; OpenBLAS also never uses more threads than the machine has
  cores, so a fixed count above one would still vary between machines. We pin one thread
  (``OPENBLAS_NUM_THREADS=1``, ``OMP_NUM_THREADS=1``).
* **numpy's SIMD dispatch.** numpy 1.26 picks AVX-512 loops (vectorised exp, log, sin ...) where
  the CPU has them, AVX2 ones elsewhere, and they round differently. We switch the AVX-512 ones
  off (``NPY_DISABLE_CPU_FEATURES``), so every AVX2 machine runs the same loops.

OpenCV's remap, resize and colour conversion of 8-bit images are fixed-point and gave identical
bytes under every setting above (``tools/numerics_probe.py sources``), so OpenCV's threads are left
as they are.

How the pins are applied: :func:`pin` runs when :mod:`sfaloc` is imported. Before numpy or
scipy is loaded it sets the variables in ``os.environ`` (overriding the user's; child processes,
Blender's and Dask workers included, inherit them). If numpy was loaded first (a notebook that
imports numpy before sfaloc), the thread count is still set through threadpoolctl, and a kernel
family or SIMD level that can no longer be changed is reported once. The notebooks' kernel
(``python -m sfaloc.kernel``, installed by ``make``) imports sfaloc before anything else.

On a CPU that cannot run the pinned kernels (no AVX2 or FMA, or not x86-64) nothing is forced:
the run says once that its numbers may differ from the published ones in the last digits, and
carries on. ``SFALOC_NUMERICS=native`` turns the pins off on purpose (a benchmark of the
machine's own kernels); the run then says so too.
"""
from __future__ import annotations

import functools
import hashlib
import json
import os
import platform
import sys
import warnings
from pathlib import Path

#: numpy 1.26's dispatched AVX-512 targets (``numpy.core._multiarray_umath.__cpu_dispatch__``):
#: switched off so that an AVX-512 machine runs the AVX2 loops every pinned machine runs.
AVX512_FEATURES = ("AVX512F", "AVX512CD", "AVX512_KNL", "AVX512_KNM", "AVX512_SKX", "AVX512_CLX",
                   "AVX512_CNL", "AVX512_ICL", "AVX512_SPR")

#: The pinned configuration: environment variables read once, when the libraries load.
PINS = {
    "OPENBLAS_CORETYPE": "Haswell",
    "OPENBLAS_NUM_THREADS": "1",
    "OMP_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "NPY_DISABLE_CPU_FEATURES": " ".join(AVX512_FEATURES),
}
#: The CPU features the pinned kernels need (/proc/cpuinfo flag names).
REQUIRED_FLAGS = ("avx2", "fma")
#: ``SFALOC_NUMERICS``: "pinned" (default) or "native" (the machine's own kernels, on purpose).
SWITCH = "SFALOC_NUMERICS"
#: Set (to "1") in the environment by :func:`pin` once it has spoken, so child processes stay quiet.
_SAID = "SFALOC_NUMERICS_NOTE_SHOWN"
_LIBS = ("numpy", "scipy")

_state: dict = {}


def cpu_flags() -> set[str]:
    """The CPU's feature flags (lower case) from /proc/cpuinfo; empty where it cannot be read."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            key, _, value = line.partition(":")
            if key.strip() in ("flags", "Features"):
                return set(value.lower().split())
    except OSError:
        pass
    return set()


def cpu_model() -> str:
    """The CPU's model name (/proc/cpuinfo), else what :mod:`platform` says."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            key, _, value = line.partition(":")
            if key.strip() in ("model name", "Model", "Hardware"):
                return value.strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def can_pin() -> tuple[bool, str]:
    """Whether this CPU runs the pinned kernels: ``(ok, why not)``."""
    if platform.machine().lower() not in ("x86_64", "amd64"):
        return False, f"the pinned kernels are x86-64 ones and this is {platform.machine()}"
    missing = [f for f in REQUIRED_FLAGS if f not in cpu_flags()]
    if missing:
        return False, f"this CPU ({cpu_model()}) lacks {', '.join(missing)}, which the pinned kernels need"
    return True, ""


def _say_once(text: str) -> None:
    if os.environ.get(_SAID) != "1":
        print(f"note: {text}", file=sys.stderr)
        os.environ[_SAID] = "1"


def pin() -> str:
    """Apply the pinned configuration to this process and its children; return the mode:
    ``"pinned"`` (also when numpy was loaded first under the pinned environment, as in a child of a
    pinned process), ``"late"`` (numpy was loaded first with other kernels: threads pinned, the rest
    reported),
    ``"unpinnable"`` (this CPU cannot run the kernels) or ``"native"`` (turned off on purpose).
    Idempotent; speaks at most once per process tree (stderr)."""
    if "mode" in _state:
        return _state["mode"]
    if os.environ.get(SWITCH, "pinned").lower() == "native":
        _say_once(f"{SWITCH}=native: the machine's own BLAS kernels, threads and SIMD; results may differ from "
                  "the published ones in the last digits")
        _state["mode"] = "native"
        return "native"
    ok, why = can_pin()
    if not ok:
        _say_once(f"{why}; numeric kernels are left as the machine chooses them, so results may differ from "
                  "the published ones in the last digits")
        _state["mode"] = "unpinnable"
        return "unpinnable"
    loaded = [m for m in _LIBS if m in sys.modules]
    os.environ.update(PINS)
    if not loaded:
        _state["mode"] = "pinned"
        return "pinned"
    # Too late for what is read at load time; the thread count can still be set.
    try:
        from threadpoolctl import threadpool_limits

        _state["limits"] = threadpool_limits(limits=1)
    except ImportError:  # pragma: no cover - threadpoolctl is in the lock
        pass
    wrong = [f"{k}={v}" for k, v in sorted(effective().items()) if k in ("blas_coretypes", "numpy_avx512")
             and v not in (["Haswell"], False)]
    if not wrong:  # loaded under the pins already (a child of a pinned process): pinned all the same
        _state["mode"] = "pinned"
        return "pinned"
    _state["mode"] = "late"
    _say_once(f"{' and '.join(loaded)} {'was' if len(loaded) == 1 else 'were'} imported before sfaloc, so the "
              f"numeric pins came too late ({'; '.join(wrong)}); import sfaloc first (or run through make) for "
              "the published numbers")
    return "late"


def effective() -> dict:
    """What the loaded libraries actually run: BLAS kernel families and threads, numpy's AVX-512."""
    info = {}
    try:
        from threadpoolctl import threadpool_info

        blas = [d for d in threadpool_info() if d.get("user_api") == "blas"]
        info["blas_coretypes"] = sorted({str(d.get("architecture")) for d in blas})
        info["blas_threads"] = sorted({int(d.get("num_threads", 0)) for d in blas})
    except ImportError:  # pragma: no cover
        pass
    if "numpy" in sys.modules:
        try:
            from numpy.core._multiarray_umath import __cpu_features__ as feats
        except ImportError:  # pragma: no cover - numpy 2 moved it
            from numpy._core._multiarray_umath import __cpu_features__ as feats
        info["numpy_avx512"] = any(feats.get(f, False) for f in AVX512_FEATURES)
    return info


def describe_cpu() -> dict:
    """The CPU's model, a short SHA-256 of its flags, and OS-architecture (golden renders' machine key)."""
    flags = " ".join(sorted(cpu_flags()))
    return {"cpu": cpu_model(), "cpu_flags_sha256": hashlib.sha256(flags.encode()).hexdigest()[:16],
            "platform": f"{platform.system()}-{platform.machine()}"}


def describe() -> dict:
    """The machine and numeric configuration, for provenance files and reference results: CPU
    model and a hash of its flags, platform, the pin mode, each BLAS library (file, version,
    kernel family, threads), numpy's and scipy's versions and numpy's active SIMD, OpenCV's."""
    out = {**describe_cpu(), "cpu_has_avx512": "avx512f" in cpu_flags(),
           "python": platform.python_version(), "numerics": pin(),
           "pins": {k: os.environ.get(k) for k in PINS}}
    # every library that brings a BLAS, loaded before they are listed: the record is the same
    # whichever of them the caller had imported
    import cv2
    import numpy
    import scipy
    import scipy.linalg  # noqa: F401  (scipy's OpenBLAS loads with its linalg)

    out["numpy"], out["scipy"] = numpy.__version__, scipy.__version__
    try:
        from numpy.core._multiarray_umath import __cpu_features__ as feats
    except ImportError:  # pragma: no cover
        from numpy._core._multiarray_umath import __cpu_features__ as feats
    out["numpy_simd"] = sorted(k for k, v in feats.items() if v)
    try:
        from threadpoolctl import threadpool_info

        out["blas"] = sorted(({"library": Path(d["filepath"]).name, "version": d.get("version"),
                               "coretype": d.get("architecture"), "threads": d.get("num_threads")}
                              for d in threadpool_info() if d.get("user_api") == "blas"),
                             key=lambda b: b["library"])
    except ImportError:  # pragma: no cover
        out["blas"] = []
    out["opencv"] = {"version": cv2.__version__, "threads": cv2.getNumThreads()}
    return out


def _kernels(d: dict) -> list:
    """What of a :func:`describe` record decides the bits of a result (not the CPU's name)."""
    return [d.get("numerics"), d.get("numpy"), d.get("scipy"), d.get("platform"),
            sorted([x.get("library"), x.get("coretype"), x.get("threads")] for x in d.get("blas", [])),
            list(d.get("numpy_simd", ()))]


def same_configuration(a: dict, b: dict) -> bool:
    """Whether two :func:`describe` records run the same kernels (so results must be equal
    bit for bit): both pinned, same library versions and kernel families, same numpy SIMD."""
    return a.get("numerics") == "pinned" and _kernels(a) == _kernels(b)


@functools.lru_cache(maxsize=1)
def configuration_key() -> str:
    """A short digest of the kernels this process computes with, for cache keys: a result
    computed under other kernels (the pins off, another BLAS) is not reused as if it were ours."""
    blob = json.dumps(_kernels(describe()), sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


__all__ = ["PINS", "AVX512_FEATURES", "pin", "effective", "describe", "same_configuration", "configuration_key", "can_pin",
           "cpu_model", "cpu_flags"]
