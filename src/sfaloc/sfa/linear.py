"""Slow Feature Analysis (SFA): linear, quadratic and the paper's two-step model.

Paper Sec. III-A (Haris, Franzius & Bauer-Wersing, IROS 2019), after Wiskott & Sejnowski
(2002): find functions g_j of the input x(t) whose outputs s_j(t) = g_j(x(t)) minimise

    Delta(s_j) = < s_j'(t)^2 >_t

subject to < s_j > = 0 (zero mean), < s_j^2 > = 1 (unit variance) and < s_i s_j > = 0 for
i < j (decorrelation), ordered by ascending Delta. For linear g_j this is the generalized
symmetric eigenproblem  Cd w = Delta C w  with C the centred covariance of x and Cd the
*uncentred* second-moment matrix of the discrete derivative x[t+1] - x[t].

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
* Whitening with a threshold: C = U diag(s) U^T; directions with s <= rank_threshold * max(s)
  are dropped (constant pixels, duplicated columns, more dimensions than samples). If fewer
  usable directions remain than ``output_dim`` a ``ValueError`` names the remedies.
  Then eigh of the whitened Cd gives the Delta values (ascending) and rotations.
* Sign convention: outputs are unique only up to sign. We make the largest-magnitude entry of
  each weight vector (column of ``weights_``, which maps the centred, possibly expanded input
  to the outputs) positive, so reruns (and other LAPACK builds) give identical outputs.
* Covariances are accumulated in float64 in batches of ``batch_size`` rows relative to a
  reference shift (the mean of the first batch, against cancellation), so large inputs never
  need a float64 copy of the whole data. ``partial_fit`` + ``finish_fit`` expose that path.
* Save format: one ``.npz`` holding the arrays and a JSON string ``__meta__`` with class name,
  format version and parameters. Readable with ``np.load(..., allow_pickle=False)``.
"""
from __future__ import annotations

import functools
import json
import math
import os
from typing import Callable, Iterable, Sequence

import numpy as np
import scipy.linalg

from sfaloc import atomic

FORMAT_VERSION = 1
DEFAULT_RANK_THRESHOLD = 1e-10
DEFAULT_BATCH_SIZE = 8192

_REMEDIES = (
    "Remedies: use more (or more varied) training samples, ask for fewer output dimensions "
    "(output_dim), or add a little noise to the input (e.g. x + 1e-6 * std * N(0, 1)); "
    "constant or duplicated input columns are dropped automatically."
)


# --------------------------------------------------------------------------------------------
# input checking
# --------------------------------------------------------------------------------------------
def _as_chunks(x, what: str = "x") -> list[np.ndarray]:
    """Return ``x`` as a list of 2-D arrays (one per chunk), checking shape and dims."""
    if isinstance(x, np.ndarray):
        chunks = [x]
    elif isinstance(x, (list, tuple)):
        if len(x) == 0:
            raise ValueError(f"{what} is an empty list; pass a (T, D) array or a list of them")
        chunks = [np.asarray(c) for c in x]
    else:
        chunks = [np.asarray(x)]
    dims = set()
    for i, c in enumerate(chunks):
        name = what if len(chunks) == 1 else f"{what}[{i}]"
        if c.ndim != 2:
            raise ValueError(
                f"{name} has shape {c.shape} (ndim {c.ndim}); SFA needs a 2-D array of shape "
                "(T, D): rows are time steps, columns are signals. Reshape it, e.g. "
                "x.reshape(len(x), -1), or pass a list of such arrays as chunks."
            )
        if not (np.issubdtype(c.dtype, np.number) or c.dtype == bool):
            raise ValueError(f"{name} has dtype {c.dtype}; pass numbers (float or integer)")
        dims.add(c.shape[1])
    if len(dims) > 1:
        raise ValueError(f"the chunks of {what} have different numbers of columns {sorted(dims)}")
    return chunks


def _check_finite(b: np.ndarray, what: str) -> None:
    if b.dtype.kind in "fc" and not np.isfinite(b).all():
        raise ValueError(
            f"{what} contains NaN or inf values; remove or interpolate them before SFA "
            "(e.g. np.nan_to_num or dropping those frames)"
        )


def _check_output(y: np.ndarray, x: np.ndarray, what: str = "x") -> np.ndarray:
    """``y`` if finite; else the error for non-finite ``x``, or an overflow error."""
    if not np.isfinite(y).all():
        _check_finite(x, what)
        raise ValueError(f"the outputs overflowed although {what} is finite; {what} has values up to "
                         f"{np.abs(x).max():.3g}, far outside the training data's range: rescale it")
    return y


def quadratic_expansion(x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """All monomials of degree 1 and 2 of the columns of ``x``, in MDP's order.

    For D input columns this gives D + D (D + 1) / 2 columns: first x_0 .. x_{D-1}, then
    x_i x_j for i <= j in row-major upper-triangle order (x_0 x_0, x_0 x_1, ..., x_1 x_1, ...),
    exactly the columns of ``mdp.nodes.QuadraticExpansionNode``. Returns float64 unless ``x``
    is float32 (then float32).
    """
    x = np.asarray(x)
    if x.ndim != 2:
        raise ValueError(f"quadratic_expansion needs a 2-D (T, D) array, got shape {x.shape}")
    dt = np.float32 if x.dtype == np.float32 else np.float64
    x = x.astype(dt, copy=False)
    t, d = x.shape
    if t <= 64:
        # Few rows (e.g. one image on the robot): one gathered product beats d small ones
        # (``take`` gathers faster than fancy indexing for these sizes).
        i, j = _triu_pairs(d)
        pairs = x.take(i, axis=1) * x.take(j, axis=1)
        if out is None:
            return np.concatenate([x, pairs], axis=1)
        out[:, :d] = x
        out[:, d:] = pairs
        return out
    if out is None:
        out = np.empty((t, d + d * (d + 1) // 2), dtype=dt)
    out[:, :d] = x
    k = d
    for i in range(d):
        m = d - i
        np.multiply(x[:, i : i + 1], x[:, i:], out=out[:, k : k + m])
        k += m
    return out


@functools.lru_cache(maxsize=32)
def _triu_pairs(d: int) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (i, j), i <= j, in row-major upper-triangle order (MDP's monomial order)."""
    return np.triu_indices(d)


def expanded_dim(d: int) -> int:
    """Number of columns of :func:`quadratic_expansion` for ``d`` input columns."""
    return d + d * (d + 1) // 2


# --------------------------------------------------------------------------------------------
# save / load helpers
# --------------------------------------------------------------------------------------------
def _save_npz(path, meta: dict, arrays: dict[str, np.ndarray]) -> None:
    meta = dict(meta, format_version=FORMAT_VERSION)
    arrays = dict(arrays)
    arrays["__meta__"] = np.array(json.dumps(meta, sort_keys=True))
    atomic.write_npz(path, **arrays)


def _read_npz(path) -> tuple[dict, dict[str, np.ndarray]]:
    with np.load(os.fspath(path), allow_pickle=False) as f:
        arrays = {k: f[k] for k in f.files}
    if "__meta__" not in arrays:
        raise ValueError(f"{path} is not an sfaloc model file (no __meta__ entry)")
    meta = json.loads(str(arrays.pop("__meta__")))
    v = meta.get("format_version")
    if v != FORMAT_VERSION:
        raise ValueError(
            f"{path} has model format version {v}; this sfaloc reads version {FORMAT_VERSION}. "
            "Retrain the model or use the sfaloc version that wrote it."
        )
    return meta, arrays


def _sub(arrays: dict[str, np.ndarray], prefix: str) -> dict[str, np.ndarray]:
    p = prefix + "/"
    return {k[len(p):]: v for k, v in arrays.items() if k.startswith(p)}


def _prefixed(arrays: dict[str, np.ndarray], prefix: str) -> dict[str, np.ndarray]:
    return {f"{prefix}/{k}": v for k, v in arrays.items()}


def load_model(path):
    """Load any model saved by ``.save(path)`` (LinearSFA, QuadraticSFA, TwoStepSFA,
    HierarchicalSFA), dispatching on the class name stored in the file."""
    meta, arrays = _read_npz(path)
    cls = meta.get("class")
    if cls in _REGISTRY:
        return _REGISTRY[cls]._from_state(meta, arrays)
    if cls == "HierarchicalSFA":
        from sfaloc.sfa.hierarchy import HierarchicalSFA

        return HierarchicalSFA._from_state(meta, arrays)
    raise ValueError(f"{path} holds an unknown model class {cls!r}")


class _Model:
    """Shared save/load and fitted-state checks."""

    def save(self, path) -> None:
        """Write the model to one ``.npz`` file (arrays + JSON metadata, no pickle)."""
        self._check_fitted("save")
        meta, arrays = self._state()
        _save_npz(path, meta, arrays)

    def _check_input(self, x, what: str = "x", finite: bool = True) -> np.ndarray:
        """``x`` as an array after checking it fits the fitted model (shared by the models).

        ``finite=False`` leaves the NaN/inf check to :func:`_check_output` (cheaper: the
        outputs are far fewer than the inputs, and a non-finite input always reaches them).
        """
        self._check_fitted("transform")
        x = np.asarray(x)
        if x.ndim != 2:
            raise ValueError(
                f"{what} has shape {x.shape}; transform needs a 2-D (T, {self.input_dim_}) array"
            )
        if x.shape[1] != self.input_dim_:
            raise ValueError(
                f"{what} has {x.shape[1]} columns but the model was trained on "
                f"{self.input_dim_}; pass data with the training data's columns"
            )
        if finite:
            _check_finite(x, what)
        return x

    def _check_fitted(self, what: str) -> None:
        if not getattr(self, "fitted_", False):
            raise RuntimeError(
                f"{type(self).__name__} is not fitted yet; call .fit(x) before .{what}()"
            )

    def fit_transform(self, x) -> np.ndarray | list[np.ndarray]:
        """``fit(x)`` then ``transform(x)`` (a list in gives a list out)."""
        self.fit(x)
        if isinstance(x, (list, tuple)):
            return [self.transform(c) for c in x]
        return self.transform(x)


# --------------------------------------------------------------------------------------------
# linear SFA
# --------------------------------------------------------------------------------------------
class LinearSFA(_Model):
    """Linear SFA: outputs y = (x - mean_) @ weights_, ordered by ascending Delta.

    Parameters
    ----------
    output_dim : number of slowest outputs kept (None: all usable directions).
    rank_threshold : relative eigenvalue threshold of the whitening step; directions of the
        input covariance with variance <= rank_threshold * (largest variance) are dropped.
    batch_size : rows per batch when accumulating the float64 covariances.

    Fitted attributes: ``mean_`` (D,), ``weights_`` (D, output_dim), ``delta_``, ``eta_``,
    ``input_dim_``, ``n_samples_``, ``n_diff_``, ``rank_`` (usable directions after whitening).
    """

    def __init__(self, output_dim: int | None = None, rank_threshold: float = DEFAULT_RANK_THRESHOLD,
                 batch_size: int = DEFAULT_BATCH_SIZE):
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
        self._n = 0
        self._nd = 0
        self._shift = None
        self._sx = None
        self._sxx = None
        self._sdd = None
        self._acc_dim = None

    def _add_batch(self, b: np.ndarray, with_derivative: np.ndarray | None) -> None:
        """Add rows ``b`` (float64, shifted) to C; ``with_derivative``: rows for Cd."""
        self._sx += b.sum(axis=0)
        self._sxx += b.T @ b
        self._n += b.shape[0]
        if with_derivative is not None and with_derivative.shape[0]:
            self._sdd += with_derivative.T @ with_derivative
            self._nd += with_derivative.shape[0]

    def _accumulate(self, chunks: Sequence[np.ndarray], func: Callable | None = None,
                    what: str = "x") -> None:
        """Stream chunks (optionally mapped row-wise by ``func``) into the accumulators."""
        bs = self.batch_size
        for ci, c in enumerate(chunks):
            name = what if len(chunks) == 1 else f"{what}[{ci}]"
            t = c.shape[0]
            if t < 2:
                raise ValueError(
                    f"{name} has {t} sample(s); SFA needs at least 2 consecutive samples per "
                    "chunk to compute a time derivative. Join short pieces into longer chunks."
                )
            prev = None  # last row of the previous batch (shifted), for the seam inside a chunk
            for s in range(0, t, bs):
                raw = c[s : s + bs]
                _check_finite(raw, name)
                b = func(raw) if func is not None else raw
                b = np.asarray(b, dtype=np.float64)
                if self._shift is None:
                    self._acc_dim = b.shape[1]
                    self._shift = b.mean(axis=0)
                    d = self._acc_dim
                    self._sx = np.zeros(d)
                    self._sxx = np.zeros((d, d))
                    self._sdd = np.zeros((d, d))
                elif b.shape[1] != self._acc_dim:
                    raise ValueError(
                        f"{name} has {b.shape[1]} columns but earlier data had {self._acc_dim}"
                    )
                b = b - self._shift
                if prev is None:
                    deriv = b[1:] - b[:-1]
                else:
                    deriv = np.diff(np.vstack([prev, b]), axis=0)
                self._add_batch(b, deriv)
                prev = b[-1:]

    def partial_fit(self, x) -> "LinearSFA":
        """Add one chunk (a (T, D) array) or a list of chunks to the covariance estimates.

        Call :meth:`finish_fit` afterwards. No derivative is taken across chunk seams.
        """
        chunks = _as_chunks(x)
        d = chunks[0].shape[1]
        if self._acc_dim is not None and d != self._acc_dim:
            raise ValueError(f"x has {d} columns but earlier chunks had {self._acc_dim}")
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
        if self._n == 0:
            raise RuntimeError("no data accumulated; call partial_fit(x) or fit(x) first")
        if self._nd == 0:
            raise ValueError("no time derivative available; every chunk needs >= 2 samples")
        n, d = self._n, self._acc_dim
        self._check_output_dim(d)
        m = self._sx / n
        cov = self._sxx / n - np.outer(m, m)
        dcov = self._sdd / self._nd
        mean = self._shift + m
        self._solve(cov, dcov, mean)
        self.n_samples_ = int(n)
        self.n_diff_ = int(self._nd)
        self.eta_ = n / (2 * np.pi) * np.sqrt(np.clip(self.delta_, 0, None))
        self.input_dim_ = int(d)
        self._reset_accumulators()
        self.fitted_ = True
        return self

    def _solve(self, cov: np.ndarray, dcov: np.ndarray, mean: np.ndarray) -> None:
        cov = (cov + cov.T) / 2
        dcov = (dcov + dcov.T) / 2
        k = self._output_dim
        chol = self._cholesky_factor(cov)
        if chol is not None:
            # Well conditioned: S C S = L L^T (S = diag(C)^-1/2). The whitened derivative
            # covariance L^-1 (S Cd S) L^-T comes from one LAPACK call (dsygst, lower triangle),
            # cheaper than forming the whitening matrix and two products with it.
            lo, sc = chol
            rank = cov.shape[0]
            dw, info = scipy.linalg.lapack.dsygst(dcov * sc[:, None] * sc[None, :], lo, itype=1, lower=1)
            if info != 0:
                raise RuntimeError(f"LAPACK dsygst failed (info={info})")
        else:
            white = self._eigh_whitening(cov, k)
            rank = white.shape[1]
            dw = white.T @ dcov @ white
        k = rank if k is None else k
        # eigh reads the lower triangle only (all that dsygst writes)
        if k < rank:
            delta, v = scipy.linalg.eigh(dw, lower=True, subset_by_index=(0, k - 1), check_finite=False,
                                         overwrite_a=True, driver="evx")
        else:
            delta, v = scipy.linalg.eigh(dw, lower=True, check_finite=False, overwrite_a=True,
                                         driver="evd" if rank > 1 else None)
        self.rank_ = rank
        if chol is not None:  # weights S L^-T v: a triangular solve on the k kept columns
            w = scipy.linalg.blas.dtrsm(1.0, lo, v, lower=1, trans_a=1) * sc[:, None]
        else:
            w = white @ v
        # sign convention: largest-magnitude weight of every output positive
        idx = np.argmax(np.abs(w), axis=0)
        sign = np.sign(w[idx, np.arange(k)])
        sign[sign == 0] = 1
        self.weights_ = w * sign
        self.delta_ = delta
        self.mean_ = mean
        self._bias = None

    def _cholesky_factor(self, cov: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """Fast path for well-conditioned C: ``(L, s)`` with diag(s) C diag(s) = L L^T, s = diag(C)^-1/2.

        Used only when LAPACK's condition estimate shows that no eigenvalue of C is anywhere
        near the rank threshold (margin 10 over the bound below), so the result equals
        the eigen-whitening's up to the (irrelevant) choice of whitening basis; otherwise
        returns None and :meth:`_eigh_whitening` applies the eigenvalue threshold.
        """
        dg = np.diag(cov).copy()
        if not (dg > 0).all():
            return None
        sc = 1.0 / np.sqrt(dg)
        a = cov * sc[:, None] * sc[None, :]
        anorm = np.abs(a).sum(axis=0).max()
        lo, info = scipy.linalg.lapack.dpotrf(a, lower=1, clean=1)
        if info != 0:
            return None
        # dpocon reads the upper triangle in Fortran order; pass L^T (upper) for uplo='U'
        rcond, info = scipy.linalg.lapack.dpocon(lo.T, anorm, uplo="U")
        # lambda_min(C) / lambda_max(C) >= rcond_2(A) min(dg) / max(dg) >= rcond_1(A) min(dg) / max(dg)
        # (symmetric A: ||A||_2 <= ||A||_1); margin 10 covers the estimate of rcond_1
        thr = max(self.rank_threshold, 1e3 * np.finfo(float).eps)
        if info != 0 or not rcond * dg.min() / dg.max() > 10 * thr:
            return None
        return lo, sc

    def _eigh_whitening(self, cov: np.ndarray, k: int | None) -> np.ndarray:
        """Whitening by eigendecomposition, dropping directions with variance
        <= rank_threshold * largest variance; raises if fewer than ``k`` remain."""
        s, u = scipy.linalg.eigh(cov, check_finite=False,
                                 driver="evd" if cov.shape[0] > 1 else None)  # evd fails for 1x1
        smax = s[-1] if s.size else 0.0
        if not smax > 0:
            raise ValueError(
                "the input is constant (zero variance in every direction); SFA needs varying "
                "input. " + _REMEDIES
            )
        keep = s > self.rank_threshold * smax
        rank = int(keep.sum())
        if k is not None and k > rank:
            raise ValueError(
                f"only {rank} of {cov.shape[0]} input directions have usable variance "
                f"(relative threshold {self.rank_threshold:g}; the others are constant, "
                f"duplicated or there are too few samples, {self._n}), but output_dim={k} "
                "outputs were requested. " + _REMEDIES
            )
        return u[:, keep] / np.sqrt(s[keep])

    # -- use -------------------------------------------------------------------------------
    def transform(self, x) -> np.ndarray:
        """Slow features of ``x`` (T, D) -> (T, output_dim), float64."""
        x = self._check_input(x, finite=False)
        return _check_output(self._project(x), x)

    def _project(self, x: np.ndarray) -> np.ndarray:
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
        """(D,) -> (output_dim,): :meth:`_project` of one row, without batching."""
        bias = self.__dict__.get("_bias")
        if bias is None:
            bias = self._bias = self.mean_ @ self.weights_
        return x @ self.weights_ - bias

    # -- persistence -----------------------------------------------------------------------
    def _params(self) -> dict:
        return {"output_dim": self._output_dim, "rank_threshold": self.rank_threshold,
                "batch_size": self.batch_size}

    def _state(self) -> tuple[dict, dict]:
        meta = {"class": type(self).__name__, "params": self._params(),
                "input_dim": self.input_dim_, "n_samples": self.n_samples_,
                "n_diff": self.n_diff_, "rank": self.rank_}
        arrays = {"mean": self.mean_, "weights": self.weights_, "delta": self.delta_,
                  "eta": self.eta_}
        return meta, arrays

    @classmethod
    def _from_state(cls, meta: dict, arrays: dict) -> "LinearSFA":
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
class QuadraticSFA(_Model):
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
        chunks = _as_chunks(x)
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
        if self.noise_std > 0:
            def func(b):
                e = quadratic_expansion(np.asarray(b, dtype=np.float64))
                e += self.noise_std * rng.standard_normal(e.shape)
                return e
        else:
            def func(b):
                return quadratic_expansion(np.asarray(b, dtype=np.float64))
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
            out[s : s + bs] = self.sfa._project(e)
        return _check_output(out, x)

    def _params(self) -> dict:
        p = self.sfa._params()
        p.update(noise_std=self.noise_std, seed=self.seed)
        return p

    def _state(self):
        meta_s, arr_s = self.sfa._state()
        meta = {"class": type(self).__name__, "params": self._params(),
                "input_dim": self.input_dim_, "sfa": meta_s}
        return meta, _prefixed(arr_s, "sfa")

    @classmethod
    def _from_state(cls, meta, arrays):
        m = cls(**meta["params"])
        m.sfa = LinearSFA._from_state(meta["sfa"], _sub(arrays, "sfa"))
        m.input_dim_ = int(meta["input_dim"])
        m.fitted_ = True
        return m

    def __repr__(self) -> str:
        return f"QuadraticSFA(output_dim={self.sfa._output_dim})"


# --------------------------------------------------------------------------------------------
# two-step model (the paper's Fourier model)
# --------------------------------------------------------------------------------------------
class TwoStepSFA(_Model):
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
        chunks = _as_chunks(x)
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

        The same arithmetic as ``transform(x[None])[0]`` (equal to ~1e-12), without the
        batching and per-step checks that cost more than the arithmetic for a single frame:
        the robot's per-frame path (:mod:`sfaloc.localization.localizer`).
        """
        self._check_fitted("transform_one")
        x = np.asarray(x)
        if x.shape != (self.input_dim_,):
            raise ValueError(f"x has shape {x.shape}; transform_one needs one vector of shape "
                             f"({self.input_dim_},) (use transform for a (T, D) array)")
        y = self.step1._project_one(x)
        return _check_output(self.step2.sfa._project_one(quadratic_expansion(y[None])[0]), x)

    def _state(self):
        m1, a1 = self.step1._state()
        m2, a2 = self.step2._state()
        meta = {"class": "TwoStepSFA", "input_dim": self.input_dim_,
                "params": {"linear_dim": self.linear_dim, "output_dim": self.output_dim,
                           "rank_threshold": self.rank_threshold, "batch_size": self.batch_size},
                "step1": m1, "step2": m2}
        return meta, {**_prefixed(a1, "step1"), **_prefixed(a2, "step2")}

    @classmethod
    def _from_state(cls, meta, arrays):
        m = cls(**meta["params"])
        m.step1 = LinearSFA._from_state(meta["step1"], _sub(arrays, "step1"))
        m.step2 = QuadraticSFA._from_state(meta["step2"], _sub(arrays, "step2"))
        m.input_dim_ = int(meta["input_dim"])
        m.fitted_ = True
        return m

    def __repr__(self) -> str:
        return f"TwoStepSFA(linear_dim={self.linear_dim}, output_dim={self.step2.sfa._output_dim})"


_REGISTRY = {"LinearSFA": LinearSFA, "QuadraticSFA": QuadraticSFA, "TwoStepSFA": TwoStepSFA}

__all__ = ["LinearSFA", "QuadraticSFA", "TwoStepSFA", "quadratic_expansion", "expanded_dim",
           "load_model", "FORMAT_VERSION"]
