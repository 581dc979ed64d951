"""Known-answer tests of the Fourier features (orientation invariance, layout, grey conversion)."""
from __future__ import annotations

import numpy as np
import pytest

from sfaloc.localization.fourier import RGB_TO_GREY, feature_distance, fourier_features, to_grey


def smooth_panoramas(rng, n=3, h=60, w=600):
    """Random panoramas made of a few low-frequency sinusoids per row (realistic smoothness)."""
    cols = np.arange(w) / w * 2 * np.pi
    pans = np.full((n, h, w), 120.0)
    for k in range(1, 9):
        amp = rng.uniform(0, 30 / k, size=(n, h, 1))
        ph = rng.uniform(0, 2 * np.pi, size=(n, h, 1))
        pans += amp * np.cos(k * cols + ph)
    return pans


def test_shape_and_default_450(rng):
    pans = rng.uniform(0, 255, size=(4, 60, 600))
    f = fourier_features(pans)
    assert f.shape == (4, 450) and f.dtype == np.float64
    assert fourier_features(pans[0]).shape == (1, 450)
    assert fourier_features(pans, n_rows=10, n_coeffs=5).shape == (4, 50)


def test_known_answer_layout_and_dc():
    # Row r of the reduced image = constant c_r + a_r cos(3 * theta). rfft magnitudes:
    # DC = 300 c_r, frequency 3 = 150 a_r, all else 0. Check row-major layout.
    theta = np.arange(600) / 600 * 2 * np.pi
    c = np.linspace(10, 50, 60)[:, None]
    a = np.linspace(1, 6, 60)[:, None]
    pan = c + a * np.cos(3 * theta)
    f = fourier_features(pan).reshape(30, 15)
    c_red = c.reshape(30, 2).mean(1)
    a_red = a.reshape(30, 2).mean(1)
    # pairwise column averaging of cos(3 theta) scales it by cos(3 * pi / 600)
    att = np.cos(3 * np.pi / 600)
    np.testing.assert_allclose(f[:, 0], 300 * c_red, rtol=1e-12)
    np.testing.assert_allclose(f[:, 3], 150 * a_red * att, rtol=1e-10)
    others = np.delete(f, [0, 3], axis=1)
    assert np.abs(others).max() < 1e-9
    # include_dc=False drops frequency 0: column k is now frequency k+1
    g = fourier_features(pan, include_dc=False).reshape(30, 15)
    np.testing.assert_allclose(g[:, 2], f[:, 3], rtol=1e-12)


@pytest.mark.parametrize("shift", [2, 38, 300, -124, 598])
def test_even_circular_shift_exact(rng, shift):
    pans = rng.uniform(0, 255, size=(3, 60, 600))  # even white noise: exact for even shifts
    f0 = fourier_features(pans)
    f1 = fourier_features(np.roll(pans, shift, axis=-1))
    np.testing.assert_allclose(f1, f0, rtol=1e-10, atol=1e-9)


@pytest.mark.parametrize("shift", [1, 37, 301])
def test_odd_circular_shift_approximate(rng, shift):
    pans = smooth_panoramas(rng)
    f0 = fourier_features(pans)
    f1 = fourier_features(np.roll(pans, shift, axis=-1))
    rel = np.linalg.norm(f1 - f0, axis=1) / np.linalg.norm(f0, axis=1)
    assert rel.max() < 1e-3
    # and the features of different panoramas differ far more than that
    assert feature_distance(f0[0], f0[1]) / np.linalg.norm(f0[0]) > 1e-2


def test_rgb_weights_and_uint8(rng):
    rgb = rng.integers(0, 256, size=(2, 60, 600, 3), dtype=np.uint8)
    grey = rgb.astype(float) @ np.array([0.299, 0.587, 0.114])
    np.testing.assert_allclose(fourier_features(rgb), fourier_features(grey), rtol=1e-12)
    np.testing.assert_allclose(to_grey(rgb[0])[0], grey[0])
    assert RGB_TO_GREY.sum() == pytest.approx(1.0)
    # a pure red image weighs 0.299, i.e. RGB order, not OpenCV's BGR
    red = np.zeros((60, 600, 3), np.uint8)
    red[..., 0] = 200
    assert to_grey(red)[0, 0, 0] == pytest.approx(0.299 * 200)
    u8 = rng.integers(0, 256, size=(60, 600), dtype=np.uint8)
    np.testing.assert_allclose(fourier_features(u8), fourier_features(u8.astype(float)))


def test_vectorized_matches_single_and_chunking(rng):
    pans = rng.uniform(0, 255, size=(5, 60, 600))
    stacked = fourier_features(pans)
    single = np.vstack([fourier_features(p) for p in pans])
    np.testing.assert_allclose(stacked, single, rtol=1e-12)


def test_chunk_boundary(rng, monkeypatch):
    import sfaloc.localization.fourier as fr

    pans = rng.uniform(0, 255, size=(7, 60, 600))
    ref = fourier_features(pans)
    monkeypatch.setattr(fr, "_CHUNK", 3)  # 3 + 3 + 1 panoramas, last chunk of one
    np.testing.assert_allclose(fr.fourier_features(pans), ref, rtol=1e-12)


def test_bad_input():
    with pytest.raises(ValueError, match="shape"):
        fourier_features(np.zeros((2, 2, 60, 600)))
    with pytest.raises(ValueError, match="NaN"):
        fourier_features(np.full((60, 600), np.nan))
    with pytest.raises(ValueError, match="only shrinks"):
        fourier_features(np.zeros((60, 600)), n_rows=61)
    with pytest.raises(ValueError, match="rfft frequencies"):
        fourier_features(np.zeros((60, 600)), n_coeffs=152)
    with pytest.raises(ValueError, match="rfft frequencies"):
        fourier_features(np.zeros((60, 600)), n_coeffs=151, include_dc=False)
    fourier_features(np.zeros((60, 600)), n_coeffs=151, include_dc=True)  # 0..150 exists
    with pytest.raises(ValueError, match="positive integer"):
        fourier_features(np.zeros((60, 600)), n_rows=0)
    with pytest.raises(ValueError, match="empty"):
        fourier_features(np.zeros((0, 60, 600)))
    with pytest.raises(ValueError, match="feature dimensions"):
        feature_distance(np.zeros(3), np.zeros(4))


def test_feature_distance():
    assert feature_distance([0, 0], [3, 4]) == pytest.approx(5.0)
    d = feature_distance(np.zeros((4, 2)), np.array([[3, 4]] * 4))
    np.testing.assert_allclose(d, 5.0)
