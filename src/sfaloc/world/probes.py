"""Harder test views than the recordings hold: away from the route, at other headings, under other kinds of condition.

The paper's protocol tests at exactly the poses the robot was trained at, under another random
lighting. A localizer for a real robot meets more than that: it drives beside its usual path,
between the places it stored, turned the other way, on a foggy morning or after snow. Here are
the poses and conditions of such test views (ours, beyond the paper); the renderer makes them
with the dataset's own scene (:func:`sfaloc.world.dataset.render_extra_views`), and notebook 11
localizes them.

Poses (:func:`probe_poses`), from the route's poses ``(N, 3)`` (x, y in metres, yaw in radians),
taking every ``every``-th:

- ``"route"``: the route's poses themselves (what the paper's protocol tests);
- ``"between"``: half way between each taken pose and the next (positions averaged, headings
  averaged on the circle): the places no training view was taken at;
- ``"beside"``: moved ``amount`` metres sideways (perpendicular to the heading), alternately to
  the left and to the right, so that both sides of the route are tested;
- ``"heading"``: the same places, turned by ``amount`` degrees (counter-clockwise).

Conditions (:func:`condition_of_kind`): a base condition (e.g. the unseen lighting of the test
recording) with one field of :class:`~sfaloc.world.conditions.Condition` set to a kind the
paper's lightings do not contain. The amounts are our choices, strong but within what a garden
sees in a year (:mod:`sfaloc.world.year` draws them over a year).
"""
from __future__ import annotations

import dataclasses

import numpy as np

from sfaloc.world.conditions import Condition

__all__ = ["POSE_KINDS", "CONDITION_KINDS", "probe_poses", "condition_of_kind"]

POSE_KINDS = ("route", "between", "beside", "heading")

#: Each kind: the fields of the base condition it replaces (ours). The exposure stays the base's,
#: as in the lighting recordings (no automatic exposure), so a darker or brighter scene shows.
CONDITION_KINDS: dict[str, dict] = {
    "overcast": {"overcast": 0.9},  # a grey sky, little sun, soft shadows, less light in all
    "fog": {"fog": 0.6},  # half of an object's contrast lost at about 19 m
    "snow": {"snow": 0.8},  # ground and upward surfaces whitened
    "autumn": {"season_colour": 1.0, "leaf_cover": 0.5},  # brown foliage and grass, half the leaves gone
    "moved objects": {"objects_seed": 20191104},  # every movable object shifted and turned a little
    "low sun": {"sun_elevation_deg": 8.0, "sun_azimuth_deg": 200.0},  # evening sun, long shadows
}


def probe_poses(route: np.ndarray, kind: str, amount: float = 0.0, every: int = 1) -> np.ndarray:
    """Test poses ``(K, 3)`` (x, y metres, yaw radians) of ``kind`` from the route's poses ``(N, 3)``.

    ``amount``: metres sideways for ``"beside"`` (> 0), degrees turned for ``"heading"``; unused
    otherwise. ``every``: take every ``every``-th route pose (the first included). For
    ``"between"`` the last taken pose pairs with the pose after it on the closed route (the first).
    """
    route = np.asarray(route, dtype=float)
    if route.ndim != 2 or route.shape[1] != 3 or len(route) < 2:
        raise ValueError(f"route must be an (N, 3) array of poses (x, y, yaw) with N >= 2, got shape {route.shape}")
    if kind not in POSE_KINDS:
        raise ValueError(f"unknown pose kind {kind!r}; choose one of {', '.join(POSE_KINDS)}")
    if isinstance(every, bool) or not isinstance(every, (int, np.integer)) or every < 1:
        raise ValueError(f"every must be a positive integer, got {every!r}")
    if not np.isfinite(amount):
        raise ValueError(f"amount must be finite, got {amount!r}")
    idx = np.arange(0, len(route), int(every))
    p = route[idx].copy()
    if kind == "between":
        q = route[(idx + 1) % len(route)]
        p[:, :2] = (p[:, :2] + q[:, :2]) / 2
        p[:, 2] = np.arctan2(np.sin(p[:, 2]) + np.sin(q[:, 2]), np.cos(p[:, 2]) + np.cos(q[:, 2]))
    elif kind == "beside":
        if not amount > 0:
            raise ValueError(f"a 'beside' probe needs amount > 0 metres, got {amount}")
        side = np.where(np.arange(len(idx)) % 2 == 0, 1.0, -1.0)  # left (+), right (-), alternately
        normal = np.column_stack([-np.sin(p[:, 2]), np.cos(p[:, 2])])  # left of the heading
        p[:, :2] += (amount * side)[:, None] * normal
    elif kind == "heading":
        p[:, 2] = np.angle(np.exp(1j * (p[:, 2] + np.radians(amount))))
    return p


def condition_of_kind(base: Condition, kind: str) -> Condition:
    """``base`` with the fields of :data:`CONDITION_KINDS` ``[kind]`` replaced."""
    if kind not in CONDITION_KINDS:
        raise ValueError(f"unknown condition kind {kind!r}; choose one of {', '.join(CONDITION_KINDS)}")
    return dataclasses.replace(base, **CONDITION_KINDS[kind])
