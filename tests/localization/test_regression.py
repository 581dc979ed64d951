"""Known-answer tests of the regression from slow features to positions and the error measures."""
from __future__ import annotations

import json

import numpy as np
import pytest

from sfaloc.localization.regression import (
    LinearRegressor,
    chance_error,
    fit_regression,
    localization_errors,
    summarize_errors,
)


def test_exact_linear_data_recovered(rng):
    x = rng.normal(size=(200, 8))
    w = rng.normal(size=(8, 2))
    b = np.array([7.5, -3.0])
    y = x @ w + b
    m = fit_regression(x, y)
    assert isinstance(m, LinearRegressor)
    np.testing.assert_allclose(m.coef_, w, atol=1e-10)
    np.testing.assert_allclose(m.intercept_, b, atol=1e-10)
    assert m.rank_ == 8
    xt = rng.normal(size=(50, 8))
    np.testing.assert_allclose(m.predict(xt), xt @ w + b, atol=1e-10)


def test_equals_two_separate_fits_with_ones_column(rng):
    x = rng.normal(size=(100, 5))
    y = rng.normal(size=(100, 2))  # not linear: a genuine least-squares problem
    m = fit_regression(x, y)
    design = np.c_[x, np.ones(len(x))]
    for j in range(2):
        sol = np.linalg.lstsq(design, y[:, j], rcond=None)[0]
        np.testing.assert_allclose(m.coef_[:, j], sol[:-1], atol=1e-10)
        np.testing.assert_allclose(m.intercept_[j], sol[-1], atol=1e-10)


def test_collinear_features_reported(rng):
    x = rng.normal(size=(50, 2))
    x = np.c_[x, x[:, 0]]  # third column duplicates the first
    y = x[:, :2] * 2.0
    m = fit_regression(x, y)
    assert m.rank_ == 2
    np.testing.assert_allclose(m.predict(x), y, atol=1e-10)


def test_errors_of_known_offset():
    true = np.array([[0.0, 0.0], [1.0, 2.0], [5.0, 5.0], [-1.0, 3.0]])
    pred = true + np.array([3.0, 4.0])
    np.testing.assert_allclose(localization_errors(pred, true), 5.0)


def test_summarize_errors_plain_python():
    e = np.arange(11, dtype=float)  # 0..10
    s = summarize_errors(e)
    assert s == {"mean": 5.0, "median": 5.0, "p90": 9.0, "n": 11}
    assert all(type(s[k]) is float for k in ("mean", "median", "p90")) and type(s["n"]) is int
    json.dumps(s)


def test_chance_error_known_sets(rng):
    train = np.array([[0.0, 0.0], [2.0, 0.0], [0.0, 4.0], [2.0, 4.0]])  # centroid (1, 2)
    test = np.array([[4.0, 6.0], [1.0, 5.0]])  # distances 5 and 3
    assert chance_error(train, test) == pytest.approx(4.0)
    # circle of radius 6 around its centroid: exactly 6
    t = np.linspace(0, 2 * np.pi, 279, endpoint=False)
    circ = np.c_[7.5 + 6 * np.cos(t), 7.5 + 6 * np.sin(t)]
    assert chance_error(circ, circ) == pytest.approx(6.0)
    # uniform 15 x 15 m square: 15 (sqrt 2 + asinh 1) / 6 = 5.739 m
    sq = rng.uniform(0, 15, size=(200_000, 2))
    assert chance_error(sq, sq) == pytest.approx(15 * (np.sqrt(2) + np.arcsinh(1)) / 6, abs=0.03)


def test_bad_input():
    with pytest.raises(ValueError, match="same images"):
        fit_regression(np.zeros((10, 2)), np.zeros((9, 2)))
    with pytest.raises(ValueError, match="2 columns"):
        fit_regression(np.zeros((10, 2)), np.zeros((10, 3)))
    with pytest.raises(ValueError, match="at least 9"):
        fit_regression(np.zeros((8, 8)), np.zeros((8, 2)))
    with pytest.raises(ValueError, match="NaN"):
        fit_regression(np.full((10, 2), np.nan), np.zeros((10, 2)))
    m = fit_regression(np.eye(4)[:, :3], np.zeros((4, 2)))
    with pytest.raises(ValueError, match="3 columns"):
        m.predict(np.zeros((5, 4)))
    with pytest.raises(ValueError, match="same shape"):
        localization_errors(np.zeros((3, 2)), np.zeros((4, 2)))
    with pytest.raises(ValueError, match="non-empty"):
        summarize_errors([])
    with pytest.raises(ValueError, match="finite"):
        summarize_errors([1.0, np.nan])
