"""What a dataset will cost, estimated from its spec before anything is written: the memory the
command will need at its peak, the disk the finished folder takes and the time the render takes;
and the refusal, in one line, of a spec that would exceed what this machine has.

The memory and disk estimates are upper bounds (they count every buffer the assembly holds at
once, and PNGs as if they did not compress), so that no spec makes the command use more than its
estimate said; ``tests/world/test_dataset_doors.py`` checks both against a small real render. The
time is the rough per-view figure of the start-of-render message (:func:`seconds_per_view`): it
refuses what would take days, not what takes an hour.
"""
from __future__ import annotations

import os
import shutil
from dataclasses import dataclass
from pathlib import Path

from sfaloc.world.dataset.spec import PANO_SHAPE, DatasetSpec

#: A render may take at most this long by default (hours, on this machine's estimate): a day, 30x
#: the paper dataset's ~15 min; more is a typing error (``spp: 100000000``) or wants
#: ``--max-hours``.
MAX_RENDER_HOURS = 24.0
#: The process before its first view (Python, numpy, OpenCV, bpy and the garden scene in Blender):
#: a tiny dataset's whole render peaks at ~410 MiB (ru_maxrss, 2026 development machine) on a quiet
#: machine, but at 886 MiB and at 1375 MiB in two fresh clones' `make test` that ran beside a paper
#: `make reproduce` (the same render run again on the quiet machine: 409 MiB): how far Blender's
#: render memory peaks depends on the load. 2 GiB bounds every peak measured.
PROCESS_BYTES = 2048 * 2 ** 20
#: Cycles' render buffers and OpenImageDenoise's, per pixel of the omnidirectional image (float
#: passes, the denoiser's albedo and normal images and its working copies).
RENDER_BYTES_PER_PIXEL = 256
#: The plan of one view (the route's and the odometry's poses, and the Python floats and JSON text
#: of the plan hash that are made of them).
PLAN_BYTES_PER_VIEW = 1024
#: A recording that drives its own path (``route_noise`` > 0) at half speed takes up to twice the
#: views of the route (:func:`sfaloc.world.trajectory.drive_route` clips the speed to 0.5..1.5).
OWN_PATH_VIEWS = 2
GB = 1e9


@dataclass(frozen=True)
class Estimate:
    """The estimate of one dataset: upper bounds of ``memory`` (bytes, the command's peak resident
    memory) and ``disk`` (bytes of the finished folder), and ``seconds`` (the render's rough wall
    time here)."""

    memory: int
    disk: int
    seconds: float


def views_per_recording(spec: DatasetSpec) -> int:
    """The most views one recording of ``spec`` can have (``n_poses``, or twice that for
    recordings that drive their own paths)."""
    return int(spec.n_poses) * (OWN_PATH_VIEWS if spec.route_noise > 0 else 1) + 1


def seconds_per_view(resolution: int, spp: int, threads: int = 2) -> float:
    """A rough render time per view (s) for the start-of-render message and the time bound: on the 2-core
    development machine (2026-12-16), a line (fixed cost + pixels x samples) through ``make
    bench``'s frames at 150 px, 2 spp and 300 px, 4 spp (0.060 and 0.275 s), plus the 0.034 s a
    view costs the dataset step beyond its frame (the paper dataset's 2 790 views took 861 s in a
    fresh clone's ``make reproduce``); scaled by the thread count. Only for telling a user what
    to expect and refusing what would take days, never for a result."""
    return (0.063 + 6.8e-7 * resolution ** 2 * spp) * 2 / max(1, min(threads, 2))


def estimate(spec: DatasetSpec, threads: int = 2, workers: int | None = None) -> Estimate:
    """The :class:`Estimate` of rendering and assembling ``spec`` with ``threads`` Blender threads
    (per worker with ``workers``, a local Dask cluster whose worker processes each hold a renderer
    on this machine)."""
    n = views_per_recording(spec)
    views = n * int(spec.n_conditions)
    omni = int(spec.resolution) ** 2 * 3  # one RGB view, uint8
    pano = PANO_SHAPE[0] * PANO_SHAPE[1]  # one grey panorama, uint8; the RGB one is 3x
    # The assembly of one recording holds its views, the RGB and grey panoramas as lists and as
    # stacked arrays, and the previous recording's stacked panoramas until they are replaced.
    assembly = n * (omni + 2 * 4 * pano + 4 * pano)
    renderer = PROCESS_BYTES + int(spec.resolution) ** 2 * RENDER_BYTES_PER_PIXEL
    memory = renderer * (1 + (workers or 0)) + views * PLAN_BYTES_PER_VIEW + assembly
    # Every view as a PNG that does not compress, its panoramas (grey + RGB) and poses, the top view.
    disk = views * (omni + 4 * pano + 2 * 3 * 8) + omni + 2 ** 20
    parallel = max(1, workers or 1)
    seconds = views * seconds_per_view(int(spec.resolution), int(spec.spp), max(1, threads)) / parallel
    return Estimate(memory=int(memory), disk=int(disk), seconds=float(seconds))


def available_memory() -> int:
    """Bytes of memory this machine can give a new process now (``MemAvailable`` of
    /proc/meminfo; elsewhere the free pages)."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")


def free_disk(path: Path) -> int:
    """Bytes free on the file system that ``path`` (or its nearest existing parent) is on."""
    existing = Path(path).resolve()
    while not existing.exists():
        existing = existing.parent
    return shutil.disk_usage(existing).free


def folder_bytes(path: Path) -> int:
    """Bytes of the files already under ``path`` (0 when it does not exist): a resumed render
    needs only the rest."""
    path = Path(path)
    if not path.is_dir():
        return 0
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file() and not p.is_symlink())


def _size(n: float) -> str:
    return f"{n / GB:.1f} GB" if n >= 0.1 * GB else f"{n / 2 ** 20:.0f} MB"


def _hours(seconds: float) -> str:
    return f"{seconds / 3600:.1f} h" if seconds < 1e6 * 3600 else f"{seconds / 3600:.1e} h"


def check_budget(spec: DatasetSpec, folder: Path, threads: int = 2, workers: int | None = None,
                 cluster: bool = False, max_hours: float = MAX_RENDER_HOURS) -> Estimate:
    """Refuse (ValueError, one sentence per bound exceeded, with the estimate, the limit and the
    remedy) a dataset whose estimate exceeds this machine's available memory, the free disk
    under ``folder`` (less what the folder already holds) or ``max_hours``; else return the
    estimate. ``cluster``: the views are rendered on a running Dask cluster, whose size is not
    known here, so the time is not bounded (the memory and disk are this machine's)."""
    if isinstance(max_hours, bool) or not isinstance(max_hours, (int, float)) or not max_hours > 0:
        raise ValueError(f"--max-hours must be a number of hours > 0, got {max_hours!r}")
    est = estimate(spec, threads, workers)
    size = (f"{spec.n_conditions} recordings x {spec.n_poses} poses at {spec.resolution} px, "
            f"{spec.spp} spp")
    over = []
    memory = available_memory()
    if est.memory > memory:
        over.append(f"would need ~{_size(est.memory)} of memory, this machine has {_size(memory)} available; "
                    "lower n_poses, n_conditions or resolution in the profile's dataset"
                    + (" (or use fewer --workers)" if workers else ""))
    disk = free_disk(folder)
    needed = est.disk - folder_bytes(folder)
    if needed > disk:
        over.append(f"would need ~{_size(needed)} of disk, {_size(disk)} are free there; free some space, set "
                    "SFALOC_DATA to a larger disk, or lower n_poses, n_conditions or resolution")
    if not cluster and est.seconds > max_hours * 3600:
        over.append(f"would take ~{_hours(est.seconds)} to render here, more than the limit of {max_hours:g} h "
                    "(--max-hours); lower spp, resolution or n_poses, or raise --max-hours")
    if over:
        raise ValueError(f"dataset {folder.name!r} ({size}) " + "; and it ".join(over))
    return est
