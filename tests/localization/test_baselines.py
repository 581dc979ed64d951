"""Baselines on synthetic data with known answers: nearest neighbour and PCA + regression."""
from __future__ import annotations

import numpy as np
import pytest

from sfaloc.localization.baselines import NearestNeighbourLocalizer, PCARegressor


def test_nn_recovers_training_positions(rng):
    train = rng.normal(size=(300, 40))
    xy = rng.uniform(0, 15, size=(300, 2))
    order = rng.permutation(300)[:120]
    test = train[order] + rng.normal(0, 1e-3, size=(120, 40))  # tiny perturbation
    nn = NearestNeighbourLocalizer().fit(train, xy)
    np.testing.assert_array_equal(nn.predict(test), xy[order])
    idx, dist = nn.kneighbors(test)
    np.testing.assert_array_equal(idx, order)
    np.testing.assert_allclose(dist, np.linalg.norm(test - train[order], axis=1), rtol=1e-6)


def test_nn_matches_brute_force_and_chunking(rng):
    train = rng.normal(size=(50, 6))
    xy = rng.normal(size=(50, 2))
    test = rng.normal(size=(37, 6))
    brute = np.argmin(np.linalg.norm(test[:, None] - train[None], axis=2), axis=1)
    big = NearestNeighbourLocalizer(chunk_size=1024).fit(train, xy)
    small = NearestNeighbourLocalizer(chunk_size=5).fit(train, xy)
    np.testing.assert_array_equal(big.kneighbors(test)[0], brute)
    np.testing.assert_array_equal(small.kneighbors(test)[0], brute)
    np.testing.assert_array_equal(small.predict(test), xy[brute])


def test_pca_known_subspace(rng):
    # positions -> features by a fixed linear map into 30 dims + tiny noise: the first two
    # principal components span the position plane, so PCA(2) + OLS recovers positions.
    xy = rng.uniform(0, 15, size=(400, 2))
    a = rng.normal(size=(2, 30))
    feats = xy @ a + 5.0 + rng.normal(0, 1e-4, size=(400, 30))
    m = PCARegressor(n_components=2).fit(feats, xy)
    assert m.components_.shape == (2, 30)
    np.testing.assert_allclose(m.components_ @ m.components_.T, np.eye(2), atol=1e-12)
    test_xy = rng.uniform(0, 15, size=(50, 2))
    np.testing.assert_allclose(m.predict(test_xy @ a + 5.0), test_xy, atol=1e-3)
    # explained variance equals the covariance eigenvalues
    ev = np.linalg.eigvalsh(np.cov(feats, rowvar=False))[::-1][:2]
    np.testing.assert_allclose(m.explained_variance_, ev, rtol=1e-8)


def test_pca_sign_deterministic_and_order_independent(rng):
    feats = rng.normal(size=(100, 12)) * np.arange(1, 13)
    xy = rng.normal(size=(100, 2))
    m1 = PCARegressor(4).fit(feats, xy)
    perm = rng.permutation(100)
    m2 = PCARegressor(4).fit(feats[perm], xy[perm])
    np.testing.assert_allclose(m1.components_, m2.components_, atol=1e-10)
    big = np.argmax(np.abs(m1.components_), axis=1)
    assert np.all(m1.components_[np.arange(4), big] > 0)
    np.testing.assert_allclose(m1.predict(feats), m2.predict(feats), atol=1e-10)


def test_pca_picks_largest_variance_not_position(rng):
    # A "condition" direction with large variance swamps a weak position direction:
    # PCA(1) keeps the condition and localizes at chance; PCA(2) recovers position.
    n = 500
    x = rng.uniform(0, 15, n)
    cond = rng.normal(0, 100, n)
    feats = np.c_[cond, 0.1 * x, np.zeros(n)]
    xy = np.c_[x, np.zeros(n)]
    err1 = np.abs(PCARegressor(1).fit(feats, xy).predict(feats)[:, 0] - x).mean()
    err2 = np.abs(PCARegressor(2).fit(feats, xy).predict(feats)[:, 0] - x).mean()
    assert err1 > 3.0 and err2 < 1e-8


def test_bad_input(rng):
    with pytest.raises(ValueError, match="not fitted"):
        NearestNeighbourLocalizer().predict(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="not fitted"):
        PCARegressor().predict(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="same images"):
        NearestNeighbourLocalizer().fit(np.zeros((5, 3)), np.zeros((4, 2)))
    nn = NearestNeighbourLocalizer().fit(np.zeros((5, 3)), np.zeros((5, 2)))
    with pytest.raises(ValueError, match="3 columns"):
        nn.predict(np.zeros((2, 4)))
    with pytest.raises(ValueError, match="lower n_components"):
        PCARegressor(8).fit(rng.normal(size=(20, 5)), np.zeros((20, 2)))
    with pytest.raises(ValueError, match="positive integer"):
        PCARegressor(0)
    with pytest.raises(ValueError, match="positive integer"):
        NearestNeighbourLocalizer(chunk_size=0)
