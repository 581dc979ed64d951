"""Slow Feature Analysis (SFA) models: linear, quadratic and the paper's two-step model.

Paper Sec. III-A (Haris, Franzius & Bauer-Wersing, IROS 2019), after Wiskott & Sejnowski
(2002): find functions g_j of the input x(t) whose outputs s_j(t) = g_j(x(t)) minimise

    Delta(s_j) = < s_j'(t)^2 >_t

subject to < s_j > = 0 (zero mean), < s_j^2 > = 1 (unit variance) and < s_i s_j > = 0 for
i < j (decorrelation), ordered by ascending Delta. For linear g_j this is the generalized
symmetric eigenproblem  Cd w = Delta C w  with C the centred covariance of x and Cd the
*uncentred* second-moment matrix of the discrete derivative x[t+1] - x[t].

:class:`LinearSFA` feeds its input, batch by batch, to a
:class:`~sfaloc.sfa.moments.MomentAccumulator` (C, Cd, mean) and then solves the eigenproblem
with :func:`~sfaloc.sfa.solver.solve_sfa` (whitening with a rank threshold, sign convention).
:class:`QuadraticSFA` is :func:`~sfaloc.sfa.expansion.quadratic_expansion` followed by it,
:class:`TwoStepSFA` the paper's Fourier model, a LinearSFA then a QuadraticSFA.

Conventions (rows are time, columns are signals), chosen to agree with MDP's ``SFANode``:

* ``C`` is the centred covariance normalised by the number of samples T, ``Cd`` the mean of
  outer products of the derivative rows (T - 1 per chunk). So outputs have zero mean and unit
  variance (``np.var``, ddof=0) on the training data, and ``delta_`` is *exactly* the mean of
  squared differences of each output on the training data (per unit time step). MDP divides by
  (T - 1) and (T_d - 1) instead; its ``d`` values differ from ours by a factor
  1 - 1/(T - 1)^2 (for one chunk), i.e. not visibly.
* Chunks: ``fit`` takes one (T, D) array or a list of them. Each list element is a separate
  sequence: there is no derivative across the seam between two chunks (as if MDP's ``train``
  were called once per chunk).
* Rank deficiency and the sign convention: see :mod:`sfaloc.sfa.solver`. ``weights_`` maps the
  centred (possibly expanded) input to the outputs.
* Covariances are accumulated in float64 in batches of ``batch_size`` rows, so large inputs
  never need a float64 copy of the whole data. ``partial_fit`` + ``finish_fit`` expose that path.
* Save format: see :mod:`sfaloc.sfa.base`; :func:`sfaloc.sfa.load_model` reads any model back.
"""
from __future__ import annotations

from typing import Callable, Sequence

import warnings

import numpy as np

from sfaloc.sfa.base import SFAModel, as_chunks, check_finite, check_output, prefixed, unprefixed
from sfaloc.sfa.expansion import _triu_pairs, expanded_dim, quadratic_expansion
from sfaloc.sfa.moments import BLOCK_ROWS, MomentAccumulator
from sfaloc.sfa.solver import DEFAULT_RANK_THRESHOLD, solve_sfa

DEFAULT_BATCH_SIZE = 8192
#: An underdetermined fit (no more samples than input dimensions: the covariance has rank < D,
#: the case :class:`UnderdeterminedWarning` names) interpolates its training sequence: directions
#: the data barely span are perfectly slow in-sample, which of them comes out is decided by
#: rounding (other BLAS kernels moved such fits by metres; a 1e-12 perturbation of the input moved
#: an answer by 15 m: docs/numerics.md), and its outputs on new data are arbitrary. Such fits
#: (``ridge="auto"``) are solved as if white noise of ``UNDERDETERMINED_RIDGE`` times each
#: input's variance (-40 dB) had been added, in expectation (:func:`~sfaloc.sfa.solver.solve_sfa`'s
#: ``ridge``): those directions then look fast, as noise does, and the fit is stable. Our choice,
#: made on the stability it buys (``tools/conditioning_probe.py``), not on any test error; every
#: determined fit is solved as before.
UNDERDETERMINED_RIDGE = 1e-4


class UnderdeterminedWarning(UserWarning):
    """SFA was fitted on no more samples than input dimensions: the covariance is singular, and
    the solution is the whitening's regularised one (:mod:`sfaloc.sfa.solver`), which fits the
    training sequence and may generalise poorly."""


# --------------------------------------------------------------------------------------------
# linear SFA
# --------------------------------------------------------------------------------------------
class LinearSFA(SFAModel):
    """Linear SFA: outputs y = (x - mean_) @ weights_, ordered by ascending Delta.

    Parameters
    ----------
    output_dim : number of slowest outputs kept (None: all usable directions).
    rank_threshold : relative eigenvalue threshold of the whitening step; directions of the
        input covariance with variance <= rank_threshold * (largest variance) are dropped.
    batch_size : rows per batch when accumulating the float64 covariances.

    ridge : ``"auto"`` (default): :data:`UNDERDETERMINED_RIDGE` when the fit is underdetermined
        (no more samples than input dimensions), else none; or a number >= 0
        (:func:`~sfaloc.sfa.solver.solve_sfa`'s ``ridge``; 0: never).

    Fitted attributes: ``mean_`` (D,), ``weights_`` (D, output_dim), ``delta_``, ``eta_``,
    ``input_dim_``, ``n_samples_``, ``n_diff_``, ``rank_`` (usable directions after whitening),
    ``ridge_`` (the ridge the fit was solved with).
    """

    def __init__(self, output_dim: int | None = None, rank_threshold: float = DEFAULT_RANK_THRESHOLD,
                 batch_size: int = DEFAULT_BATCH_SIZE, ridge: float | str = "auto"):
        if not (ridge == "auto" or (isinstance(ridge, (int, float)) and not isinstance(ridge, bool)
                                    and np.isfinite(ridge) and ridge >= 0)):
            raise ValueError(f"ridge must be 'auto' or a finite number >= 0, got {ridge!r}")
        self.ridge = ridge
        if output_dim is not None and (int(output_dim) != output_dim or output_dim < 1):
            raise ValueError(f"output_dim must be a positive integer or None, got {output_dim!r}")
        if not rank_threshold >= 0:
            raise ValueError(f"rank_threshold must be >= 0, got {rank_threshold!r}")
        if int(batch_size) < 2:
            raise ValueError(f"batch_size must be >= 2, got {batch_size!r}")
        self._output_dim = None if output_dim is None else int(output_dim)
        self.rank_threshold = float(rank_threshold)
        self.batch_size = int(batch_size)
        self.fitted_ = False
        self._reset_accumulators()

    # -- public attributes ---------------------------------------------------------------
    @property
    def output_dim(self) -> int | None:
        """Number of outputs: the requested value, or after a fit with None the actual one."""
        if self._output_dim is None and self.fitted_:
            return int(self.weights_.shape[1])
        return self._output_dim

    # -- accumulation ----------------------------------------------------------------------
    def _reset_accumulators(self) -> None:
        self._moments = MomentAccumulator()

    def _accumulate(self, chunks: Sequence[np.ndarray], func: Callable | None = None,
                    what: str = "x") -> None:
        """Stream chunks (optionally mapped batch by batch by ``func``) into the moments.

        Mapped batches are at most :data:`~sfaloc.sfa.moments.BLOCK_ROWS` rows: the mapped
        block (a quadratic expansion) is then still in cache when the moments read it, and no
        batch-sized array of it is ever allocated."""
        bs = self.batch_size if func is None else min(self.batch_size, BLOCK_ROWS)
        for ci, c in enumerate(chunks):
            name = what if len(chunks) == 1 else f"{what}[{ci}]"
            t = c.shape[0]
            if t < 2:
                raise ValueError(
                    f"{name} has {t} sample(s); SFA needs at least 2 consecutive samples per "
                    "chunk to compute a time derivative. Join short pieces into longer chunks."
                )
            for s in range(0, t, bs):
                raw = c[s : s + bs]
                check_finite(raw, name)
                b = func(raw) if func is not None else raw
                # the batches of one chunk are one sequence: derivative across their seams
                self._moments.update(b, continues=s > 0, what=name)

    def partial_fit(self, x) -> "LinearSFA":
        """Add one chunk (a (T, D) array) or a list of chunks to the covariance estimates.

        Call :meth:`finish_fit` afterwards. No derivative is taken across chunk seams.
        """
        chunks = as_chunks(x)
        d = chunks[0].shape[1]
        acc_dim = self._moments.dim
        if acc_dim is not None and d != acc_dim:
            raise ValueError(f"x has {d} columns but earlier chunks had {acc_dim}")
        self._check_output_dim(d)
        self._accumulate(chunks)
        return self

    def _check_output_dim(self, d: int) -> None:
        if self._output_dim is not None and self._output_dim > d:
            raise ValueError(
                f"output_dim={self._output_dim} is larger than the input dimension {d}; "
                f"ask for at most {d} outputs (or expand the input, e.g. QuadraticSFA)"
            )

    def fit(self, x) -> "LinearSFA":
        """Fit on a (T, D) array or a list of (T_i, D) chunks; returns self."""
        self._reset_accumulators()
        self.fitted_ = False
        self.partial_fit(x)
        return self.finish_fit()

    def finish_fit(self) -> "LinearSFA":
        """Solve the SFA eigenproblem from the accumulated covariances; returns self."""
        acc = self._moments
        if acc.n == 0:
            raise RuntimeError("no data accumulated; call partial_fit(x) or fit(x) first")
        if acc.n_diff == 0:
            raise ValueError("no time derivative available; every chunk needs >= 2 samples")
        self._check_output_dim(acc.dim)
        mom = acc.fix()
        n = mom.n
        ridge = self.ridge if self.ridge != "auto" else (UNDERDETERMINED_RIDGE if n <= acc.dim else 0.0)
        sol = solve_sfa(mom.cov, mom.dcov, self._output_dim, self.rank_threshold, n_samples=n, ridge=float(ridge))
        self.ridge_ = float(ridge)
        if ridge:
            # The regularised problem's weights give outputs of variance 1 - ridge w' diag(C) w:
            # scaled back to unit variance on the training data, and Delta is then measured on it
            # (so delta_ stays the outputs' mean squared derivative; they are decorrelated up to
            # O(ridge)), in ascending order.
            w = sol.weights
            w = w / np.sqrt(np.einsum("ij,ij->j", w, mom.cov @ w))
            delta = np.maximum(np.einsum("ij,ij->j", w, mom.dcov @ w), 0.0)
            order = np.argsort(delta, kind="stable")
            sol = sol._replace(weights=w[:, order], delta=delta[order])
        if n <= acc.dim:  # a centred covariance of n samples has rank <= n - 1 < D
            warnings.warn(
                f"SFA on {n} samples of {acc.dim} input dimensions is underdetermined (the covariance "
                f"has rank <= {n - 1}): it whitens over the {sol.rank} directions above the rank "
                f"threshold ({self.rank_threshold:g} of the largest eigenvalue of the scaled covariance) "
                "and drops the rest" + (f", and is regularised (ridge {ridge:g}: white noise at that fraction of "
                                        "each input's variance, in expectation)" if ridge else "")
                + ", so it fits the training sequence and may generalise poorly; "
                "more samples or fewer inputs make it determined",
                UnderdeterminedWarning, stacklevel=3)
        self.weights_, self.delta_, self.rank_ = sol.weights, sol.delta, sol.rank
        self.mean_ = mom.mean
        self._bias = None
        self.n_samples_ = int(n)
        self.n_diff_ = int(mom.n_diff)
        self.eta_ = n / (2 * np.pi) * np.sqrt(np.clip(self.delta_, 0, None))
        self.input_dim_ = int(acc.dim)
        self._reset_accumulators()
        self.fitted_ = True
        return self

    # -- use -------------------------------------------------------------------------------
    def transform(self, x) -> np.ndarray:
        """Slow features of ``x`` (T, D) -> (T, output_dim), float64."""
        x = self._check_input(x, finite=False)
        return check_output(self.project(x), x)

    def project(self, x: np.ndarray) -> np.ndarray:
        """(T, D) -> (T, output_dim): :meth:`transform` without its checks of the input and the
        outputs, for a composite model that checked its own input (the hierarchy's nodes)."""
        # (x - mean) @ W computed as x @ W - mean @ W: no centred copy of x
        out = np.empty((x.shape[0], self.weights_.shape[1]))
        bias = self.__dict__.get("_bias")
        if bias is None:  # cached: constant once fitted (fitting resets it)
            bias = self._bias = self.mean_ @ self.weights_
        bs = self.batch_size
        for s in range(0, x.shape[0], bs):
            b = np.asarray(x[s : s + bs], dtype=np.float64)
            np.matmul(b, self.weights_, out=out[s : s + bs])
        out -= bias
        return out

    def _project_one(self, x: np.ndarray) -> np.ndarray:
        """(D,) -> (output_dim,): :meth:`project` of one row, without batching."""
        bias = self.__dict__.get("_bias")
        if bias is None:
            bias = self._bias = self.mean_ @ self.weights_
        return x @ self.weights_ - bias

    # -- persistence -----------------------------------------------------------------------
    def _params(self) -> dict:
        return {"output_dim": self._output_dim, "rank_threshold": self.rank_threshold,
                "batch_size": self.batch_size}

    def to_state(self) -> tuple[dict, dict]:
        meta = {"class": type(self).__name__, "params": self._params(),
                "input_dim": self.input_dim_, "n_samples": self.n_samples_,
                "n_diff": self.n_diff_, "rank": self.rank_}
        arrays = {"mean": self.mean_, "weights": self.weights_, "delta": self.delta_,
                  "eta": self.eta_}
        return meta, arrays

    @classmethod
    def from_state(cls, meta: dict, arrays: dict) -> "LinearSFA":
        m = cls(**meta["params"])
        m.mean_ = arrays["mean"]
        m.weights_ = arrays["weights"]
        m.delta_ = arrays["delta"]
        m.eta_ = arrays["eta"]
        m.input_dim_ = int(meta["input_dim"])
        m.n_samples_ = int(meta["n_samples"])
        m.n_diff_ = int(meta["n_diff"])
        m.rank_ = int(meta["rank"])
        m.fitted_ = True
        return m

    def __repr__(self) -> str:
        return f"{type(self).__name__}(output_dim={self._output_dim})"


# --------------------------------------------------------------------------------------------
# quadratic SFA
# --------------------------------------------------------------------------------------------
class QuadraticSFA(SFAModel):
    """Quadratic SFA: :func:`quadratic_expansion` (degree 1 and 2 monomials, as MDP's
    ``QuadraticExpansionNode``) followed by :class:`LinearSFA` on the expanded signal.

    The expansion is applied batch by batch, so the expanded data never exists in full.
    ``noise_std`` > 0 adds seeded Gaussian noise to the expanded signal during training only
    (as in hierarchical networks, to regularise); default 0.
    """

    def __init__(self, output_dim: int | None = None, rank_threshold: float = DEFAULT_RANK_THRESHOLD,
                 batch_size: int = DEFAULT_BATCH_SIZE, noise_std: float = 0.0, seed: int = 0):
        self.sfa = LinearSFA(output_dim, rank_threshold, batch_size)
        if not noise_std >= 0:
            raise ValueError(f"noise_std must be >= 0, got {noise_std!r}")
        self.noise_std = float(noise_std)
        self.seed = int(seed)
        self.fitted_ = False

    @property
    def output_dim(self) -> int | None:
        return self.sfa.output_dim

    @property
    def delta_(self) -> np.ndarray:
        return self.sfa.delta_

    @property
    def eta_(self) -> np.ndarray:
        return self.sfa.eta_

    def fit(self, x) -> "QuadraticSFA":
        chunks = as_chunks(x)
        d = chunks[0].shape[1]
        od = self.sfa._output_dim
        if od is not None and od > expanded_dim(d):
            raise ValueError(
                f"output_dim={od} is larger than the expanded dimension {expanded_dim(d)} "
                f"of a {d}-dimensional input; ask for fewer outputs"
            )
        self.fitted_ = False
        self.sfa.fitted_ = False
        self.sfa._reset_accumulators()
        rng = np.random.default_rng(self.seed)
        # one buffer for every block's expansion (_accumulate maps blocks of at most BLOCK_ROWS
        # rows): a fresh one per block would cost more in page faults than the products
        buf = np.empty((BLOCK_ROWS, expanded_dim(d)))

        def func(b):
            e = quadratic_expansion(np.asarray(b, dtype=np.float64), out=buf[: len(b)])
            if self.noise_std > 0:
                e += self.noise_std * rng.standard_normal(e.shape)
            return e
        self.sfa._accumulate(chunks, func)
        self.sfa.finish_fit()
        self.input_dim_ = int(d)
        self.fitted_ = True
        return self

    def transform(self, x) -> np.ndarray:
        x = self._check_input(x, finite=False)
        bs = self.sfa.batch_size
        out = np.empty((x.shape[0], self.sfa.weights_.shape[1]))
        for s in range(0, x.shape[0], bs):
            e = quadratic_expansion(np.asarray(x[s : s + bs], dtype=np.float64))
            out[s : s + bs] = self.sfa.project(e)
        return check_output(out, x)

    def _params(self) -> dict:
        p = self.sfa._params()
        p.update(noise_std=self.noise_std, seed=self.seed)
        return p

    def to_state(self):
        meta_s, arr_s = self.sfa.to_state()
        meta = {"class": type(self).__name__, "params": self._params(),
                "input_dim": self.input_dim_, "sfa": meta_s}
        return meta, prefixed(arr_s, "sfa")

    @classmethod
    def from_state(cls, meta, arrays):
        m = cls(**meta["params"])
        m.sfa = LinearSFA.from_state(meta["sfa"], unprefixed(arrays, "sfa"))
        m.input_dim_ = int(meta["input_dim"])
        m.fitted_ = True
        return m

    def __repr__(self) -> str:
        return f"QuadraticSFA(output_dim={self.sfa._output_dim})"


# --------------------------------------------------------------------------------------------
# two-step model (the paper's Fourier model)
# --------------------------------------------------------------------------------------------
class TwoStepSFA(SFAModel):
    """The paper's Fourier model: LinearSFA (450 -> ``linear_dim``=20), then QuadraticSFA
    (``linear_dim`` -> ``output_dim``=8). Both steps see the same chunks (no seam derivative)."""

    def __init__(self, linear_dim: int = 20, output_dim: int = 8,
                 rank_threshold: float = DEFAULT_RANK_THRESHOLD, batch_size: int = DEFAULT_BATCH_SIZE):
        if output_dim is None or int(output_dim) != output_dim or output_dim < 1:
            raise ValueError(f"output_dim must be a positive integer, got {output_dim!r}")
        if linear_dim is None or int(linear_dim) != linear_dim or linear_dim < 1:
            raise ValueError(f"linear_dim must be a positive integer, got {linear_dim!r}")
        self.linear_dim = int(linear_dim)
        self.rank_threshold = float(rank_threshold)
        self.batch_size = int(batch_size)
        self.step1 = LinearSFA(self.linear_dim, rank_threshold, batch_size)
        self.step2 = QuadraticSFA(int(output_dim), rank_threshold, batch_size)
        self.fitted_ = False

    @property
    def output_dim(self) -> int:
        return self.step2.output_dim

    @property
    def delta_(self) -> np.ndarray:
        return self.step2.delta_

    @property
    def eta_(self) -> np.ndarray:
        return self.step2.eta_

    def fit(self, x) -> "TwoStepSFA":
        chunks = as_chunks(x)
        self.fitted_ = False
        self.step1.fit(chunks)
        self.step2.fit([self.step1.transform(c) for c in chunks])
        self.input_dim_ = self.step1.input_dim_
        self.fitted_ = True
        return self

    def transform(self, x) -> np.ndarray:
        self._check_fitted("transform")
        return self.step2.transform(self.step1.transform(x))

    def transform_one(self, x) -> np.ndarray:
        """Slow features of one input vector: (input_dim,) -> (output_dim,).

        The same result as ``transform(x[None])[0]`` up to rounding, without the
        batching and per-step checks that cost more than the arithmetic for a single frame (the
        robot's per-frame path, :mod:`sfaloc.localization.localizer`, goes further: :meth:`folded`).
        """
        self._check_fitted("transform_one")
        x = np.asarray(x)
        if x.shape != (self.input_dim_,):
            raise ValueError(f"x has shape {x.shape}; transform_one needs one vector of shape "
                             f"({self.input_dim_},) (use transform for a (T, D) array)")
        y = self.step1._project_one(x)
        return check_output(self.step2.sfa._project_one(quadratic_expansion(y[None])[0]), x)

    def folded(self) -> tuple[np.ndarray, np.ndarray]:
        """The fitted model as two matrices, for one input at a time without any expansion.

        Returns ``(w1, w2)``: ``w1`` (D + 1, d) and ``w2`` ((d + 1)^2, m), float64, with
        ``y = [x, 1] @ w1`` the linear step's d outputs for one input x (D,) and
        ``outer([y, 1], [y, 1]).ravel() @ w2`` the model's m outputs (:meth:`transform_one`).
        The biases (mean @ weights) become the rows that multiply the appended 1; the quadratic
        step's monomials (y_i, then y_i y_j for i <= j in :func:`quadratic_expansion`'s order)
        become the entries of the outer product they equal (y_i at [d, i], y_i y_j at [i, j];
        [j, i] and the rest weigh 0).
        """
        self._check_fitted("folded")
        s1, s2 = self.step1, self.step2.sfa
        d = s1.weights_.shape[1]
        w1 = np.vstack([s1.weights_, -(s1.mean_ @ s1.weights_)[None]])
        w = s2.weights_
        q = np.zeros((d + 1, d + 1, w.shape[1]))
        q[d, :d] = w[:d]
        q[_triu_pairs(d)] = w[d:]
        q[d, d] = -(s2.mean_ @ w)
        return np.ascontiguousarray(w1), q.reshape((d + 1) ** 2, -1)

    def to_state(self):
        m1, a1 = self.step1.to_state()
        m2, a2 = self.step2.to_state()
        meta = {"class": "TwoStepSFA", "input_dim": self.input_dim_,
                "params": {"linear_dim": self.linear_dim, "output_dim": self.output_dim,
                           "rank_threshold": self.rank_threshold, "batch_size": self.batch_size},
                "step1": m1, "step2": m2}
        return meta, {**prefixed(a1, "step1"), **prefixed(a2, "step2")}

    @classmethod
    def from_state(cls, meta, arrays):
        m = cls(**meta["params"])
        m.step1 = LinearSFA.from_state(meta["step1"], unprefixed(arrays, "step1"))
        m.step2 = QuadraticSFA.from_state(meta["step2"], unprefixed(arrays, "step2"))
        m.input_dim_ = int(meta["input_dim"])
        m.fitted_ = True
        return m

    def __repr__(self) -> str:
        return f"TwoStepSFA(linear_dim={self.linear_dim}, output_dim={self.step2.sfa._output_dim})"


__all__ = ["LinearSFA", "QuadraticSFA", "TwoStepSFA", "DEFAULT_BATCH_SIZE", "DEFAULT_RANK_THRESHOLD"]
