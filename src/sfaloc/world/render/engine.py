"""Blender itself: importing ``bpy``, its one global scene, the Cycles settings, the render call,
quiet output and the temporary folders.

* ``bpy`` has ONE global scene per process. :class:`SceneClaim` numbers the renderers of a process:
  only the newest may touch bpy; an older one refuses instead of rendering the wrong world.
* Cycles on the CPU, deterministic for a fixed seed (no animated seed): bit for bit across
  processes and thread counts. Light paths: at most 2 bounces (1 diffuse), and up to
  ``TRANSPARENT_BOUNCES`` transparent surfaces passed (a leafless crown is a closed surface made
  transparent: a ray through it passes its front and back face, so 8 let it through four crowns
  in a row; transparent surfaces cost nothing where there are none). No light tree: the sun is
  the one lamp (the sky is not sampled as one: :mod:`~sfaloc.world.render.lighting`).
  OpenImageDenoise at FAST quality and prefilter (Blender's default HIGH costs much more per
  frame; ``make bench`` measures the render cost).
* :func:`render_linear`: a small render in linear light (scene-referred values, no view
  transform) for the automatic exposure's metering, through a 16-bit PNG.
* Temporary folders: every renderer works in its own ``$TMPDIR/sfaloc-render-<pid>-XXXXXXXX``
  and points Blender's temporary directory (``preferences.filepaths.temporary_directory``; bpy
  then makes its session folder ``blender_XXXXXX`` inside) into it. The folder is removed on
  close, at normal interpreter exit (atexit) and on SIGTERM (turned into ``SystemExit(143)`` so
  that ``finally`` blocks and atexit run; installed only while the default handler is in place,
  and put back when the last renderer closes). A new renderer first sweeps the folders left by
  processes that are no longer alive (SIGKILL, power loss). Folders named without a pid (made
  by versions before the pid was in the name) are swept once they are a day old.
"""
from __future__ import annotations

import atexit
import contextlib
import os
import re
import shutil
import signal
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Iterator

import cv2
import numpy as np

from sfaloc.process import exit_on_sigterm, on_sigterm, pid_alive, restore_signals, sigterm_deferred

TEMP_PREFIX = "sfaloc-render-"
_PID_FOLDER = re.compile(re.escape(TEMP_PREFIX) + r"(\d+)-")
LEGACY_MAX_AGE_S = 24 * 3600  # pid-less folders of older versions: swept when older than this
TRANSPARENT_BOUNCES = 8  # transparent surfaces a ray may pass (two per bare crown)


class BpyMissingError(ImportError):
    """Blender's Python module ``bpy`` is not importable."""


_BPY_SCRIPTS = re.compile(r"[/\\]bpy[/\\]\d+\.\d+[/\\]scripts([/\\]|$)")


def import_bpy():
    if "bpy" not in sys.modules:
        # A process started by multiprocessing's spawn (a Dask worker of a LocalCluster) inherits its
        # parent's sys.path, which holds bpy's own script folders once the parent has imported bpy;
        # found first, bpy/5.0/scripts/modules/bpy would shadow the bpy module (bpy puts them back).
        sys.path[:] = [p for p in sys.path if not _BPY_SCRIPTS.search(p)]
    try:
        import bpy  # noqa: F401
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise BpyMissingError(
            "Rendering needs Blender as a Python module (bpy 5.0.1), which is not importable "
            f"here ({e}). Run `make venv` in the repository root: it creates .venv with Python "
            "3.11 (bpy 5.0.1 is built for Python 3.11 only) and installs bpy==5.0.1 from "
            "requirements.lock; then use .venv/bin/python or the notebook kernel 'python3' of "
            "that environment.") from e
    return bpy


# --- one scene per process -----------------------------------------------------------------------

class SceneClaim:
    """A renderer's claim on bpy's global scene; a newer claim supersedes it."""

    _newest = 0  # incremented by every claim; only the newest may touch bpy

    def __init__(self) -> None:
        SceneClaim._newest += 1
        self._number = SceneClaim._newest

    @property
    def current(self) -> bool:
        return self._number == SceneClaim._newest


# --- quiet output --------------------------------------------------------------------------------

@contextlib.contextmanager
def quiet() -> Iterator[None]:
    """Silence Blender's C-level prints (fd 1 and 2) while Blender works (renders, resets).

    A SIGTERM meanwhile ends the process as the section ends (:func:`sfaloc.process.sigterm_deferred`):
    raised inside a Blender operator, its exception would make Blender end the process at once (no
    clean-up, no message), and raised half-way through the swap back it would leave stderr on
    /dev/null. A frame takes well under a second, so a stop waits at most that long."""
    saved = []
    with sigterm_deferred():
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
        except OSError:  # pragma: no cover
            yield
            return
        try:
            for fd in (1, 2):
                try:
                    saved.append((fd, os.dup(fd)))
                    os.dup2(devnull, fd)
                except OSError:  # pragma: no cover
                    pass
            yield
        finally:
            for fd, copy in saved:
                os.dup2(copy, fd)
                os.close(copy)
            os.close(devnull)


# --- temporary folders ---------------------------------------------------------------------------

_live: dict[str, int] = {}  # temp folder -> pid of the process that made it (a fork inherits this)
_lock = threading.Lock()
_atexit_registered = False
_saved_sigterm = None  # the handler ours replaced (SIG_DFL), while ours is installed


def sweep_stale_folders(base: str | os.PathLike | None = None) -> list[Path]:
    """Remove the ``sfaloc-render-*`` folders in ``base`` (default: the temp folder) whose process
    is gone. Returns what was removed."""
    base = Path(base if base is not None else tempfile.gettempdir())
    removed = []
    try:
        entries = list(base.glob(TEMP_PREFIX + "*"))
    except OSError:  # pragma: no cover
        return removed
    for p in entries:
        try:
            if not p.is_dir() or p.is_symlink():
                continue
            m = _PID_FOLDER.match(p.name)
            if m:
                stale = int(m.group(1)) != os.getpid() and not pid_alive(int(m.group(1)))
            else:
                stale = time.time() - p.stat().st_mtime > LEGACY_MAX_AGE_S
        except OSError:
            continue
        if stale and str(p) not in _live:
            shutil.rmtree(p, ignore_errors=True)
            if not p.exists():
                removed.append(p)
    return removed


def _remove_all_at_exit() -> None:
    for path in list(_live):
        remove_temp_folder(path)


def make_temp_folder() -> str:
    """A fresh ``sfaloc-render-<pid>-*`` folder, removed at exit and on SIGTERM unless removed
    before with :func:`remove_temp_folder`. Sweeps stale ones first."""
    global _atexit_registered, _saved_sigterm
    sweep_stale_folders()
    # A stop (SIGTERM, Ctrl-C) between making the folder and registering it would leave it behind:
    # it waits until the folder is registered, and the exit handler then removes it.
    with sigterm_deferred(), _lock:
        path = tempfile.mkdtemp(prefix=f"{TEMP_PREFIX}{os.getpid()}-")
        _live[path] = os.getpid()
        if not _atexit_registered:
            atexit.register(_remove_all_at_exit)
            _atexit_registered = True
        if (_saved_sigterm is None and threading.current_thread() is threading.main_thread()
                and signal.getsignal(signal.SIGTERM) == signal.SIG_DFL):
            _saved_sigterm = exit_on_sigterm()
    return path


def remove_temp_folder(path: str) -> None:
    """Remove a folder made by :func:`make_temp_folder` (only in the process that made it); the
    SIGTERM handler is put back when no folder is left. Idempotent."""
    global _saved_sigterm
    with _lock:
        owner = _live.pop(path, None)
        if owner is not None and owner == os.getpid():
            shutil.rmtree(path, ignore_errors=True)
        if (not _live and _saved_sigterm is not None
                and threading.current_thread() is threading.main_thread()):
            if signal.getsignal(signal.SIGTERM) is on_sigterm:  # unless someone replaced ours
                restore_signals(_saved_sigterm)
            _saved_sigterm = None


# --- bpy's scene and the engine ------------------------------------------------------------------

def reset_bpy(bpy, tempdir: str | None = None) -> None:
    """An empty factory-settings file; Blender's temporary directory inside ``tempdir`` if given
    (the factory settings point it back to the system's)."""
    with quiet():
        bpy.ops.wm.read_factory_settings(use_empty=True)
        if tempdir is not None:
            # setting it makes bpy remove its old session folder and make a new one in tempdir
            bpy.context.preferences.filepaths.temporary_directory = tempdir


def configure_cycles(sc, spp: int, seed: int, threads: int) -> None:
    """Cycles on the CPU, fixed seed, denoised, few bounces, 8-bit RGB PNG output."""
    # Choosing the denoiser makes Cycles probe its devices and print a harmless "CUEW
    # initialization failed" (no CUDA here: Cycles renders on the CPU) past Python, on fd 2.
    with quiet():
        _configure_cycles(sc, spp, seed, threads)


def _configure_cycles(sc, spp: int, seed: int, threads: int) -> None:
    sc.render.engine = "CYCLES"
    cy = sc.cycles
    cy.device = "CPU"
    cy.samples = spp
    cy.seed = seed
    cy.use_animated_seed = False
    cy.use_adaptive_sampling = False
    cy.use_denoising = True
    cy.denoiser = "OPENIMAGEDENOISE"
    cy.denoising_quality = "FAST"  # HIGH (the default) costs much more per frame
    cy.denoising_prefilter = "FAST"
    cy.denoising_use_gpu = False
    cy.use_light_tree = False  # the sun is the one lamp (RENDER_VERSION 4)
    cy.max_bounces = 2
    cy.diffuse_bounces = 1
    cy.glossy_bounces = 1
    cy.transmission_bounces = 0
    cy.volume_bounces = 0
    cy.transparent_max_bounces = TRANSPARENT_BOUNCES
    cy.caustics_reflective = False
    cy.caustics_refractive = False
    sc.render.threads_mode = "FIXED"
    sc.render.threads = threads
    sc.render.resolution_percentage = 100
    sc.render.use_persistent_data = True
    sc.render.image_settings.file_format = "PNG"
    sc.render.image_settings.color_mode = "RGB"
    sc.render.image_settings.color_depth = "8"
    sc.render.image_settings.compression = 0


@contextlib.contextmanager
def sampling_seed(sc, seed: int):
    """Cycles renders with sampling seed ``seed`` inside the block; the scene's seed is put back
    after it (the metering views and the top view keep the renderer's own)."""
    saved = sc.cycles.seed
    sc.cycles.seed = seed
    try:
        yield
    finally:
        sc.cycles.seed = saved


def _render_file(bpy, sc, camera, size: int, path: str, flags: int) -> np.ndarray:
    """Render ``camera`` at ``size`` x ``size`` px into the PNG ``path``, read it back with OpenCV
    ``flags`` (BGR) and remove the file; RuntimeError when Blender wrote no such image."""
    sc.camera = camera
    sc.render.resolution_x = sc.render.resolution_y = size
    sc.render.filepath = path
    with quiet():
        bpy.ops.render.render(write_still=True)
    return _read_back(path, size, flags)


def _read_back(path: str, size: int, flags: int) -> np.ndarray:
    """The image Blender wrote to ``path``, read with OpenCV ``flags`` (BGR), the file removed;
    RuntimeError when there is no ``size`` x ``size`` image there."""
    img = cv2.imread(path, flags)
    with contextlib.suppress(OSError):
        os.remove(path)
    if img is None or img.shape[:2] != (size, size):
        raise RuntimeError(f"Blender did not write the expected {size} x {size} image to {path}")
    return img


def render_still(bpy, sc, camera, size: int, folder: str) -> np.ndarray:
    """Render ``camera`` at ``size`` x ``size`` px through a PNG in ``folder``: uint8 RGB."""
    img = _render_file(bpy, sc, camera, size, os.path.join(folder, "frame.png"), cv2.IMREAD_COLOR)
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


def render_sequence(bpy, sc, camera, size: int, folder: str, n: int) -> list[np.ndarray]:
    """Render frames 1..``n`` of ``camera`` (its poses keyframed by the caller) at ``size`` x
    ``size`` px in one animation render: uint8 RGB images, in frame order.

    One render call for a block of views instead of one per view: Blender prepares the render
    (pipeline, session, denoiser) once per call, which ``make bench`` measures as ~15 % of a
    frame. The seed is not animated, so every frame is bit for bit the single render of its pose
    (tested)."""
    sc.camera = camera
    sc.render.resolution_x = sc.render.resolution_y = size
    sc.frame_start, sc.frame_end = 1, n
    prefix = os.path.join(folder, "block_")
    sc.render.filepath = prefix
    try:
        with quiet():
            bpy.ops.render.render(animation=True)
        return [cv2.cvtColor(_read_back(f"{prefix}{i:04d}.png", size, cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
                for i in range(1, n + 1)]
    finally:
        for i in range(1, n + 1):
            with contextlib.suppress(OSError):
                os.remove(f"{prefix}{i:04d}.png")
        sc.frame_start = sc.frame_end = 1
        sc.frame_set(1)


def render_linear(bpy, sc, camera, size: int, folder: str, spp: int, exposure: float) -> np.ndarray:
    """Render ``camera`` at ``size`` x ``size`` px with ``spp`` samples, not denoised, in linear
    light: float32 RGB scene-referred values (the Raw view transform at film ``exposure`` stops
    written as a 16-bit PNG, divided by ``2 ** exposure`` again; values above ``2 ** -exposure``
    clip). The render settings are put back afterwards."""
    vs, cy, im = sc.view_settings, sc.cycles, sc.render.image_settings
    saved = (vs.view_transform, vs.exposure, cy.samples, cy.use_denoising, im.color_depth)
    try:
        vs.view_transform, vs.exposure = "Raw", exposure
        cy.samples, cy.use_denoising, im.color_depth = spp, False, "16"
        img = _render_file(bpy, sc, camera, size, os.path.join(folder, "linear.png"), cv2.IMREAD_UNCHANGED)
    finally:
        vs.view_transform, vs.exposure, cy.samples, cy.use_denoising, im.color_depth = saved
    if img.dtype != np.uint16:
        raise RuntimeError(f"Blender wrote a {img.dtype} image where a 16-bit linear one was expected")
    rgb = cv2.cvtColor(img, cv2.COLOR_BGR2RGB).astype(np.float32) / 65535.0
    return rgb / np.float32(2.0 ** exposure)


def cycles_capabilities() -> str:
    """Which CPU kernel Cycles renders with on this machine, as Cycles reports it
    (``_cycles.system_info()``, e.g. ``"CPU device capabilities: AVX2"``), for provenance files.

    Asked of Blender in a child process (importing bpy here would cost a second and print its
    GPU-library warnings into a notebook) and remembered per bpy version and CPU, under
    ``build/machine/``; "unknown" if bpy cannot say."""
    import hashlib
    import importlib.metadata as md
    import subprocess

    from sfaloc import atomic
    from sfaloc.numerics import cpu_flags
    from sfaloc.paths import BUILD

    if "_cycles" in sys.modules:
        with quiet():  # asking probes the GPU libraries, which print their absence past Python
            info = sys.modules["_cycles"].system_info()
        return _capabilities_line(info)
    try:
        version = md.version("bpy")
    except md.PackageNotFoundError:
        return "unknown (bpy not installed)"
    key = hashlib.sha256((version + " ".join(sorted(cpu_flags()))).encode()).hexdigest()[:16]
    cached = BUILD / "machine" / f"cycles-{key}.txt"
    if cached.is_file():
        return cached.read_text().strip()
    try:
        proc = subprocess.run([sys.executable, "-c", "import bpy, _cycles; print(_cycles.system_info())"],
                              capture_output=True, text=True, timeout=120, check=False)
    except (OSError, subprocess.TimeoutExpired):
        return "unknown"
    line = _capabilities_line(proc.stdout) if proc.returncode == 0 else "unknown"
    if line != "unknown":
        try:
            atomic.write_text(cached, line + "\n")
        except OSError:
            pass  # a read-only checkout: asked again next time
    return line


def _capabilities_line(info: str) -> str:
    lines = [ln.strip() for ln in info.splitlines() if "capabilities" in ln.lower()]
    return lines[0] if lines else "unknown"
