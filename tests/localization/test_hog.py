"""The gradient-histogram descriptor of the map baseline nn-hog-selected: known answers."""
import numpy as np
import pytest

from sfaloc.localization.hog import N_BINS, hog_features


def _columns(values: np.ndarray, rows: int = 60) -> np.ndarray:
    """A (1, rows, W) panorama that changes along the azimuth only (vertical edges)."""
    return np.tile(values[None, None, :], (1, rows, 1))


def test_vertical_edges_vote_at_0_degrees_and_horizontal_ones_at_90():
    # bin i is centred at (i + 0.5) * 22.5 deg: 0 deg lies half-way between the last bin and the first
    vertical = hog_features(_columns(100 + 50 * np.sin(np.arange(600) * 0.1)), n_bands=3).reshape(3, N_BINS)
    expected = np.zeros(N_BINS)
    expected[[0, -1]] = np.sqrt(0.5)
    np.testing.assert_allclose(vertical, np.tile(expected, (3, 1)), atol=1e-6)
    # brightness growing down the rows: 90 deg, half-way between bins 3 and 4
    horizontal = hog_features(np.tile(np.arange(60.0)[None, :, None] * 2, (1, 1, 600)), n_bands=2).reshape(2, N_BINS)
    expected = np.zeros(N_BINS)
    expected[[3, 4]] = np.sqrt(0.5)
    np.testing.assert_allclose(horizontal, np.tile(expected, (2, 1)), atol=1e-6)


def test_a_band_without_gradient_is_zero_and_the_others_unit_length(rng):
    p = rng.integers(0, 256, (2, 60, 600)).astype(np.uint8)
    p[:, :20] = 77  # the top band (rows 0-19) flat, one row of it touching the textured rows
    f = hog_features(p, n_bands=3).reshape(2, 3, N_BINS)
    np.testing.assert_allclose(np.linalg.norm(f[:, 1:], axis=2), 1.0)
    assert np.linalg.norm(f[:, 0], axis=1).max() == pytest.approx(1.0)  # row 19 sees the edge to row 20
    flat = hog_features(np.full((1, 60, 600), 5.0), n_bands=4)
    assert flat.shape == (1, 4 * N_BINS) and not flat.any()


def test_turning_the_robot_or_scaling_the_light_leaves_it_unchanged(rng):
    """A turn is a circular shift of the columns; a brighter scene scales every gradient."""
    p = rng.integers(0, 256, (3, 60, 600)).astype(np.uint8)
    f = hog_features(p)
    np.testing.assert_array_equal(hog_features(np.roll(p, 137, axis=2)), f)
    np.testing.assert_allclose(hog_features(p.astype(float) * 1.7), f, atol=1e-6)
    # a mirrored panorama (the route driven the other way round) is not the same place: it changes
    assert np.abs(hog_features(p[:, ::-1]) - f).max() > 1e-3


def test_shape_blocks_and_band_rows(rng):
    # more than one block of 256 (CHUNK counts panoramas); 60 columns, not a panorama's 600: blocks
    # split the panoramas and bands the rows, the columns only sum into each band (10 times faster)
    p = rng.integers(0, 256, (300, 60, 60)).astype(np.uint8)
    f = hog_features(p, n_bands=6, n_bins=4)
    assert f.shape == (300, 24) and f.dtype == np.float64
    np.testing.assert_array_equal(f[290], hog_features(p[290:291], n_bands=6, n_bins=4)[0])
    # a change in rows 10-19 (band 1 of 6, and the edge rows 9 and 20 of bands 0 and 2) leaves bands 3-5 alone
    q = p.copy()
    q[:, 10:20] = 0
    g = hog_features(q, n_bands=6, n_bins=4).reshape(300, 6, 4)
    np.testing.assert_array_equal(g[:, 3:], f.reshape(300, 6, 4)[:, 3:])
    assert np.abs(g[:, 1] - f.reshape(300, 6, 4)[:, 1]).max() > 0.1


@pytest.mark.parametrize("bad, kwargs, match", [
    (np.zeros((60, 600)), {}, r"real \(N, H, W\)"),
    (np.zeros((1, 60, 600), dtype=complex), {}, r"real \(N, H, W\)"),
    (np.zeros((0, 60, 600)), {}, r"real \(N, H, W\)"),
    (np.zeros((1, 60, 600)), {"n_bands": 61}, "n_bands must be an integer in 1..60"),
    (np.zeros((1, 60, 600)), {"n_bands": 0}, "n_bands must be an integer"),
    (np.zeros((1, 60, 600)), {"n_bins": True}, "n_bins must be an integer"),
    (np.zeros((1, 60, 2)), {}, "at least 3 columns"),
])
def test_bad_input(bad, kwargs, match):
    with pytest.raises(ValueError, match=match):
        hog_features(bad, **kwargs)


def test_the_orientation_remainder_is_numpys_to_the_bit(rng):
    # hog's own remainder of the gradient angle by pi must give the bins numpy's np.mod gives,
    # at the edges of the range too (exact +-pi, signed zeros, angles a hair below zero)
    from sfaloc.localization.hog import _mod_pi

    pi = np.float32(np.pi)
    edges = np.array([pi, -pi, 0.0, -0.0, np.nextafter(-0.0, -1, dtype=np.float32), -1e-8, 1e-8,
                      np.nextafter(pi, 0, dtype=np.float32), -np.nextafter(pi, 0, dtype=np.float32)], np.float32)
    angles = np.concatenate([edges, np.arctan2(*rng.normal(size=(2, 100_000)).astype(np.float32))])
    ours, numpys = _mod_pi(angles), np.mod(angles, np.pi)
    assert ours.dtype == numpys.dtype == np.float32
    assert np.array_equal(ours, numpys)  # equal values (a zero may differ in sign only)
    bins = lambda m: np.floor(m * np.float32(8 / np.pi) - np.float32(0.5))
    assert bins(ours).tobytes() == bins(numpys).tobytes()


def test_a_panorama_of_one_or_two_rows(rng):
    # one row: no vertical gradient, so it votes as that row repeated (edge rows replicated) does
    row = rng.integers(0, 256, (4, 1, 50)).astype(np.uint8)
    np.testing.assert_allclose(hog_features(row, n_bands=1), hog_features(np.repeat(row, 3, axis=1), n_bands=1),
                               rtol=1e-12)
    two = rng.integers(0, 256, (4, 2, 50)).astype(np.uint8)
    assert hog_features(two, n_bands=2).shape == (4, 2 * N_BINS)


def test_several_band_counts_from_one_pass_are_each_one_the_same_bits(rng, monkeypatch):
    """hog_features_by_bands gives every band count's descriptor exactly as hog_features does,
    from one computation of the gradients per block (more than one block here)."""
    import sfaloc.localization.hog as hog

    p = rng.integers(0, 256, (300, 60, 48)).astype(np.uint8)
    alone = {b: hog_features(p, n_bands=b) for b in (15, 6, 30, 1)}
    passes = []
    real = hog._votes
    monkeypatch.setattr(hog, "_votes", lambda block, n_bins: passes.append(len(block)) or real(block, n_bins))
    together = hog.hog_features_by_bands(p, (15, 6, 30, 1))
    assert passes == [256, 44]  # once per block, not once per band count
    assert list(together) == [15, 6, 30, 1]
    for b, f in alone.items():
        assert together[b].tobytes() == f.tobytes()
    for bad, match in (((), "at least one"), ((15, 0), "n_bands"), ((61,), "n_bands")):
        with pytest.raises(ValueError, match=match):
            hog.hog_features_by_bands(p, bad)
