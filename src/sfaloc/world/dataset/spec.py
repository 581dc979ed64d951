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
import datetime as dt
import hashlib
import json
from dataclasses import dataclass, field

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
#: Largest seed accepted: Blender's seeds are signed 32-bit integers (2**31 - 1), and a seed the
#: renderer refuses must be refused before the dataset's folder is claimed.
MAX_SEED = 2 ** 31 - 1
#: Most recordings accepted: 100x the paper's 10 (and 40x the year's 24); each is a folder of views.
MAX_CONDITIONS = 1000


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
        odometry_noise: the wheel odometry's error level (0 = exact, as in the paper's simulation;
            1 = :data:`sfaloc.world.trajectory.WHEEL_ERRORS`, which the level multiplies).
        route_noise: 0 (the paper's simulation): every recording visits the same poses of the
            route; > 0: each recording drives its own path along it, with this standard deviation
            (m) of the lateral deviation, a varying speed and so its own number of views
            (:func:`sfaloc.world.trajectory.drive_route`).
        camera_height: camera height above ground in metres (robot height).
        conditions: which condition set to draw: ``"lighting"`` = the paper's ranges, ``"year"`` =
            visits over a year (:mod:`sfaloc.world.year`).
        year: options of the year's draw (``latitude``, ``longitude``, ``timezone``, ``start``,
            ``sky``: :func:`sfaloc.world.year.year_options`); empty = our site and schedule.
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
    route_noise: float = 0.0
    year: dict = field(default_factory=dict)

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
        if self.seed > MAX_SEED:
            raise ValueError(f"seed {self.seed} is above {MAX_SEED} (2**31 - 1, the largest seed Blender takes); "
                             f"choose a seed in 0..{MAX_SEED}")
        if self.n_conditions > MAX_CONDITIONS:
            raise ValueError(f"n_conditions {self.n_conditions} is above {MAX_CONDITIONS} (one folder of views per "
                             f"recording; the paper has 10); choose at most {MAX_CONDITIONS}")
        for name in ("odometry_noise", "camera_height", "route_noise"):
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
        from sfaloc.world.trajectory import MAX_DEVIATION_M

        if not 0.0 <= self.route_noise <= MAX_DEVIATION_M:
            raise ValueError(f"route_noise must be in [0, {MAX_DEVIATION_M}] m (the standard deviation of each "
                             f"recording's lateral deviation from the route), got {self.route_noise}")
        if not 0.05 <= self.camera_height <= 3.0:
            raise ValueError(f"camera_height must be in [0.05, 3] m, got {self.camera_height}")
        if self.conditions not in CONDITION_SETS:
            raise ValueError(f"unknown condition set {self.conditions!r}; choose one of {', '.join(CONDITION_SETS)}")
        if not isinstance(self.year, dict):
            raise ValueError(f"year must be a mapping of year options, got {self.year!r}")
        if self.year and self.conditions != "year":
            raise ValueError(f"year options are given but conditions is {self.conditions!r}; set conditions: year "
                             "or drop the year options")
        if self.conditions == "year":
            from sfaloc.world.year import draw_year, year_options

            # the options and the schedule they make (a sun below the horizon is found here)
            draw_year(int(self.n_conditions), int(self.seed), **year_options(self.year))
        return self

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "DatasetSpec":
        """The spec of a mapping of its fields; ValueError for another shape or an unknown field."""
        if not isinstance(d, dict):
            raise ValueError(f"a dataset spec must be a mapping of parameters, got {type(d).__name__}")
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ValueError(f"unknown dataset parameter(s) {', '.join(unknown)}; known: {', '.join(sorted(names))}")
        if isinstance(d.get("year"), dict):  # YAML reads 2019-03-01 as a date: keep the spec JSON text
            d = {**d, "year": {k: v.isoformat() if isinstance(v, (dt.date, dt.datetime)) else v
                               for k, v in d["year"].items()}}
        return cls(**d)


def make_plan(spec: DatasetSpec):
    """(scene, routes, conditions, odometry) of a spec: everything the renders are made of, drawn
    from the seed (cheap, no rendering). ``routes`` is a list of one
    :class:`~sfaloc.world.trajectory.Trajectory` per recording (the same one for all when
    ``route_noise`` is 0), ``odometry`` a list of (N_c, 3) arrays, one per recording (its errors
    grow on wet ground: the condition's ``wetness``)."""
    from sfaloc.world.conditions import draw_lighting_conditions
    from sfaloc.world.scene import make_scene
    from sfaloc.world.trajectory import drive_route, make_trajectory

    scene = make_scene(seed=spec.seed)
    if spec.conditions == "year":
        conditions = [v.condition for v in year_visits(spec, scene)]
    else:
        conditions = draw_lighting_conditions(spec.n_conditions, seed=spec.seed)
    if spec.route_noise == 0:
        routes = [make_trajectory(spec.n_poses, shape=spec.shape)] * spec.n_conditions
    else:
        routes = [drive_route(spec.n_poses, spec.route_noise, seed=[spec.seed, 1, c], shape=spec.shape)
                  for c in range(spec.n_conditions)]
    odometry = [recording_odometry(spec, c, routes[c], conditions[c]) for c in range(spec.n_conditions)]
    return scene, routes, conditions, odometry


def year_visits(spec: DatasetSpec, scene=None) -> list:
    """The :class:`sfaloc.world.year.Visit` of each recording of a ``conditions: year`` spec (what
    its conditions are drawn from: the spec's year options, and the things that come and go of
    its ``scene``, made from the seed when not given)."""
    from sfaloc.world.scene import make_scene
    from sfaloc.world.year import draw_year, year_options

    if spec.conditions != "year":
        raise ValueError(f"a {spec.conditions!r} dataset has no year of visits; give a spec with conditions: year")
    scene = make_scene(seed=spec.seed) if scene is None else scene
    transients = tuple((o.name, o.kind) for o in scene.objects if o.transient)
    return draw_year(spec.n_conditions, seed=spec.seed, transients=transients, **year_options(spec.year))


def recording_odometry(spec: DatasetSpec, c: int, route, condition, level: float | None = None) -> np.ndarray:
    """The wheel odometry (N, 3) of recording ``c`` driving ``route`` (a Trajectory) under
    ``condition`` (its ``wetness`` makes the wheels slip), at error ``level`` (None: the spec's
    ``odometry_noise``, as the dataset stores it; another level draws the same recording's errors
    scaled, for a sweep over drift without rendering)."""
    from sfaloc.world.trajectory import simulate_odometry

    level = spec.odometry_noise if level is None else level
    return simulate_odometry(route, level, seed=spec.seed * 1000 + c, wetness=condition.wetness)


def plan_hash(spec: DatasetSpec) -> str:
    """SHA-256 of the spec's plan (:func:`make_plan`), rounded to 1e-9 so that it is stable."""
    scene, routes, conditions, odometry = make_plan(spec)
    blob = json.dumps({"scene": scene.to_dict(), "routes": [np.round(r.poses, 9).tolist() for r in routes],
                       "conditions": [c.identity_dict() for c in conditions],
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
    hash instead of a render version) whose hash is a known one is read as that version, and a
    spec without a field added since has that field's default."""
    if not isinstance(stored, dict):
        return None
    legacy = stored.get("code_hash")
    if "render_version" not in stored and legacy in LEGACY_RENDER_VERSIONS:
        stored = {k: v for k, v in stored.items() if k != "code_hash"}
        stored["render_version"] = LEGACY_RENDER_VERSIONS[legacy]
    try:  # a spec recorded before a field existed means that field's default
        spec = DatasetSpec.from_dict(stored["spec"]).to_dict()
    except (KeyError, TypeError, ValueError):
        return stored
    return {**stored, "spec": spec}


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
