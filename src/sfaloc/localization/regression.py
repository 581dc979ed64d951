"""From slow features to metric positions, and the localization error (paper Sec. IV-A).

The paper trains "a separate regression function for x and y" from the 8 slowest SFA outputs
of the training images and applies it to the test images' outputs. The kind of regression is
not stated; **our default** (docs/paper-notes.md) is ordinary least squares with a bias. One ``lstsq``
with the two targets x and y as columns is exactly two separate OLS fits (the normal
equations share the design matrix and decouple per column), so we do that.

Errors are Euclidean distances in metres between predicted and true (x, y).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "LinearRegressor",
    "fit_regression",
    "localization_errors",
    "summarize_errors",
    "chance_error",
]


def _as_2d(a, name: str, cols: int | None = None) -> np.ndarray:
    """Validate a finite float64 matrix (N, k) with N >= 1 (and k == cols if given)."""
    a = np.asarray(a, dtype=np.float64)
    if a.ndim != 2:
        raise ValueError(f"{name} must be 2-D (N, {'k' if cols is None else cols}); got shape {a.shape}")
    if cols is not None and a.shape[1] != cols:
        raise ValueError(f"{name} must have {cols} columns; got shape {a.shape}")
    if a.shape[0] == 0:
        raise ValueError(f"{name} is empty (N = 0)")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains NaN or inf (e.g. a diverged model output); fix the upstream step")
    return a


def _as_pair(features, positions, names: tuple[str, str] = ("features", "positions")) -> tuple[np.ndarray, np.ndarray]:
    """Validate the features (N, k) and positions (N, 2) of the same N images (:func:`_as_2d` each)."""
    x = _as_2d(features, names[0])
    y = _as_2d(positions, names[1], 2)
    if len(x) != len(y):
        raise ValueError(f"{names[0]} has {len(x)} rows but {names[1]} has {len(y)}; they must be the same images")
    return x, y


@dataclass
class LinearRegressor:
    """Affine map ``positions = features @ coef_ + intercept_``.

    Attributes
    ----------
    coef_ : (k, 2) float
        Column 0 predicts x, column 1 predicts y (metres per feature unit).
    intercept_ : (2,) float, metres
    rank_ : int
        Rank of the centred training features; < k means some features were collinear
        (``lstsq`` then returns the minimum-norm solution).
    """

    coef_: np.ndarray
    intercept_: np.ndarray
    rank_: int = -1

    @property
    def n_features(self) -> int:
        return int(self.coef_.shape[0])

    def predict(self, features: np.ndarray) -> np.ndarray:
        """Predicted positions ``(N, 2)`` in metres from features ``(N, k)``."""
        x = _as_2d(features, "features", self.n_features)
        return x @ self.coef_ + self.intercept_

    def predict_one(self, features: np.ndarray) -> np.ndarray:
        """(2,) position in metres from one feature vector (k,): the per-frame path, no copies."""
        if np.shape(features) != (self.n_features,):
            raise ValueError(f"features has shape {np.shape(features)}; predict_one needs ({self.n_features},)")
        return features @ self.coef_ + self.intercept_


def fit_regression(features: np.ndarray, positions: np.ndarray) -> LinearRegressor:
    """Ordinary least squares with a bias, separately for x and y.

    Parameters
    ----------
    features : (N, k) float
        E.g. the 8 slowest SFA outputs of the training images.
    positions : (N, 2) float, metres
        Ground-truth (x, y) of the same images.

    Returns
    -------
    :class:`LinearRegressor`. Solved on centred data (the intercept then follows from the
    means), which is the same solution as appending a column of ones but better conditioned.
    """
    x = _as_2d(features, "features")
    y = _as_2d(positions, "positions", 2)
    if len(x) != len(y):
        raise ValueError(f"features has {len(x)} rows but positions has {len(y)}; they must be the same images")
    n, k = x.shape
    if n < k + 1:
        raise ValueError(
            f"{n} samples cannot determine {k} coefficients plus a bias; need at least {k + 1} "
            "(use more training images or fewer features)"
        )
    xm, ym = x.mean(axis=0), y.mean(axis=0)
    coef, _, rank, _ = np.linalg.lstsq(x - xm, y - ym, rcond=None)
    intercept = ym - xm @ coef
    return LinearRegressor(coef_=coef, intercept_=intercept, rank_=int(rank))


def localization_errors(pred: np.ndarray, true: np.ndarray) -> np.ndarray:
    """Euclidean distance (metres) between predicted and true positions, both ``(N, 2)``; ``(N,)``."""
    p = _as_2d(pred, "pred", 2)
    t = _as_2d(true, "true", 2)
    if p.shape != t.shape:
        raise ValueError(f"pred {p.shape} and true {t.shape} must have the same shape (N, 2)")
    return np.hypot(p[:, 0] - t[:, 0], p[:, 1] - t[:, 1])


def summarize_errors(errors: np.ndarray) -> dict:
    """Summary of localization errors (metres) as plain Python numbers.

    Returns ``{"mean": float, "median": float, "p90": float, "n": int}`` (p90 = 90th
    percentile, linear interpolation), ready for JSON and tables.
    """
    e = np.asarray(errors, dtype=np.float64)
    if e.ndim != 1 or e.size == 0:
        raise ValueError(f"errors must be a non-empty 1-D array of distances; got shape {e.shape}")
    if not np.all(np.isfinite(e)) or np.any(e < 0):
        raise ValueError("errors must be finite distances >= 0 (see localization_errors)")
    return {
        "mean": float(e.mean()),
        "median": float(np.median(e)),
        "p90": float(np.percentile(e, 90)),
        "n": int(e.size),
    }


def chance_error(train_positions: np.ndarray, test_positions: np.ndarray) -> float:
    """Mean error (metres) of a predictor that always outputs the training centroid.

    The reference level a useful localizer must beat: the mean distance of the test positions
    to the centroid of the training positions. It depends on the route: for positions uniform
    in a 15 x 15 m square it is 15 * (sqrt(2) + asinh(1)) / 6 ~ 5.74 m; for a circular loop
    of radius R around the centroid it is exactly R; our closed loop gives whatever its shape
    gives, so compute it on the actual data rather than quoting a number.
    """
    tr = _as_2d(train_positions, "train_positions", 2)
    te = _as_2d(test_positions, "test_positions", 2)
    c = tr.mean(axis=0)
    return float(np.hypot(te[:, 0] - c[0], te[:, 1] - c[1]).mean())
