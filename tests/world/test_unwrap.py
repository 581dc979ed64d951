"""Panorama unwrapping: geometry on synthetic fisheye patterns with known angles."""
from __future__ import annotations

import math
import time

import cv2
import numpy as np
import pytest

from sfaloc.world.unwrap import (ELEV_BOTTOM_DEG, ELEV_TOP_DEG, make_unwrap_maps, min_omni_size, to_grey,
                           unwrap, validate_omni_size)

N = 300


def fisheye_pixel(az_deg: float, el_deg: float, n: int = N, fov: float = 240.0):
    """(col, row) of a direction at relative azimuth az (ccw) and elevation el (module docstring)."""
    c, big_r = (n - 1) / 2, n / 2
    r = big_r * (90.0 - el_deg) / (fov / 2)
    return c + r * math.cos(math.radians(az_deg)), c + r * math.sin(math.radians(az_deg))


def test_spot_lands_in_predicted_column_and_row():
    maps = make_unwrap_maps(N)
    for az, el in [(0, 0), (-90, 20), (45, -5), (170, 10), (-135, 25)]:
        img = np.zeros((N, N), np.uint8)
        x, y = fisheye_pixel(az, el)
        cv2.circle(img, (int(round(x)), int(round(y))), 2, 255, -1)
        pano = unwrap(img, maps).astype(float)
        row, col = np.unravel_index(np.argmax(cv2.GaussianBlur(pano, (0, 0), 1.5)), pano.shape)
        exp_col = (-az / 360.0 * 600) % 600  # columns increase clockwise (towards the right)
        exp_row = (ELEV_TOP_DEG - el) / (ELEV_TOP_DEG - ELEV_BOTTOM_DEG) * 60 - 0.5
        dcol = (col - exp_col + 300) % 600 - 300
        assert abs(dcol) <= 2, (az, el, col, exp_col)
        assert abs(row - exp_row) <= 2, (az, el, row, exp_row)


def test_maps_encode_the_geometry():
    maps = make_unwrap_maps(N)
    assert maps.map_x.dtype == np.float32 and maps.map_x.shape == (60, 600)
    el = maps.elevations_deg()
    assert el[0] < ELEV_TOP_DEG and el[-1] > ELEV_BOTTOM_DEG and np.all(np.diff(el) < 0)
    c = (N - 1) / 2
    # column 0 = heading = to the right of the centre; column 150 = robot's right = up in the image
    assert np.all(maps.map_x[:, 0] > c) and np.allclose(maps.map_y[:, 0], c)
    assert np.allclose(maps.map_x[:, 150], c, atol=1e-3) and np.all(maps.map_y[:, 150] < c)


def test_rotation_of_fisheye_is_circular_shift(rng):
    img = np.zeros((N, N, 3), np.uint8)
    for _ in range(60):  # random blobs of random colours over the band
        x, y = fisheye_pixel(rng.uniform(-180, 180), rng.uniform(-10, 30))
        cv2.circle(img, (int(x), int(y)), int(rng.integers(3, 12)), rng.integers(0, 256, 3).tolist(), -1)
    img = cv2.GaussianBlur(img, (0, 0), 2)
    maps = make_unwrap_maps(N)
    pano = unwrap(img, maps).astype(float)
    for shift_cols in (60, 150, -217):
        # turning the robot ccw by d moves the world clockwise in its frame: rotate the image by -d
        d = shift_cols / 600 * 360.0
        m = cv2.getRotationMatrix2D(((N - 1) / 2, (N - 1) / 2), d, 1.0)  # cv2: positive = ccw on screen
        rot = cv2.warpAffine(img, m, (N, N), flags=cv2.INTER_LINEAR)
        got = unwrap(rot, maps).astype(float)
        err = np.abs(got - np.roll(pano, shift_cols, axis=1)).mean()
        worse = np.abs(got - pano).mean()
        assert err < 2.0 and err < worse / 5, (shift_cols, err, worse)


def test_grey_and_colour_dtypes(rng):
    maps = make_unwrap_maps(128)
    col = rng.integers(0, 256, (128, 128, 3), dtype=np.uint8)
    p = unwrap(col, maps)
    assert p.shape == (60, 600, 3) and p.dtype == np.uint8
    g = unwrap(to_grey(col), maps)
    assert g.shape == (60, 600) and g.dtype == np.uint8
    assert np.array_equal(to_grey(g), g)
    assert np.abs(to_grey(p).astype(int) - g.astype(int)).max() <= 2
    with pytest.raises(ValueError, match="128 x 128"):
        unwrap(col[:100], maps)
    with pytest.raises(ValueError):
        to_grey(np.zeros((4, 4, 4), np.uint8))


def test_too_small_rejected():
    m = min_omni_size()
    assert validate_omni_size(m) == m and validate_omni_size(300) == 300
    with pytest.raises(ValueError, match=f"at least {m} px"):
        validate_omni_size(m - 1)
    with pytest.raises(ValueError, match="integer"):
        validate_omni_size(300.0)
    with pytest.raises(ValueError, match="outside"):
        make_unwrap_maps(300, elev_bottom_deg=-40.0)
    with pytest.raises(ValueError):
        make_unwrap_maps(300, elev_top_deg=-20.0)


def test_unwrap_is_fast(rng):
    maps = make_unwrap_maps(N)
    img = rng.integers(0, 256, (N, N, 3), dtype=np.uint8)
    unwrap(img, maps)
    t = time.perf_counter()
    for _ in range(50):
        unwrap(img, maps)
    per = (time.perf_counter() - t) / 50
    print(f"unwrap {per * 1e3:.3f} ms/frame")
    assert per < 0.01
