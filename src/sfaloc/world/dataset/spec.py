"""What a dataset is: its spec (the parameters that decide its content) and its identity.

The identity decides whether a folder under ``data/`` already holds a dataset: the spec, the
hash of its *plan* (the scene, route, conditions and odometry the spec draws: a change of how
they are drawn shows here), the renderer's hand-bumped ``RENDER_VERSION`` (guarded by the golden
render test) and the storage format. Source code is not part of it: a comment or any other edit
that leaves the plan and the pixels alone re-renders nothing. The source hash of the world's
modules is kept as provenance only (:func:`provenance_note`).
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass

import numpy as np

from sfaloc.cache import code_identity, source_hash
from sfaloc.profiles import dataset_fields

FORMAT_VERSION = 1
PANO_SHAPE = (60, 600)  # rows x columns of the paper's panoramas
# "lighting": the paper's simulated recordings (random lamp energy, position, red);
# "year": visits over a year at a site (sun, sky, fog, snow, season, moved furniture; sfaloc.world.year).
CONDITION_SETS = ("lighting", "year")
# The modules whose output the renders are made of; hashed as provenance only (see above).
WORLD_MODULES = ("sfaloc.world.scene", "sfaloc.world.conditions", "sfaloc.world.trajectory", "sfaloc.world.render")
# The code that turns kept frames into the recording files: a change of what it does re-assembles
# the recordings from the frames on disk, without rendering again (comments and docstrings aside).
ASSEMBLY_MODULES = ("sfaloc.world.unwrap", "sfaloc.world.dataset.assemble")
# Datasets made before the renderer had a version recorded the source hash of the generating
# modules instead: these are the code (of b95b32a and d0a2f96, before and after the move into
# subpackages) whose pixels RENDER_VERSION 1 reproduces bit for bit.
LEGACY_RENDER_VERSIONS = {"cfeebe057544476ca6d17341fc5882e0bf0a2e69aa5381439c5346bc0e4c97fc": 1,
                          "6f40a20f8ca7bd6d01f05d2b8787b51227b5a984f0b509b2679452979d0956fa": 1}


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
        conditions: which condition set to draw: ``"lighting"`` = the paper's ranges, ``"year"`` =
            visits over a year (:mod:`sfaloc.world.year`).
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


def make_plan(spec: DatasetSpec):
    """(scene, trajectory, conditions, odometry) of a spec: everything the renders are made of,
    drawn from the seed (cheap, no rendering). ``odometry`` is a list of (N, 3) arrays, one per
    recording."""
    from sfaloc.world.conditions import draw_lighting_conditions
    from sfaloc.world.year import draw_year_conditions
    from sfaloc.world.scene import make_scene
    from sfaloc.world.trajectory import make_trajectory, simulate_odometry

    scene = make_scene(seed=spec.seed)
    traj = make_trajectory(spec.n_poses, shape=spec.shape)
    draw = {"lighting": draw_lighting_conditions, "year": draw_year_conditions}[spec.conditions]
    conditions = draw(spec.n_conditions, seed=spec.seed)
    odometry = [simulate_odometry(traj, spec.odometry_noise, seed=spec.seed * 1000 + c)
                for c in range(spec.n_conditions)]
    return scene, traj, conditions, odometry


def plan_hash(spec: DatasetSpec) -> str:
    """SHA-256 of the spec's plan (:func:`make_plan`), rounded to 1e-9 so that it is stable."""
    scene, traj, conditions, odometry = make_plan(spec)
    # json.dumps with its default separators: the form every recorded plan hash was made with.
    blob = json.dumps({"scene": scene.to_dict(), "poses": np.round(traj.poses, 9).tolist(),
                       "conditions": [c.to_dict() for c in conditions],
                       "odometry": [np.round(o, 9).tolist() for o in odometry]}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()


def render_version() -> int:
    """The renderer's version (``RENDER_VERSION`` of :mod:`sfaloc.world.render`)."""
    from sfaloc.world.render import RENDER_VERSION

    return int(RENDER_VERSION)


def identity(spec: DatasetSpec) -> dict:
    """What a folder must record (``spec.json``) to hold this spec's dataset."""
    return {"format_version": FORMAT_VERSION, "spec": spec.to_dict(), "plan_hash": plan_hash(spec),
            "render_version": render_version()}


def recorded_identity(stored: dict | None) -> dict | None:
    """The identity a folder's ``spec.json`` records, in today's form: a legacy record (a source
    hash instead of a render version) whose hash is a known one is read as that version."""
    if not isinstance(stored, dict):
        return None
    legacy = stored.get("code_hash")
    if "render_version" not in stored and legacy in LEGACY_RENDER_VERSIONS:
        stored = {k: v for k, v in stored.items() if k != "code_hash"}
        stored["render_version"] = LEGACY_RENDER_VERSIONS[legacy]
    return stored


def assembly_identity() -> str:
    """Code identity of the assembling modules (``ASSEMBLY_MODULES``)."""
    return code_identity(*ASSEMBLY_MODULES)


def world_source_hash() -> str:
    """SHA-256 over the bytes of the world's modules (``WORLD_MODULES``): provenance only."""
    return source_hash(*WORLD_MODULES)


def provenance_note(manifest: dict) -> str | None:
    """A line for the user when the dataset was made by other world source files than these
    (never a reason to render again: the pixels are guarded by ``RENDER_VERSION``), else None."""
    made = manifest.get("source_hash")
    if made is None or made == world_source_hash():
        return None
    return ("note: the world's source files differ from those that made this dataset (provenance only: "
            "the scene, route and conditions it draws and the render version are the same, so it is valid)")


def profile_spec(profile: str, name: str | None = None) -> tuple[str, DatasetSpec]:
    """(dataset name, checked spec) of one of ``profile``'s datasets (default: its main one,
    ``dataset:`` in ``params/<profile>.yaml``; others by name from its ``datasets:``)."""
    name, fields = dataset_fields(profile, name)
    return name, DatasetSpec.from_dict(fields).validate()
