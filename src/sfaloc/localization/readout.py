"""Readouts: from the slowest SFA outputs of an image to its position, and two safety measures.

A *readout* maps SFA outputs ``(N, k)`` (e.g. the 8 slowest outputs, no unit) to positions
``(N, 2)``, (x, y) in metres. It is fitted on the training images' outputs and their true
positions and then applied to the outputs of new images. The paper uses a linear regression
(:class:`LinearReadout`); SFA codes position nonlinearly (along a closed loop its slowest
outputs look like sines and cosines of the loop phase), so a linear readout may be what limits
the accuracy. The readouts here share one small interface, :class:`Readout`:
``fit(outputs, xy) -> self``, ``predict(outputs) -> (M, 2)`` metres, ``nbytes`` (bytes of the
fitted model's arrays: what a robot must store) and ``stores_training``.

Model size
    :class:`LinearReadout`, :class:`QuadraticReadout`, :class:`RBFReadout` (Gaussian
    features on a *fixed* number of centres found by k-means) and :class:`CodebookReadout` (a
    fixed number of prototype outputs, each with the mean position of the training images it
    stands for) have a size that does not depend on the number of training images
    (``stores_training = False``). :class:`KNNReadout` keeps
    every training output and position (``stores_training = True``): its size, and its time per
    query, grow with the training set, like the nearest-neighbour baseline
    (:class:`sfaloc.localization.baselines.NearestNeighbourLocalizer`).

Standardisation
    The nonlinear readouts work on standardised outputs ``z = (outputs - mean) / std`` with the
    training mean and std (ddof 0) stored in the model, so that widths, ridges and distances do
    not depend on the arbitrary scale of each output. A constant training output gets std 1
    (it carries nothing; 1 keeps it finite).

Safety measures
    :func:`bound_to_area` clips predictions into the robot's known square area: a readout
    extrapolating from an unusual image can otherwise answer hundreds of metres away.
    :func:`novelty` says how far an image's outputs lie from the nearest training output, in
    units of the training outputs' typical spacing: about 1 for an image like those trained on,
    large for one unlike anything trained on, a flag that its position is unreliable.
"""
from __future__ import annotations

import numpy as np

from sfaloc.localization.baselines import nearest
from sfaloc.localization.regression import LinearRegressor, _as_2d, _as_pair, fit_regression, localization_errors
from sfaloc.sfa.expansion import quadratic_expansion

__all__ = [
    "Readout",
    "LinearReadout",
    "QuadraticReadout",
    "RBFReadout",
    "CodebookReadout",
    "KNNReadout",
    "READOUTS",
    "make_readout",
    "bound_to_area",
    "bounded_answers",
    "novelty",
]

# Lloyd iterations of the k-means that places the RBF centres. Centres only need to cover the
# training outputs evenly, not to be a converged clustering; 10 is enough for that (the
# iterations stop earlier when no assignment changes).
_KMEANS_ITERATIONS = 10


# --------------------------------------------------------------------------- helpers


def _check_alpha(alpha) -> float:
    if isinstance(alpha, bool) or not isinstance(alpha, (int, float, np.integer, np.floating)):
        raise ValueError(f"alpha must be a number >= 0, got {alpha!r}")
    if not np.isfinite(alpha) or alpha < 0:
        raise ValueError(f"alpha must be finite and >= 0, got {alpha!r}")
    return float(alpha)


def _check_positive_int(value, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def _scaling(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Training mean ``(k,)`` and std ``(k,)`` (ddof 0; 1 where an output is constant)."""
    mean = x.mean(axis=0)
    std = x.std(axis=0)
    return mean, np.where(std > 0, std, 1.0)


def _sq_dists(a: np.ndarray, b: np.ndarray, b_sq: np.ndarray) -> np.ndarray:
    """Squared Euclidean distances ``(len(a), len(b))`` as ``|a|^2 - 2 a.b + |b|^2``.

    One matrix product instead of an (M, N, k) difference array, as in the nearest-neighbour
    baseline; clipped at 0 because rounding can make an exact match slightly negative.
    """
    d2 = np.einsum("ij,ij->i", a, a)[:, None] - 2.0 * (a @ b.T) + b_sq[None, :]
    return np.maximum(d2, 0.0, out=d2)


def _ridge(design: np.ndarray, y: np.ndarray, alpha: float) -> tuple[np.ndarray, np.ndarray]:
    """Ridge regression with an unpenalised bias: weights ``(p, 2)`` and intercept ``(2,)``.

    The ridge is ``lam = alpha * trace(A^T A) / p`` with ``A`` the centred design: alpha is
    relative to the mean squared column norm of the design, so the same alpha means the same
    amount of shrinkage whatever N and the scale of the features. Centring leaves the bias out
    of the penalty. Solved as least squares on ``[A; sqrt(lam) I]`` (no normal equations, whose
    condition number is the square of the design's); ``alpha = 0`` is plain OLS (minimum-norm
    solution if the design is rank-deficient).
    """
    dm, ym = design.mean(axis=0), y.mean(axis=0)
    a = design - dm
    p = a.shape[1]
    lam = alpha * float(np.einsum("ij,ij->", a, a)) / p
    if lam > 0:
        a = np.vstack([a, np.sqrt(lam) * np.eye(p)])
        rhs = np.vstack([y - ym, np.zeros((p, y.shape[1]))])
    else:
        rhs = y - ym
    w = np.linalg.lstsq(a, rhs, rcond=None)[0]
    return w, ym - dm @ w


def _kmeans(z: np.ndarray, n_centres: int, seed: int) -> np.ndarray:
    """``n_centres`` centres ``(C, d)`` of the rows of ``z (N, d)``: k-means++ then Lloyd.

    Deterministic for a given ``seed`` (``numpy.random.default_rng(seed)``). k-means++ (Arthur
    & Vassilvitskii 2007) draws each new centre with probability proportional to the squared
    distance to the nearest centre so far, which spreads the centres over all the outputs;
    then at most ``_KMEANS_ITERATIONS`` Lloyd steps. A cluster that empties keeps its centre
    (no NaN, no extra random draw).
    """
    rng = np.random.default_rng(seed)
    n = len(z)
    centres = np.empty((n_centres, z.shape[1]))
    centres[0] = z[rng.integers(n)]
    d2 = np.sum((z - centres[0]) ** 2, axis=1)
    for c in range(1, n_centres):
        total = d2.sum()
        # all points already on a centre (fewer distinct points than centres): draw uniformly
        i = rng.choice(n, p=d2 / total) if total > 0 else rng.integers(n)
        centres[c] = z[i]
        np.minimum(d2, np.sum((z - centres[c]) ** 2, axis=1), out=d2)
    assign = None
    for _ in range(_KMEANS_ITERATIONS):
        new = nearest(z, centres, 1)[0][:, 0]
        if assign is not None and np.array_equal(new, assign):
            break
        assign = new
        counts = np.bincount(assign, minlength=n_centres)
        sums = np.zeros_like(centres)
        np.add.at(sums, assign, z)
        full = counts > 0
        centres[full] = sums[full] / counts[full, None]
    return centres


# --------------------------------------------------------------------------- interface


class Readout:
    """The interface every readout follows (subclasses implement ``_fit``, ``_predict``, ``_arrays``).

    ``fit(outputs (N, k), xy (N, 2) metres) -> self``; ``predict(outputs (M, k)) -> (M, 2)``
    metres; ``nbytes``: bytes of the fitted model's arrays; ``stores_training``: whether the
    model keeps the training outputs (so its size grows with N). ``n_outputs_`` is k after fit.
    """

    stores_training: bool = False
    #: Parameters that only the prediction reads (a fit does not depend on them), so that one fit
    #: serves every value: :meth:`predicting_with`.
    predict_only: tuple = ()

    def __init__(self) -> None:
        self.n_outputs_: int | None = None

    def predicting_with(self, **options) -> "Readout":
        """A copy of this fitted readout that predicts with other values of :attr:`predict_only`
        parameters (positive integers), sharing the fitted arrays: what a fresh readout with those
        values, fitted on the same data, would predict (a validation grid fits once, not per value)."""
        import copy

        self._check_fitted()
        other = sorted(set(options) - set(self.predict_only))
        if other:
            raise ValueError(f"{type(self).__name__}'s fit depends on {', '.join(other)}: fit a new readout "
                             f"(only {', '.join(self.predict_only) or 'nothing'} can change after the fit)")
        new = copy.copy(self)
        for name, value in options.items():
            setattr(new, name, _check_positive_int(value, name))
        return new

    def fit(self, outputs: np.ndarray, xy: np.ndarray) -> "Readout":
        """Fit on the training outputs ``(N, k)`` and their positions ``(N, 2)`` in metres."""
        x, y = _as_pair(outputs, xy, ("outputs", "xy"))
        self._fit(x, y)
        self.n_outputs_ = int(x.shape[1])
        return self

    def predict(self, outputs: np.ndarray) -> np.ndarray:
        """Predicted positions ``(M, 2)`` in metres from outputs ``(M, k)``."""
        self._check_fitted()
        return self._predict(_as_2d(outputs, "outputs", self.n_outputs_))

    @property
    def nbytes(self) -> int:
        """Bytes of the fitted model's arrays (what a robot must store to use it)."""
        self._check_fitted()
        return int(sum(a.nbytes for a in self._arrays()))

    def _check_fitted(self) -> None:
        if self.n_outputs_ is None:
            raise ValueError(f"{type(self).__name__} is not fitted; call fit(outputs, xy) first")

    def _fit(self, x: np.ndarray, y: np.ndarray) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def _predict(self, x: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def _arrays(self) -> list[np.ndarray]:  # pragma: no cover - abstract
        raise NotImplementedError

    def __repr__(self) -> str:
        params = {k: v for k, v in vars(self).items() if not k.endswith("_") and not k.startswith("_")}
        return f"{type(self).__name__}({', '.join(f'{k}={v!r}' for k, v in params.items())})"


class LinearReadout(Readout):
    """The paper's readout: OLS with a bias, separately for x and y.

    Delegates to :func:`sfaloc.localization.regression.fit_regression`; ``regressor_`` is the
    fitted :class:`~sfaloc.localization.regression.LinearRegressor`. Needs N >= k + 1.
    """

    def __init__(self) -> None:
        super().__init__()
        self.regressor_: LinearRegressor | None = None

    def _fit(self, x, y):
        self.regressor_ = fit_regression(x, y)

    def _predict(self, x):
        return self.regressor_.predict(x)

    def _arrays(self):
        return [self.regressor_.coef_, self.regressor_.intercept_]


class QuadraticReadout(Readout):
    """OLS on all monomials of degree 1 and 2 of the standardised outputs, with a small ridge.

    k outputs give k + k (k + 1) / 2 monomials (8 -> 44,
    :func:`sfaloc.sfa.expansion.quadratic_expansion`), many of them strongly correlated, hence
    the ridge ``alpha`` (default 1e-6), relative to the mean squared norm of the centred design's
    columns (see ``_ridge``): large enough to keep a nearly collinear or underdetermined fit
    (N < 45) finite and stable, small enough to leave a well-posed one practically unchanged: it
    shrinks the coefficients by about alpha relative (measured: ~1e-6 of the positions' range,
    microns in a room, far below any localization error). ``alpha = 0`` is plain OLS.

    Attributes (after fit): ``mean_, std_ (k,)`` the scaling; ``coef_ (p, 2)`` metres per
    monomial; ``intercept_ (2,)`` metres.
    """

    def __init__(self, alpha: float = 1e-6) -> None:
        super().__init__()
        self.alpha = _check_alpha(alpha)
        self.mean_ = self.std_ = self.coef_ = self.intercept_ = None

    def _fit(self, x, y):
        self.mean_, self.std_ = _scaling(x)
        self.coef_, self.intercept_ = _ridge(quadratic_expansion((x - self.mean_) / self.std_), y, self.alpha)

    def _predict(self, x):
        return quadratic_expansion((x - self.mean_) / self.std_) @ self.coef_ + self.intercept_

    def _arrays(self):
        return [self.mean_, self.std_, self.coef_, self.intercept_]


class RBFReadout(Readout):
    """Kernel ridge regression on a fixed set of Gaussian centres in (standardised) output space.

    Features of a standardised output vector z: a bias, the k linear terms z, and
    ``exp(-|z - c|^2 / (2 width^2))`` for each centre c; weights by ridge regression (``_ridge``:
    ``alpha`` relative to the mean squared norm of the centred design's columns; the bias is
    not penalised). The model stores only the centres, weights and scaling, so its size is
    independent of the number of training images.

    Parameters
    ----------
    n_centres : int
        Number of centres, placed by seeded k-means (k-means++ then at most 10 Lloyd steps) on
        the standardised training outputs. If there are fewer training outputs than this, all of
        them are the centres.
    width : float or None
        Gaussian width in standardised units (training stds). None: the median, over centres, of
        the distance from each centre to its nearest other centre, i.e. about the spacing of the
        centres, so that neighbouring Gaussians overlap and the fit interpolates smoothly
        between them (coincident centres are left out of the median; 1 if there is one centre).
    alpha : float
        Relative ridge, >= 0.
    seed : int
        Seed of the k-means; two fits with the same seed and data give identical predictions.

    Attributes (after fit): ``mean_, std_ (k,)``; ``centres_ (C, k)`` standardised;
    ``width_`` float; ``coef_ (C + k, 2)`` (Gaussian terms first, then linear); ``intercept_ (2,)``.
    Prediction builds an ``M x C`` feature block (M = 3000, C = 200: 5 MB).
    """

    def __init__(self, n_centres: int = 200, width: float | None = None, alpha: float = 1e-3, seed: int = 0) -> None:
        super().__init__()
        self.n_centres = _check_positive_int(n_centres, "n_centres")
        if width is not None:
            if isinstance(width, bool) or not isinstance(width, (int, float, np.integer, np.floating)) \
                    or not np.isfinite(width) or width <= 0:
                raise ValueError(f"width must be None or a finite number > 0 (training stds), got {width!r}")
            width = float(width)
        self.width = width
        self.alpha = _check_alpha(alpha)
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
            raise ValueError(f"seed must be an integer, got {seed!r}")
        self.seed = int(seed)
        self.mean_ = self.std_ = self.centres_ = self.coef_ = self.intercept_ = None
        self.width_: float | None = None

    def _fit(self, x, y):
        self.mean_, self.std_ = _scaling(x)
        z = (x - self.mean_) / self.std_
        self.centres_ = z.copy() if len(z) <= self.n_centres else _kmeans(z, self.n_centres, self.seed)
        self._centres_sq = np.einsum("ij,ij->i", self.centres_, self.centres_)
        self.width_ = self.width if self.width is not None else self._median_spacing()
        self.coef_, self.intercept_ = _ridge(self._features(z), y, self.alpha)

    def _median_spacing(self) -> float:
        if len(self.centres_) < 2:
            return 1.0
        d2 = _sq_dists(self.centres_, self.centres_, self._centres_sq)
        np.fill_diagonal(d2, np.inf)
        nearest = np.sqrt(d2.min(axis=1))
        nearest = nearest[nearest > 1e-12]  # duplicates among the training points used as centres
        return float(np.median(nearest)) if nearest.size else 1.0

    def _features(self, z: np.ndarray) -> np.ndarray:
        g = _sq_dists(z, self.centres_, self._centres_sq)
        g *= -0.5 / self.width_**2
        return np.concatenate([np.exp(g, out=g), z], axis=1)

    def _predict(self, x):
        return self._features((x - self.mean_) / self.std_) @ self.coef_ + self.intercept_

    def _arrays(self):
        # the squared norms of the centres are a cache, recomputable from centres_: not counted
        return [self.mean_, self.std_, self.centres_, self.coef_, self.intercept_]


class CodebookReadout(Readout):
    """A fixed number of prototypes in (standardised) output space, each labelled with a place.

    Fit: ``n_centres`` prototypes by seeded k-means on the standardised training outputs (as
    :class:`RBFReadout` places its centres); each prototype's position is the mean true position
    of the training images nearest to it (a prototype no image is nearest to is dropped).
    Predict: the mean of the positions of the ``k`` prototypes nearest to the image's outputs,
    weighted by the inverse of their distance. A compressed map in SFA output space: its size is
    ``n_centres`` x (k outputs + 2), whatever the number of training images; it grows with the
    area the robot must know (how many places need their own prototype), not with how many
    times the robot has seen them.

    Its answers are weighted means of training positions, so they lie in the convex hull of the
    places trained on: an image unlike any training image cannot be placed outside the area
    (it is placed at the nearest prototypes' places, and :func:`novelty` flags it).

    Parameters
    ----------
    n_centres : int
        Number of prototypes (fewer if there are fewer training outputs: then all of them).
        The default, 500, is our choice: about two per place of the paper's 279-pose route, so
        that every place has a prototype of its own under several conditions.
    k : int
        Prototypes averaged per prediction (fewer if fewer prototypes remain). The default, 3,
        interpolates between neighbouring places; k = 1 snaps every answer to one prototype's
        place. The experiments do not use these defaults as they are: they choose both per split
        on the training conditions (:mod:`sfaloc.localization.selection`), and use the defaults
        only where nothing can be held out (one training condition).
    seed : int
        Seed of the k-means.

    Attributes (after fit): ``mean_, std_ (k,)``; ``centres_ (C, k)`` standardised;
    ``positions_ (C, 2)`` metres.
    """

    predict_only = ("k",)

    def __init__(self, n_centres: int = 500, k: int = 3, seed: int = 0) -> None:
        super().__init__()
        self.n_centres = _check_positive_int(n_centres, "n_centres")
        self.k = _check_positive_int(k, "k")
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
            raise ValueError(f"seed must be an integer, got {seed!r}")
        self.seed = int(seed)
        self.mean_ = self.std_ = self.centres_ = self.positions_ = None

    def _fit(self, x, y):
        self.mean_, self.std_ = _scaling(x)
        z = (x - self.mean_) / self.std_
        centres = z.copy() if len(z) <= self.n_centres else _kmeans(z, self.n_centres, self.seed)
        assign = nearest(z, centres, 1)[0][:, 0]
        counts = np.bincount(assign, minlength=len(centres))
        sums = np.zeros((len(centres), 2))
        np.add.at(sums, assign, y)
        used = counts > 0
        self.centres_ = centres[used]
        self.positions_ = sums[used] / counts[used, None]
        self._centres_sq = np.einsum("ij,ij->i", self.centres_, self.centres_)

    def _predict(self, x):
        z = (x - self.mean_) / self.std_
        k = min(self.k, len(self.centres_))
        idx, part = nearest(z, self.centres_, k, self._centres_sq)
        dist = np.sqrt(np.maximum(part + np.einsum("ij,ij->i", z, z)[:, None], 0.0))
        # inverse-distance weights; an output on a prototype (distance ~0) takes its place alone
        w = 1.0 / np.maximum(dist, 1e-12)
        w /= w.sum(axis=1, keepdims=True)
        return np.einsum("mk,mkd->md", w, self.positions_[idx])

    def _arrays(self):
        return [self.mean_, self.std_, self.centres_, self.positions_]


class KNNReadout(Readout):
    """Mean position of the ``k`` nearest training outputs (Euclidean, standardised outputs).

    Stores every training output and position (``stores_training = True``): ``nbytes`` grows
    linearly with N. Distances are computed in blocks of 1024 queries (memory 1024 x N float64).
    With ``k = 1`` this is the nearest-neighbour baseline applied to standardised outputs.
    """

    stores_training = True
    predict_only = ("k",)

    def __init__(self, k: int = 5) -> None:
        super().__init__()
        self.k = _check_positive_int(k, "k")
        self.mean_ = self.std_ = self.train_z_ = self.train_xy_ = None

    def _fit(self, x, y):
        if len(x) < self.k:
            raise ValueError(f"k={self.k} neighbours need at least {self.k} training outputs; got {len(x)}")
        self.mean_, self.std_ = _scaling(x)
        self.train_z_ = (x - self.mean_) / self.std_
        self.train_xy_ = y.copy()
        self._train_sq = np.einsum("ij,ij->i", self.train_z_, self.train_z_)

    def _predict(self, x):
        if self.k > len(self.train_z_):  # a k set after the fit (predicting_with)
            raise ValueError(f"k={self.k} neighbours need at least {self.k} training outputs; got {len(self.train_z_)}")
        idx, _ = nearest((x - self.mean_) / self.std_, self.train_z_, self.k, self._train_sq)
        return self.train_xy_[idx].mean(axis=1)

    def _arrays(self):
        return [self.mean_, self.std_, self.train_z_, self.train_xy_]


READOUTS: dict[str, type[Readout]] = {
    "linear": LinearReadout,
    "quadratic": QuadraticReadout,
    "rbf": RBFReadout,
    "codebook": CodebookReadout,
    "knn": KNNReadout,
}


def make_readout(name: str, **kwargs) -> Readout:
    """A new, unfitted readout by name (a key of :data:`READOUTS`), with its parameters."""
    if name not in READOUTS:
        raise ValueError(f"unknown readout {name!r}; known readouts: {', '.join(READOUTS)}")
    return READOUTS[name](**kwargs)


# --------------------------------------------------------------------------- safety measures


def bound_to_area(pred: np.ndarray, half_size: float) -> np.ndarray:
    """Predictions ``(M, 2)`` metres clipped into the square ``[-half_size, half_size]^2``.

    The robot's area is known; a position outside it is certainly wrong, and the nearest point
    of the area is never further from the truth than the prediction was. Returns a new array.
    """
    p = _as_2d(pred, "pred", 2)
    if isinstance(half_size, bool) or not isinstance(half_size, (int, float, np.integer, np.floating)) \
            or not np.isfinite(half_size) or half_size <= 0:
        raise ValueError(f"half_size must be a finite number of metres > 0, got {half_size!r}")
    return np.clip(p, -float(half_size), float(half_size))


def bounded_answers(raw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A method's raw answers ``(M, 2)`` metres kept inside the robot's area, and by how much each
    was outside it: ``(pred (M, 2), outside_m (M,))`` (:data:`sfaloc.world.trajectory.AREA_SIZE`)."""
    from sfaloc.world.trajectory import AREA_SIZE

    pred = bound_to_area(raw, AREA_SIZE / 2)
    return pred, localization_errors(raw, pred)


def novelty(outputs: np.ndarray, train_outputs: np.ndarray) -> np.ndarray:
    """How unlike every training output each output vector is, ``(M,)`` float >= 0.

    Both are standardised with the training outputs' mean and std (ddof 0; 1 for a constant
    dimension). The score of an output is its distance to the nearest training output, divided by
    the typical spacing of the training outputs: the median, over the distinct training outputs,
    of the distance to their nearest other one (no spacing when all coincide: then the distance
    itself). About 1 for a view like those trained on; large for one whose outputs
    lie away from everything seen in training, even where they stay inside the training range (a
    foggy view's outputs, measured in notebook 11, lie inside the box of the training outputs but
    tens of spacings from any of them): a flag that its position is unreliable.
    """
    tr = _as_2d(train_outputs, "train_outputs")
    x = _as_2d(outputs, "outputs", tr.shape[1])
    mean, std = _scaling(tr)
    z, t = (x - mean) / std, (tr - mean) / std
    t_sq = np.einsum("ij,ij->i", t, t)
    part = nearest(z, t, 1, t_sq)[1][:, 0]
    dist = np.sqrt(np.maximum(part + np.einsum("ij,ij->i", z, z), 0.0))
    u = np.unique(t, axis=0)  # copies of one output would make its nearest other output 0 away
    if len(u) < 2:
        return dist
    # the nearest other distinct training output: the second nearest (the first is the output itself)
    u_sq = np.einsum("ij,ij->i", u, u)
    spacing = np.sqrt(np.maximum(nearest(u, u, 2, u_sq)[1][:, 1] + u_sq, 0.0))
    return dist / max(float(np.median(spacing)), 1e-12)
