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
* ``overcast`` 0..1: moves light from the sun to the sky (sun strength x (1 - 0.85 overcast),
  sky brighter and greyer, softer shadows);
* ``fog`` 0..1: distance fade towards a grey-white haze (density 0.06 / m at fog = 1: half of
  an object's contrast is lost at 11.5 m);
* ``season_colour`` 0..1: grass and foliage from summer green (0) to autumn brown (1);
* ``snow`` 0..1: whitening of the ground and upward-facing surfaces;
* ``objects_seed``: if not None, every ``movable`` object of the scene is displaced by a small
  seeded offset (up to 0.6 m, and turned by up to 35 deg), staying off the robot area.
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
    snow: float = 0.0
    objects_seed: int | None = None

    def __post_init__(self) -> None:
        for name in ("overcast", "fog", "season_colour", "snow"):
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

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "Condition":
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = set(d) - names
        if unknown:
            raise ValueError(f"unknown Condition fields {sorted(unknown)}")
        return cls(**d)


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
