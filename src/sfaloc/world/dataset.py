"""The simulated dataset of the paper's Sec. IV-A: render, unwrap, store, verify, resume.

    python -m sfaloc.world.dataset --profile paper          # 10 recordings x 279 views, 300 x 300
    python -m sfaloc.world.dataset --profile quick --all    # quick's dataset and its seeded worlds

Layout of ``data/<name>/`` (one folder per dataset):

- ``spec.json``       what this folder is being filled with (parameters + generator code hash);
                      written first, so that a different dataset is never mixed in.
- ``omni/cNN/fFFF.png`` the omnidirectional renders (RGB, kept for figures) and
  ``omni/cNN/frames.json``, the SHA-256 of every finished frame (the resume journal).
- ``recording-NN.npz`` one file per recording: ``panoramas`` (N, 60, 600) uint8 grey,
                      ``panoramas_rgb`` (N, 60, 600, 3) uint8, ``poses`` (N, 3) true (x, y, yaw),
                      ``odometry`` (N, 3), ``condition`` (JSON text of the condition).
- ``top_view.png``    an orthographic top view of the scene for figures (+ its extent).
- ``manifest.json``   written last: every parameter, the seed, the scene, the conditions,
                      package versions and the SHA-256 of every file. Its presence marks the
                      dataset complete; :func:`load_dataset` verifies the checksums.

Every file is written atomically (temporary file + rename). An interrupted run resumes at the
first frame without a valid journal entry; since Cycles renders are deterministic for a fixed
seed, the result is byte-identical to an uninterrupted run. A damaged or truncated file is
detected by its checksum and redone.
"""
from __future__ import annotations

import argparse
import dataclasses
import functools
import hashlib
import json
import shutil
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sfaloc import atomic
from sfaloc.paths import dataset_dir, shown
from sfaloc.profiles import dataset_fields, dataset_names
from sfaloc.progress import progress

FORMAT_VERSION = 1
PANO_SHAPE = (60, 600)  # rows x columns of the paper's panoramas
# The files whose code decides the rendered frames: a change in any of them makes the frames of
# an existing dataset stale (spec.json and the manifest record their hash). The values the
# plan draws (conditions, poses) are hashed too, so a change of how they are drawn counts.
GENERATOR_MODULES = ("scene.py", "conditions.py", "render.py", "trajectory.py")
# The files whose code turns frames into the recording files (unwrap, grey, storage): a change
# re-assembles the recordings from the kept frames, without rendering again.
ASSEMBLY_MODULES = ("unwrap.py", "dataset.py")
CONDITION_SETS = ("lighting",)


class DatasetError(RuntimeError):
    """A dataset folder is missing, incomplete, damaged or holds a different dataset."""


#: Largest omnidirectional image side accepted (px): 7x the paper's 300, far beyond what the
#: 600 x 60 panorama can use; larger values are typing errors that would render for hours.
MAX_RESOLUTION = 2048


@dataclass(frozen=True)
class DatasetSpec:
    """Everything that decides a dataset's content (the thread count does not: renders are
    bit-identical across thread counts).

    Attributes:
        seed: seeds the scene layout, the lighting draws and the odometry noise.
        n_conditions: number of recordings (the paper: 10), each under its own condition.
        n_poses: images per recording (the paper: 279).
        resolution: side of the square omnidirectional image in px (the paper: 300).
        spp: Cycles samples per pixel (with OpenImageDenoise).
        shape: trajectory shape, see :mod:`sfaloc.world.trajectory`.
        odometry_noise: odometry error (0 = exact, as in the paper's simulation).
        camera_height: camera height above ground in metres (robot height).
        conditions: which condition set to draw: ``"lighting"`` = the paper's ranges.
    """

    seed: int = 0
    n_conditions: int = 4
    n_poses: int = 100
    resolution: int = 128
    spp: int = 2
    shape: str = "loop"
    odometry_noise: float = 0.0
    camera_height: float = 0.4
    conditions: str = "lighting"

    def validate(self) -> "DatasetSpec":
        """Return self, or raise ValueError saying which value is wrong and what is allowed."""
        from sfaloc.world.trajectory import SHAPES
        from sfaloc.world.unwrap import validate_omni_size

        def integer(v):  # True is an int to Python, and 128.0 is not a number of pixels
            return isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_))

        for name in ("n_conditions", "n_poses", "spp"):
            v = getattr(self, name)
            if not integer(v) or v <= 0:
                raise ValueError(f"{name} must be a positive integer, got {v!r}")
        if not integer(self.seed) or self.seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {self.seed!r}")
        for name in ("odometry_noise", "camera_height"):
            v = getattr(self, name)
            if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating)):
                raise ValueError(f"{name} must be a number, got {v!r}")
        if self.n_poses < 3:
            raise ValueError(f"n_poses must be >= 3 for a closed loop, got {self.n_poses}")
        if not integer(self.resolution):
            raise ValueError(f"resolution must be an integer number of pixels, got {self.resolution!r}")
        if self.resolution > MAX_RESOLUTION:
            raise ValueError(f"resolution {self.resolution} px is above {MAX_RESOLUTION} px (the paper uses 300; a "
                             f"view that big takes hours to render); choose at most {MAX_RESOLUTION}")
        validate_omni_size(int(self.resolution))
        if self.shape not in SHAPES:
            raise ValueError(f"unknown trajectory shape {self.shape!r}; choose one of {', '.join(SHAPES)}")
        if self.odometry_noise < 0:
            raise ValueError(f"odometry_noise must be >= 0, got {self.odometry_noise}")
        if not 0.05 <= self.camera_height <= 3.0:
            raise ValueError(f"camera_height must be in [0.05, 3] m, got {self.camera_height}")
        if self.conditions not in CONDITION_SETS:
            raise ValueError(f"unknown condition set {self.conditions!r}; choose one of {', '.join(CONDITION_SETS)}")
        return self

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "DatasetSpec":
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ValueError(f"unknown dataset parameter(s) {', '.join(unknown)}; known: {', '.join(sorted(names))}")
        return cls(**d)


@functools.lru_cache(maxsize=None)
def _hash_files(names: tuple) -> str:
    # Cached at the first call: a long run must record the code it is running, not an edit
    # made to the files while it runs.
    h = hashlib.sha256()
    here = Path(__file__).parent
    for name in names:
        h.update(name.encode() + b"\0" + (here / name).read_bytes())
    return h.hexdigest()


def code_hash() -> str:
    """SHA-256 over the source of the frame-generating modules (``GENERATOR_MODULES``)."""
    return _hash_files(GENERATOR_MODULES)


def assembly_hash() -> str:
    """SHA-256 over the source of the assembling modules (``ASSEMBLY_MODULES``)."""
    return _hash_files(ASSEMBLY_MODULES)


def _plan_hash(spec: DatasetSpec) -> str:
    scene, traj, conditions, odometry = _plan(spec)
    blob = json.dumps({"scene": scene.to_dict(), "poses": np.round(traj.poses, 9).tolist(),
                       "conditions": [c.to_dict() for c in conditions],
                       "odometry": [np.round(o, 9).tolist() for o in odometry]}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()


def _identity(spec: DatasetSpec) -> dict:
    return {"format_version": FORMAT_VERSION, "spec": spec.to_dict(), "code_hash": code_hash(),
            "plan_hash": _plan_hash(spec)}


@dataclass
class Recording:
    """One traversal of the route under one condition.

    Attributes:
        index: recording number (0-based).
        condition: the :class:`sfaloc.world.conditions.Condition` it was rendered under.
        panoramas: (N, 60, 600) uint8 grey panoramas.
        panoramas_rgb: (N, 60, 600, 3) uint8 RGB panoramas.
        poses: (N, 3) true (x [m], y [m], yaw [rad]).
        odometry: (N, 3) odometry (x, y, yaw); equals ``poses`` when the noise is 0.
        omni_dir: folder of the omnidirectional PNGs of this recording.
    """

    index: int
    condition: object
    panoramas: np.ndarray
    panoramas_rgb: np.ndarray
    poses: np.ndarray
    odometry: np.ndarray
    omni_dir: Path

    def omni(self, frame: int) -> np.ndarray:
        """The omnidirectional view of ``frame`` as (R, R, 3) uint8 RGB."""
        return _read_png(self.omni_dir / f"f{frame:03d}.png")

    def __len__(self) -> int:
        return len(self.poses)


@dataclass
class Dataset:
    """A complete, verified dataset as loaded by :func:`load_dataset`."""

    name: str
    path: Path
    spec: DatasetSpec
    manifest: dict
    recordings: list[Recording] = field(default_factory=list)

    @property
    def positions(self) -> np.ndarray:
        """(N, 2) true positions of the route (the same in every recording)."""
        return self.recordings[0].poses[:, :2]

    def top_view(self) -> tuple[np.ndarray, tuple[float, float, float, float]]:
        """(image (H, W, 3) uint8, extent (xmin, xmax, ymin, ymax) in metres) of the scene."""
        info = self.manifest["top_view"]
        return _read_png(self.path / "top_view.png"), tuple(info["extent"])


# --- small file helpers ----------------------------------------------------------------------
def _write_png(path: Path, rgb: np.ndarray) -> str:
    import cv2

    ok, buf = cv2.imencode(".png", np.ascontiguousarray(rgb[..., ::-1]))
    if not ok:
        raise DatasetError(f"could not encode {path}")
    data = buf.tobytes()
    with atomic.atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return hashlib.sha256(data).hexdigest()


def _read_png(path: Path) -> np.ndarray:
    import cv2

    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if img is None:
        raise DatasetError(f"cannot read image {path}: missing or damaged; regenerate the dataset")
    return img[..., ::-1].copy()


# --- generation ------------------------------------------------------------------------------
def _plan(spec: DatasetSpec):
    """Scene, trajectory, conditions and odometry of a spec (cheap, no rendering)."""
    from sfaloc.world.conditions import draw_lighting_conditions
    from sfaloc.world.scene import make_scene
    from sfaloc.world.trajectory import make_trajectory, simulate_odometry

    scene = make_scene(seed=spec.seed)
    traj = make_trajectory(spec.n_poses, shape=spec.shape)
    conditions = draw_lighting_conditions(spec.n_conditions, seed=spec.seed)
    odometry = [simulate_odometry(traj, spec.odometry_noise, seed=spec.seed * 1000 + c)
                for c in range(spec.n_conditions)]
    return scene, traj, conditions, odometry


def _claim_folder(path: Path, spec: DatasetSpec, overwrite: bool) -> None:
    """Make ``path`` hold (part of) exactly this dataset, or refuse."""
    ident = _identity(spec)
    spec_file = path / "spec.json"
    if path.exists() and any(path.iterdir()):
        old = atomic.read_json(spec_file)
        if old != ident:
            if not overwrite:
                what = "an unreadable or foreign folder" if old is None else _describe_difference(old, ident)
                raise DatasetError(
                    f"{path} already holds a different dataset ({what}). Pass --overwrite "
                    f"(overwrite=True) to replace it, or choose another --name.")
            shutil.rmtree(path)
    path.mkdir(parents=True, exist_ok=True)
    if atomic.read_json(spec_file) != ident:
        atomic.write_json(spec_file, ident)


def _describe_difference(old: dict, new: dict) -> str:
    diffs = [f"{k}: {old.get('spec', {}).get(k)!r} there, {v!r} asked"
             for k, v in new["spec"].items() if old.get("spec", {}).get(k) != v]
    if old.get("code_hash") != new["code_hash"] or old.get("plan_hash") != new["plan_hash"]:
        diffs.append("made by a different version of the generator code")
    if old.get("format_version") != new["format_version"]:
        diffs.append("another storage format")
    return "; ".join(diffs) or "different identity"


def _valid_frames(folder: Path) -> dict:
    """The journal of finished frames whose PNG still matches its checksum."""
    journal = atomic.read_json(folder / "frames.json") or {}
    valid = {}
    for name, digest in journal.items():
        f = folder / name
        if f.exists() and atomic.sha256(f) == digest:
            valid[name] = digest
    return valid


def seconds_per_view(resolution: int, spp: int, threads: int = 2) -> float:
    """A rough render time per view (s) for the start-of-render message: a line through two
    timings of ``make bench`` on the 2-core development machine (fixed cost + pixels x samples),
    scaled by the thread count. Only for telling a user what to expect, never for a result."""
    return (0.08 + 1.56e-6 * resolution ** 2 * spp) * 2 / max(1, min(threads, 2))


def _duration(seconds: float) -> str:
    return f"{seconds:.0f} s" if seconds < 90 else f"{seconds / 60:.0f} min"


def generate_dataset(name: str, spec: DatasetSpec, overwrite: bool = False, threads: int = 2,
                     max_new_frames: int | None = None, show_progress: bool = True) -> Path:
    """Render (or finish rendering) dataset ``name`` under ``data/`` and return its folder.

    A complete dataset with this spec and code is left as it is (returns at once). An
    incomplete one resumes where it stopped. ``max_new_frames`` stops after that many new
    renders (the dataset stays incomplete: used to test resumption). Raises ValueError for a
    bad spec and DatasetError when the folder holds a different dataset.
    """
    spec.validate()
    if not name or "/" in name or name.startswith("."):
        raise ValueError(f"dataset name must be a plain folder name, got {name!r}")
    if threads < 1:
        raise ValueError(f"threads must be >= 1, got {threads}")
    path = dataset_dir(name)
    if not _is_complete(path) or atomic.read_json(path / "spec.json") != _identity(spec):
        import importlib.util

        if importlib.util.find_spec("bpy") is None:  # refuse before writing anything
            from sfaloc.world.render import BpyMissingError

            raise BpyMissingError("bpy (Blender as a Python module) is not installed, so the dataset cannot be "
                                  "rendered. Run `make venv` (installs bpy==5.0.1 from requirements.lock; needs "
                                  "Python 3.11) and use .venv/bin/python.")
    _claim_folder(path, spec, overwrite)
    if _is_complete(path):
        return path
    scene, traj, conditions, odometry = _plan(spec)

    todo = []
    for c in range(spec.n_conditions):
        folder = path / "omni" / f"c{c:02d}"
        folder.mkdir(parents=True, exist_ok=True)
        valid = _valid_frames(folder)
        todo += [(c, f) for f in range(spec.n_poses) if f"f{f:03d}.png" not in valid]
    need_top = not (path / "top_view.png").exists() or atomic.read_json(path / "top_view.json") is None
    if todo:  # say so before a render that may take half an hour starts
        total = spec.n_conditions * spec.n_poses
        state = "missing" if len(todo) == total else f"incomplete ({total - len(todo)} of {total} views on disk)"
        print(f"dataset {name!r} {state}: rendering {len(todo)} views at {spec.resolution} px, {spec.spp} spp, "
              f"roughly {_duration(len(todo) * seconds_per_view(spec.resolution, spec.spp, threads))}; "
              "an interrupted render resumes where it stopped", flush=True)
    renderer = None
    try:
        if todo or need_top:
            from sfaloc.world.render import Renderer

            renderer = Renderer(scene, resolution=spec.resolution, spp=spec.spp, threads=threads,
                                seed=spec.seed, camera_height=spec.camera_height)
        if need_top:
            renderer.apply_condition(conditions[0])
            img, extent = renderer.render_top_view()
            _write_png(path / "top_view.png", img)
            atomic.write_json(path / "top_view.json", {"extent": [float(e) for e in extent],
                                                       "sha256": atomic.sha256(path / "top_view.png")})
        current = None
        rendered = 0
        iterator = progress(todo, total=len(todo), desc=f"rendering {name}") if show_progress else todo
        for c, f in iterator:
            if max_new_frames is not None and rendered >= max_new_frames:
                return path
            if current != c:
                renderer.apply_condition(conditions[c])
                current = c
            x, y, yaw = traj.poses[f]
            img = renderer.render_view(float(x), float(y), float(yaw))
            folder = path / "omni" / f"c{c:02d}"
            digest = _write_png(folder / f"f{f:03d}.png", img)
            journal = atomic.read_json(folder / "frames.json") or {}
            journal[f"f{f:03d}.png"] = digest
            atomic.write_json(folder / "frames.json", journal)
            rendered += 1
    finally:
        if renderer is not None:
            renderer.close()
    _assemble(path, spec, scene, traj, conditions, odometry)
    return path


def _assemble(path: Path, spec: DatasetSpec, scene, traj, conditions, odometry) -> None:
    """Unwrap every recording into its npz file and write the manifest (last)."""
    from sfaloc.world.unwrap import make_unwrap_maps, to_grey, unwrap

    maps = make_unwrap_maps(spec.resolution)
    files = {}
    for c, cond in enumerate(conditions):
        folder = path / "omni" / f"c{c:02d}"
        valid = _valid_frames(folder)
        if len(valid) != spec.n_poses:
            raise DatasetError(f"{folder}: {spec.n_poses - len(valid)} frames missing or damaged; rerun to redo them")
        omni = [_read_png(folder / f"f{f:03d}.png") for f in range(spec.n_poses)]
        rgb = np.stack([unwrap(o, maps) for o in omni])
        # Grey panoramas: grey first, then unwrap — the order the robot's localizer uses
        # (sfaloc.localization.localizer), since converting 60 x 600 after the remap would cost 3x the remap.
        grey = np.stack([unwrap(to_grey(o), maps) for o in omni])
        assert grey.shape[1:] == PANO_SHAPE, grey.shape
        rec = path / f"recording-{c:02d}.npz"
        atomic.write_npz(rec, panoramas=grey, panoramas_rgb=rgb, poses=traj.poses, odometry=odometry[c],
                         condition=np.array(json.dumps(cond.to_dict(), sort_keys=True)))
        files[rec.name] = atomic.sha256(rec)
        files[f"omni/c{c:02d}/frames.json"] = atomic.sha256(folder / "frames.json")
    top = atomic.read_json(path / "top_view.json")
    files["top_view.png"] = atomic.sha256(path / "top_view.png")
    manifest = {
        **_identity(spec),
        "assembly_hash": assembly_hash(),
        "name": path.name,
        "n_recordings": spec.n_conditions,
        "panorama_shape": list(PANO_SHAPE),
        "scene": scene.to_dict(),
        "conditions": [c.to_dict() for c in conditions],
        "trajectory": {"shape": traj.shape, "poses": np.round(traj.poses, 6).tolist()},
        "unwrap": {"omni_size": maps.omni_size, "pano_width": maps.pano_width, "pano_height": maps.pano_height,
                   "elev_top_deg": maps.elev_top_deg, "elev_bottom_deg": maps.elev_bottom_deg, "fov_deg": maps.fov_deg},
        "top_view": {"extent": top["extent"]},
        "packages": atomic.package_versions(),
        "checksums": files,
    }
    atomic.write_json(path / "manifest.json", manifest)


def _view_problems(path: Path, manifest: dict) -> list[str]:
    """The rendered views of a dataset that are missing or do not match their recording's journal
    (``omni/cNN/frames.json``), one line per recording that has any."""
    spec = manifest.get("spec", {})
    problems = []
    for c in range(int(spec.get("n_conditions", 0))):
        valid = _valid_frames(path / "omni" / f"c{c:02d}")
        bad = [f"f{f:03d}.png" for f in range(int(spec.get("n_poses", 0))) if f"f{f:03d}.png" not in valid]
        if bad:
            shown = ", ".join(bad[:3]) + (f" and {len(bad) - 3} more" if len(bad) > 3 else "")
            problems.append(f"omni/c{c:02d}: view(s) {shown} missing or damaged (checksum against frames.json)")
    return problems


def _is_complete(path: Path) -> bool:
    m = atomic.read_json(path / "manifest.json")
    return (bool(m) and m.get("assembly_hash") == assembly_hash()
            and all((path / f).exists() and atomic.sha256(path / f) == d for f, d in m["checksums"].items())
            and not _view_problems(path, m))


def verify_dataset(name: str, views: bool = True) -> list[str]:
    """The list of problems with dataset ``name`` (empty when complete and intact).

    ``views``: also check every rendered view against its recording's journal (a few seconds for
    the paper's 2 790 views). Loading for an experiment skips that: it reads the recordings'
    panoramas, whose checksums are always checked; the CLI's ``--verify`` and a render check all.
    """
    path = dataset_dir(name)
    m = atomic.read_json(path / "manifest.json")
    if m is None:
        return [f"{path}/manifest.json missing or unreadable: the dataset is incomplete"]
    problems = []
    if m.get("code_hash") != code_hash():
        problems.append("made by a different version of the generator code (stale)")
    elif m.get("assembly_hash") != assembly_hash():
        problems.append("assembled by a different version of the unwrap/storage code (stale; "
                        "regenerating re-assembles it from the kept frames)")
    for f, d in m["checksums"].items():
        p = path / f
        if not p.exists():
            problems.append(f"{f} missing")
        elif atomic.sha256(p) != d:
            problems.append(f"{f} damaged (checksum mismatch)")
    return problems + (_view_problems(path, m) if views else [])


def load_dataset(name: str, check: bool = True) -> Dataset:
    """Load the complete dataset ``name`` from ``data/<name>/``, verifying every checksum.

    Raises DatasetError with the reason and the command that fixes it.
    """
    from sfaloc.world.conditions import Condition

    path = dataset_dir(name)
    if check:
        problems = verify_dataset(name, views=False)
        if problems:
            raise DatasetError(f"dataset {name!r} in {path} is not usable: " + "; ".join(problems)
                               + f". Regenerate it: python -m sfaloc.world.dataset --profile <profile> --dataset {name} "
                                 "(or run notebook 01)")
    m = atomic.read_json(path / "manifest.json")
    if m is None:
        raise DatasetError(f"dataset {name!r} in {path} has no manifest; generate it first")
    recs = []
    for c in range(m["n_recordings"]):
        with np.load(path / f"recording-{c:02d}.npz", allow_pickle=False) as z:
            recs.append(Recording(
                index=c, condition=Condition.from_dict(json.loads(str(z["condition"]))),
                panoramas=z["panoramas"], panoramas_rgb=z["panoramas_rgb"], poses=z["poses"],
                odometry=z["odometry"], omni_dir=path / "omni" / f"c{c:02d}"))
    return Dataset(name=name, path=path, spec=DatasetSpec.from_dict(m["spec"]), manifest=m, recordings=recs)


def render_extra_views(ds: Dataset, poses: np.ndarray, condition: int = 0, threads: int = 2) -> np.ndarray:
    """Omnidirectional views of ``ds``'s scene at arbitrary ``poses`` (K, 3) under one condition.

    For measurements the route does not contain (e.g. one place seen at several headings). The
    renders use the dataset's own scene, resolution, samples and seed, and are cached in
    ``data/<name>/extra/`` keyed by the poses, the condition and the dataset's identity.
    Returns (K, R, R, 3) uint8 RGB.
    """
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    key = hashlib.sha256(json.dumps({"poses": np.round(poses, 6).tolist(), "condition": int(condition),
                                     "identity": _identity(ds.spec)}, sort_keys=True).encode()).hexdigest()[:20]
    path = ds.path / "extra" / f"views-{key}.npz"
    if path.exists():
        try:
            with np.load(path, allow_pickle=False) as z:
                return z["views"]
        except (OSError, ValueError, KeyError):
            path.unlink(missing_ok=True)  # damaged: render again
    from sfaloc.world.render import Renderer

    scene, _, conditions, _ = _plan(ds.spec)
    with Renderer(scene, resolution=ds.spec.resolution, spp=ds.spec.spp, threads=threads, seed=ds.spec.seed,
                  camera_height=ds.spec.camera_height) as r:
        r.apply_condition(conditions[condition])
        views = np.stack([r.render_view(float(x), float(y), float(yaw)) for x, y, yaw in poses])
    atomic.write_npz(path, views=views)
    return views


def ensure_dataset(name: str, profile: str = "quick", threads: int = 2) -> Dataset:
    """Load dataset ``name``; if it is missing or incomplete, generate it with ``profile``'s spec.

    Notebooks after 01 call this, so that each can be opened on its own; under ``make`` the
    dataset already exists and this only loads it.
    """
    path = dataset_dir(name)
    m = atomic.read_json(path / "manifest.json")
    if m is None or verify_dataset(name, views=False):
        # An existing dataset is redone with its own spec (damaged: only the damaged files; made
        # by other generator code: replaced whole); a missing one is made with the profile's.
        spec = DatasetSpec.from_dict(m["spec"]) if m is not None else profile_spec(profile, name)[1]
        generate_dataset(name, spec, threads=threads, overwrite=m is not None)
    return load_dataset(name)


# --- command line ----------------------------------------------------------------------------
def profile_spec(profile: str, name: str | None = None) -> tuple[str, DatasetSpec]:
    """(dataset name, checked spec) of one of ``profile``'s datasets (default: its main one,
    ``dataset:`` in ``params/<profile>.yaml``; others by name from its ``datasets:``)."""
    name, fields = dataset_fields(profile, name)
    return name, DatasetSpec.from_dict(fields).validate()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m sfaloc.world.dataset",
        description="Render the simulated dataset (paper Sec. IV-A): a garden scene in Blender, a closed "
                    "route of omnidirectional views under randomly drawn lighting, unwrapped to 600 x 60 "
                    "panoramas. Resumes an interrupted run; a complete dataset is left untouched. The "
                    "dataset's parameters are declared once, in params/<profile>.yaml (section dataset:, "
                    "and datasets: for more worlds); to render other values, copy a profile and edit it.")
    ap.add_argument("--profile", default="quick",
                    help="parameter profile: params/<profile>.yaml (quick: 4 conditions x 100 poses at 128 px; "
                         "paper: 10 x 279 at 300 px; default: quick)")
    ap.add_argument("--dataset", help="which of the profile's datasets: its main one (default) or a name "
                                      "under its datasets: section")
    ap.add_argument("--all", action="store_true", help="every dataset of the profile, the main one first")
    ap.add_argument("--threads", type=int, default=2, help="render threads (does not change the images)")
    ap.add_argument("--overwrite", action="store_true", help="replace a different dataset already in the folder")
    ap.add_argument("--verify", action="store_true", help="only check an existing dataset's files and views")
    args = ap.parse_args(argv)
    try:
        if args.all and args.dataset:
            raise ValueError("give --dataset NAME or --all, not both")
        names = dataset_names(args.profile) if args.all else [args.dataset]
        status = 0
        for wanted in names:
            name, spec = profile_spec(args.profile, wanted)
            if args.verify:
                problems = verify_dataset(name)
                for p in problems:
                    print(f"problem: {p}", file=sys.stderr)
                print(f"{shown(dataset_dir(name))}: {'OK' if not problems else 'NOT OK'}")
                status = status or (1 if problems else 0)
                continue
            path = generate_dataset(name, spec, overwrite=args.overwrite, threads=args.threads)
            print(f"dataset complete: {shown(path)}")
    except (ValueError, DatasetError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except ImportError as err:
        print(f"error: {err}", file=sys.stderr)
        return 3
    return status


if __name__ == "__main__":
    sys.exit(main())
