"""Two baselines a robotics reader would try before SFA, on the same Fourier features.

``NearestNeighbourLocalizer``
    Place recognition with the "Fourier signature" (Menegatti et al. 2004): the test image
    gets the position of the training image whose feature vector is nearest (Euclidean).
    No learning of invariance: it works as long as a condition change moves features less
    than a change of place does.
``PCARegressor``
    The unsupervised, non-temporal counterpart of the SFA model: project the features on
    their ``n_components`` (default 8, as many as the paper's SFA outputs) principal
    components, then the same OLS regression as for SFA (:func:`sfaloc.localization.regression.fit_regression`).
    PCA keeps the directions of largest variance, which under changing lighting are often the
    condition, not the place; SFA keeps the slowest ones.
"""
from __future__ import annotations

import numpy as np

from sfaloc.localization.regression import LinearRegressor, _as_2d, _as_pair, fit_regression

__all__ = ["NearestNeighbourLocalizer", "PCARegressor", "nearest"]

#: Query rows per block of the distance computations: a block is ``CHUNK_SIZE x N`` float64.
CHUNK_SIZE = 1024


def nearest(queries: np.ndarray, points: np.ndarray, k: int = 1, points_sq: np.ndarray | None = None,
            chunk_size: int = CHUNK_SIZE) -> tuple[np.ndarray, np.ndarray]:
    """The ``k`` nearest ``points (N, d)`` (Euclidean) of each of ``queries (M, d)``, nearest first.

    Returns indices ``(M, k)`` and the partial squared distances ``|p|^2 - 2 q.p`` of those points
    ``(M, k)`` (add ``|q|^2`` for the squared distance: a per-query constant, which leaves the order
    alone, so it is added only where needed). One matrix product per block of ``chunk_size``
    queries, far faster than differences, and memory ``chunk_size x N`` whatever M is. For k = 1
    ties go to the lowest index; for k > 1 (``argpartition``, no full sort) their order among
    exactly equal distances is unspecified. ``points_sq``: ``|p|^2`` if already computed.
    """
    if points_sq is None:
        points_sq = np.einsum("ij,ij->i", points, points)
    n = len(points)
    idx = np.empty((len(queries), k), dtype=np.int64)
    part = np.empty((len(queries), k), dtype=np.float64)
    for s in range(0, len(queries), chunk_size):
        d2 = points_sq[None, :] - 2.0 * (queries[s : s + chunk_size] @ points.T)
        if k == 1:
            i = np.argmin(d2, axis=1)[:, None]
        else:
            i = np.argpartition(d2, k - 1, axis=1)[:, :k] if k < n else np.broadcast_to(np.arange(n), d2.shape)
            i = np.take_along_axis(i, np.argsort(np.take_along_axis(d2, i, axis=1), axis=1, kind="stable"), axis=1)
        idx[s : s + len(d2)] = i
        part[s : s + len(d2)] = np.take_along_axis(d2, i, axis=1)
    return idx, part


class NearestNeighbourLocalizer:
    """Nearest-neighbour localization in feature space: the position of the nearest training
    image, or with ``k > 1`` the mean position of the ``k`` nearest.

    Parameters
    ----------
    k : int
        Training images whose positions are averaged (1: the raw map, one view).
    chunk_size : int
        Test vectors processed per block; the distance block is ``chunk_size x N_train``
        float64 (1024 x 2790 is 23 MB), so memory stays small for any test set size.
    """

    def __init__(self, chunk_size: int = CHUNK_SIZE, k: int = 1):
        if isinstance(chunk_size, bool) or not isinstance(chunk_size, (int, np.integer)) or chunk_size < 1:
            raise ValueError(f"chunk_size must be a positive integer, got {chunk_size!r}")
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 1:
            raise ValueError(f"k must be a positive integer, got {k!r}")
        self.chunk_size = int(chunk_size)
        self.k = int(k)
        self.train_features_: np.ndarray | None = None
        self.train_xy_: np.ndarray | None = None

    def fit(self, train_features: np.ndarray, train_xy: np.ndarray) -> "NearestNeighbourLocalizer":
        """Store the training features ``(N, d)`` and their positions ``(N, 2)`` (metres)."""
        x, y = _as_pair(train_features, train_xy, ("train_features", "train_xy"))
        self.train_features_ = x.copy()
        self.train_xy_ = y.copy()
        self._sq = np.einsum("ij,ij->i", x, x)
        return self

    def _check_fitted(self) -> None:
        if self.train_features_ is None:
            raise ValueError("NearestNeighbourLocalizer is not fitted; call fit(train_features, train_xy) first")

    def kneighbors(self, test_features: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Index ``(M,)`` of the nearest training vector and its Euclidean distance ``(M,)``.

        Squared distances are computed as ``|a|^2 - 2 a.b + |b|^2`` (one matrix product per
        block, far faster than differences); ties go to the lowest training index.
        """
        self._check_fitted()
        t = _as_2d(test_features, "test_features", self.train_features_.shape[1])
        idx, part = nearest(t, self.train_features_, 1, self._sq, self.chunk_size)
        # add |b|^2 only for the winners; clip tiny negatives from rounding
        dist = np.sqrt(np.maximum(part[:, 0] + np.einsum("ij,ij->i", t, t), 0.0))
        idx = idx[:, 0]
        return idx, dist

    def predict(self, test_features: np.ndarray) -> np.ndarray:
        """Positions ``(M, 2)`` (metres) of the nearest training images of ``test_features (M, d)``
        (with ``k > 1``: the mean position of the ``k`` nearest)."""
        if self.k == 1:
            idx, _ = self.kneighbors(test_features)
            return self.train_xy_[idx]
        self._check_fitted()
        t = _as_2d(test_features, "test_features", self.train_features_.shape[1])
        k = min(self.k, len(self.train_features_))
        idx, _ = nearest(t, self.train_features_, k, self._sq, self.chunk_size)
        return self.train_xy_[idx].mean(axis=1)


class PCARegressor:
    """PCA to ``n_components`` dimensions, then OLS with a bias to (x, y).

    PCA is on centred features via SVD; each component's sign is fixed so that its entry of
    largest magnitude is positive (deterministic, independent of the order of the samples).

    Attributes (after fit)
    ----------------------
    mean_ : (d,)          feature mean
    components_ : (n, d)  orthonormal principal axes, by decreasing variance
    explained_variance_ : (n,)  variance of the training scores along each axis
    regressor_ : :class:`~sfaloc.localization.regression.LinearRegressor` from the scores
    """

    def __init__(self, n_components: int = 8):
        if isinstance(n_components, bool) or not isinstance(n_components, (int, np.integer)) or n_components < 1:
            raise ValueError(f"n_components must be a positive integer, got {n_components!r}")
        self.n_components = int(n_components)
        self.mean_ = self.components_ = self.explained_variance_ = None
        self.regressor_: LinearRegressor | None = None

    def fit(self, train_features: np.ndarray, train_xy: np.ndarray) -> "PCARegressor":
        """Fit PCA on ``train_features (N, d)`` and the regression to ``train_xy (N, 2)`` metres."""
        x, y = _as_pair(train_features, train_xy, ("train_features", "train_xy"))
        n, d = x.shape
        if self.n_components > min(n - 1, d):
            raise ValueError(
                f"n_components={self.n_components} is more than the {min(n - 1, d)} components that "
                f"{n} samples of {d} features can have; lower n_components"
            )
        self.mean_ = x.mean(axis=0)
        _, s, vt = np.linalg.svd(x - self.mean_, full_matrices=False)
        comps = vt[: self.n_components]
        signs = np.sign(comps[np.arange(len(comps)), np.argmax(np.abs(comps), axis=1)])
        self.components_ = comps * signs[:, None]
        self.explained_variance_ = s[: self.n_components] ** 2 / (n - 1)
        self.regressor_ = fit_regression(self.transform(x), y)
        return self

    def _check_fitted(self) -> None:
        if self.components_ is None:
            raise ValueError("PCARegressor is not fitted; call fit(train_features, train_xy) first")

    def transform(self, features: np.ndarray) -> np.ndarray:
        """Principal-component scores ``(M, n_components)`` of ``features (M, d)``."""
        self._check_fitted()
        x = _as_2d(features, "features", self.components_.shape[1])
        return (x - self.mean_) @ self.components_.T

    def predict(self, test_features: np.ndarray) -> np.ndarray:
        """Predicted positions ``(M, 2)`` in metres."""
        self._check_fitted()
        return self.regressor_.predict(self.transform(test_features))
