"""A recording's condition: ONE parameter set of the same world generator.

The paper varies three lighting parameters between its 10 simulated recordings, drawn at
random: the light energy in [3, 8], the y coordinate of the light source in [-10, 10] m and the
intensity of the red channel of the light in [0.5, 1]. :func:`draw_lighting_conditions` draws
those. The paper does not say which kind of lamp; our choice (made in :mod:`sfaloc.world.render`,
``Renderer.apply_condition``) is:

* a SUN lamp (parallel light, so shadows move with the lamp) of strength ``light_energy``
  whose direction points from ``(0, light_y, LAMP_HEIGHT)`` to the area centre, with
  ``LAMP_HEIGHT = 6 m``: the sun's elevation runs from 31 deg (``light_y = +-10``) to 90 deg
  (``light_y = 0``), so shadows change length and side across the range;
* colour ``(red, 1, 1)``;
* a dim sky (world background light, strength ``SKY_STRENGTH``) so shadows are not black;
* film exposure ``EXPOSURE`` with the AgX view transform, chosen so that images are neither
  dark at energy 3 nor saturated at energy 8 (checked in ``tests/world/test_render.py``).

The real robot of the paper recorded over a whole year (day time, weather, seasons, moved
objects). The remaining fields are stand-ins for that, all honoured by the same renderer, with
neutral defaults (a default ``Condition()`` is a paper-style lighting condition):

* ``sun_elevation_deg`` / ``sun_azimuth_deg``: if both are set, they replace the lamp direction
  from ``light_y`` (azimuth counter-clockwise from +x, degrees; the light comes *from* there);
* ``overcast`` 0..1: the fraction of the sky under cloud (oktas / 8): less light in all and
  more of it from the sky, after Kasten & Czeplak's measured relations (no sun and 0.83 of the
  clear sky's sky light at 1; :func:`sfaloc.world.render.lighting.overcast_factors`), the sky
  greyer, softer shadows;
* ``fog`` 0..1: distance fade towards a grey-white haze (density 0.06 / m at fog = 1: half of
  an object's contrast is lost at 11.5 m);
* ``season_colour`` 0..1: grass and foliage from summer green (0) to autumn brown (1);
* ``grass_length`` 0..1: the meadow around the lawn from just cut (0, the default) to long,
  weeks of summer growth (1): long grass shows more contrast between the lit blades and the
  shade between them and is darker overall (``sfaloc.world.render.shaders``, ``MEADOW_LENGTH_*``).
  The robot's own lawn is always mown;
* ``snow`` 0..1: whitening of the ground and upward-facing surfaces;
* ``objects_seed``: if not None, every ``movable`` object of the scene is displaced by a small
  seeded offset (up to 0.6 m, and turned by up to 35 deg), staying off the robot area;
* ``wetness`` 0..1: wet ground after rain: the lawn, the meadow and the gravel path get darker
  (albedo x (1 - 0.45 wetness)) and glossier (a sharp reflection of the sky mixed in with
  weight 0.5 wetness x the Fresnel reflectance of water: strong towards the horizon, faint
  near the robot); nothing else changes (``sfaloc.world.render.shaders``, ``WET_*``);
* ``leaf_cover`` 0..1: how much of their leaves the deciduous trees (scene objects with
  ``foliage``) carry: 1 in full leaf (the default), 0 bare (trunk and branches), in between
  budding in spring or thinning in autumn: the crown shows holes where a noise pattern exceeds
  the cover. Its colour still follows ``season_colour``. Hedges are evergreen (no ``foliage``);
* ``present``: the names of the scene's ``transient`` objects (a parked car, bicycles, bins, a
  paddling pool, a person: :func:`sfaloc.world.scene.make_scene`) that are there in this
  recording; every other transient object is left out of the render. Stored sorted (so equal
  sets compare equal); a name the scene has no transient object of is refused by the renderer;
* ``auto_exposure``: the film exposure follows the scene's brightness as a robot's camera does:
  the renderer meters one small view per condition and sets the exposure so that its mean
  luminance matches that of the default ``Condition()`` (within a few stops); off (the default),
  the film keeps the fixed ``EXPOSURE`` (``sfaloc.world.render.lighting``, ``AUTO_EXPOSURE_*``).

When ``sun_elevation_deg`` is given (a year's conditions), the sky and the sun's colour follow the
elevation too: a low sun gives a dimmer sky with a warmer horizon and a warmer lamp
(``sfaloc.world.render.lighting``, ``LOW_SUN_*`` and ``SKY_*``); the paper's lighting conditions
(no elevation given) keep the fixed sky.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

ENERGY_RANGE = (3.0, 8.0)
Y_RANGE = (-10.0, 10.0)
RED_RANGE = (0.5, 1.0)

LAMP_HEIGHT = 6.0  # m; height of the paper's light source above the area centre (our choice)


#: Condition fields added after datasets had been rendered with the current RENDER_VERSION, each
#: with a neutral default that renders the same pixels as before it existed (the golden renders
#: say so): at that default, a plan's identity leaves them out (:meth:`Condition.identity_dict`).
ADDED_LATER = ("grass_length",)


@dataclass(frozen=True)
class Condition:
    """All that differs between recordings. See the module docstring for each field."""

    light_energy: float = 5.5
    light_y: float = -5.0
    red: float = 1.0
    sun_elevation_deg: float | None = None
    sun_azimuth_deg: float | None = None
    overcast: float = 0.0
    fog: float = 0.0
    season_colour: float = 0.0
    grass_length: float = 0.0
    snow: float = 0.0
    objects_seed: int | None = None
    wetness: float = 0.0
    leaf_cover: float = 1.0
    present: tuple[str, ...] = ()
    auto_exposure: bool = False

    def __post_init__(self) -> None:
        for name in ("overcast", "fog", "season_colour", "grass_length", "snow", "wetness", "leaf_cover"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"Condition.{name} must be in [0, 1], got {v}")
        if self.light_energy < 0:
            raise ValueError(f"Condition.light_energy must be >= 0, got {self.light_energy}")
        if not 0.0 <= self.red <= 1.0:
            raise ValueError(f"Condition.red must be in [0, 1], got {self.red}")
        if (self.sun_elevation_deg is None) != (self.sun_azimuth_deg is None):
            raise ValueError("give both sun_elevation_deg and sun_azimuth_deg, or neither "
                             "(neither = the paper's lamp at y = light_y)")
        if self.sun_elevation_deg is not None and not 0.0 < self.sun_elevation_deg <= 90.0:
            raise ValueError(f"sun_elevation_deg must be in (0, 90], got {self.sun_elevation_deg}")
        if not isinstance(self.auto_exposure, (bool, np.bool_)):
            raise ValueError(f"Condition.auto_exposure must be True or False, got {self.auto_exposure!r}")
        object.__setattr__(self, "auto_exposure", bool(self.auto_exposure))
        object.__setattr__(self, "present", _names(self.present))

    def sun_direction(self) -> tuple[float, float, float]:
        """Unit vector pointing FROM the scene TOWARDS the light (world coordinates)."""
        if self.sun_elevation_deg is not None:
            el, az = math.radians(self.sun_elevation_deg), math.radians(self.sun_azimuth_deg)
            v = (math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el))
        else:
            v = (0.0, self.light_y, LAMP_HEIGHT)
        n = math.sqrt(sum(c * c for c in v))
        return (v[0] / n, v[1] / n, v[2] / n)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def identity_dict(self) -> dict[str, Any]:
        """:meth:`to_dict` less the fields of :data:`ADDED_LATER` that hold their neutral default:
        what a dataset's plan hash is made of (:func:`sfaloc.world.dataset.spec.plan_hash`), so
        that a field added to the renderer keeps the identity of every dataset made before it."""
        d = self.to_dict()
        defaults = {f.name: f.default for f in dataclasses.fields(self)}
        for name in ADDED_LATER:
            if d[name] == defaults[name]:
                del d[name]
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "Condition":
        """The condition of :meth:`to_dict` or its JSON (a list for ``present`` becomes a tuple);
        fields missing (written before they existed) take their neutral defaults."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = set(d) - names
        if unknown:
            raise ValueError(f"unknown Condition fields {sorted(unknown)}")
        return cls(**d)


def _names(present: Any) -> tuple[str, ...]:
    """``Condition.present`` as a sorted tuple of distinct non-empty names (a list from JSON too)."""
    if isinstance(present, str) or not isinstance(present, (tuple, list)):
        raise ValueError(f"Condition.present must be a tuple of object names, got {present!r}")
    if not all(isinstance(n, str) and n for n in present):
        raise ValueError(f"Condition.present must hold non-empty names (strings), got {present!r}")
    if len(set(present)) != len(present):
        raise ValueError(f"Condition.present names an object twice: {present!r}")
    return tuple(sorted(present))


def _check_range(name: str, r: tuple[float, float]) -> tuple[float, float]:
    lo, hi = (float(v) for v in r)
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
        raise ValueError(f"{name} must be (low, high) with low <= high, got {tuple(r)}")
    return lo, hi


def draw_lighting_conditions(n: int, seed: int, energy_range: tuple[float, float] = ENERGY_RANGE,
                             y_range: tuple[float, float] = Y_RANGE,
                             red_range: tuple[float, float] = RED_RANGE) -> list[Condition]:
    """``n`` paper-style lighting conditions, uniform draws from ``numpy.random.default_rng(seed)``.

    Reproducible: the same ``(n, seed, ranges)`` gives the same list, and the first k of
    ``n`` draws do not depend on ``n`` (draws are made condition by condition).
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n <= 0:
        raise ValueError(f"n must be a positive integer, got {n!r}")
    e = _check_range("energy_range", energy_range)
    y = _check_range("y_range", y_range)
    r = _check_range("red_range", red_range)
    if r[0] < 0 or r[1] > 1:
        raise ValueError(f"red_range must lie within [0, 1], got {tuple(red_range)}")
    if e[0] < 0:
        raise ValueError(f"energy_range must be >= 0, got {tuple(energy_range)}")
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(int(n)):
        ev, yv, rv = rng.uniform(*e), rng.uniform(*y), rng.uniform(*r)
        out.append(Condition(light_energy=float(ev), light_y=float(yv), red=float(rv)))
    return out
