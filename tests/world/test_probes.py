"""The harder test views' poses and conditions (sfaloc.world.probes): known answers."""
import dataclasses

import numpy as np
import pytest

from sfaloc.world.conditions import Condition
from sfaloc.world.probes import CONDITION_KINDS, condition_of_kind, probe_poses


def square_route():
    # a square of side 4 driven counter-clockwise, 8 poses, heading along the edges
    xy = np.array([[0, 0], [2, 0], [4, 0], [4, 2], [4, 4], [2, 4], [0, 4], [0, 2]], float)
    yaw = np.array([0, 0, np.pi / 2, np.pi / 2, np.pi, np.pi, -np.pi / 2, -np.pi / 2])
    return np.column_stack([xy, yaw])


def test_route_and_every():
    r = square_route()
    np.testing.assert_array_equal(probe_poses(r, "route"), r)
    np.testing.assert_array_equal(probe_poses(r, "route", every=3), r[[0, 3, 6]])


def test_between_is_half_way_on_the_closed_route():
    r = square_route()
    b = probe_poses(r, "between", every=2)
    np.testing.assert_allclose(b[:, :2], [[1, 0], [4, 1], [3, 4], [0, 3]])
    # headings averaged on the circle: 0 and pi/2 -> pi/4; the last pose pairs with the first
    np.testing.assert_allclose(probe_poses(r, "between")[1, 2], np.pi / 4)
    np.testing.assert_allclose(probe_poses(r, "between")[7, :2], [0, 1])
    np.testing.assert_allclose(np.cos(probe_poses(r, "between")[7, 2]), np.cos(-np.pi / 4), atol=1e-12)


def test_beside_alternates_sides_perpendicular_to_the_heading():
    r = square_route()
    b = probe_poses(r, "beside", 0.5)
    d = b[:, :2] - r[:, :2]
    np.testing.assert_allclose(np.hypot(*d.T), 0.5)
    # pose 0 heads +x: its left is +y; pose 1 (also +x) goes to the right, -y
    np.testing.assert_allclose(d[0], [0, 0.5], atol=1e-12)
    np.testing.assert_allclose(d[1], [0, -0.5], atol=1e-12)
    np.testing.assert_allclose(d[2], [-0.5, 0], atol=1e-12)  # heading +y: left is -x
    np.testing.assert_array_equal(b[:, 2], r[:, 2])
    with pytest.raises(ValueError, match="amount > 0"):
        probe_poses(r, "beside", 0.0)


def test_heading_turns_in_place():
    r = square_route()
    h = probe_poses(r, "heading", 90.0)
    np.testing.assert_array_equal(h[:, :2], r[:, :2])
    np.testing.assert_allclose(np.exp(1j * h[:, 2]), np.exp(1j * (r[:, 2] + np.pi / 2)), atol=1e-12)
    assert np.all(np.abs(h[:, 2]) <= np.pi)


def test_bad_input():
    r = square_route()
    with pytest.raises(ValueError, match="unknown pose kind 'above'"):
        probe_poses(r, "above")
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        probe_poses(r[:, :2], "route")
    with pytest.raises(ValueError, match="every must be a positive integer"):
        probe_poses(r, "route", every=0)


def test_condition_kinds_change_one_aspect_of_the_base():
    base = Condition(light_energy=4.0, light_y=3.0, red=0.7)
    for kind, fields in CONDITION_KINDS.items():
        c = condition_of_kind(base, kind)
        changed = {f.name for f in dataclasses.fields(Condition) if getattr(c, f.name) != getattr(base, f.name)}
        assert changed == set(fields), kind
        assert (c.light_energy, c.red) == (4.0, 0.7)  # the base's lighting is kept
    assert condition_of_kind(base, "low sun").sun_elevation_deg == 8.0
    with pytest.raises(ValueError, match="unknown condition kind 'rain'"):
        condition_of_kind(base, "rain")
