"""The SFA eigenproblem, solved from two matrices: no data, no model.

Given C, the centred covariance of the input x (D, D), and Cd, the uncentred second-moment
matrix of its time derivative (D, D) (:mod:`sfaloc.sfa.moments` computes both),
:func:`solve_sfa` solves the generalized symmetric eigenproblem

    Cd w = Delta C w,    w^T C w = 1,

for the smallest Delta values (ascending). The outputs y = (x - mean) @ W then have unit
variance, are decorrelated, and the mean square of their time derivative is exactly Delta.

Rank deficiency (constant pixels, duplicated columns, more dimensions than samples) is handled
by whitening with a threshold on the *scaled* covariance A = S C S, S = diag(C)^-1/2 (the
correlation matrix): A = U diag(s) U^T, and directions with s <= rank_threshold * max(s) are
dropped, so what is dropped is a direction that is (nearly) a combination of others, never a
signal because its units are small (a column 1e-7 times smaller than the others that carries the
slowest signal is kept, as MDP keeps it). Columns whose variance is at the level of rounding
(<= ``CONSTANT_VARIANCE`` times the largest: constant pixels) are dropped before scaling. If
fewer than ``output_dim`` directions remain a ValueError names the remedies (as MDP does). When
C is well conditioned, a cheaper Cholesky whitening gives the same solution (up to the
irrelevant choice of whitening basis).

Delta values are mean squared derivatives, so never negative; the eigensolver's rounding can make
the smallest of a direction whose derivative is exactly zero -1e-17: it is clipped to 0.

Sign convention: each column of W is unique only up to sign; the entry of largest magnitude of
every column is made positive, so reruns (and other LAPACK builds) give identical outputs.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.linalg

DEFAULT_RANK_THRESHOLD = 1e-10
#: A column whose variance is at most this fraction of the largest column's is constant up to
#: rounding (a std 1e-12 of the largest: far below any signal, far above float64's eps squared).
CONSTANT_VARIANCE = 1e-24

REMEDIES = (
    "Remedies: use more (or more varied) training samples, ask for fewer output dimensions "
    "(output_dim), or add a little noise to the input (e.g. x + 1e-6 * std * N(0, 1)); "
    "constant or duplicated input columns are dropped automatically."
)


class Solution(NamedTuple):
    """The result of :func:`solve_sfa`: ``weights`` (D, k), ``delta`` (k,) ascending, ``rank``
    (the number of input directions kept by the whitening, >= k)."""

    weights: np.ndarray
    delta: np.ndarray
    rank: int


def solve_sfa(cov: np.ndarray, dcov: np.ndarray, output_dim: int | None = None,
              rank_threshold: float = DEFAULT_RANK_THRESHOLD, n_samples: int | None = None,
              ridge: float = 0.0) -> Solution:
    """Solve Cd w = Delta C w for the ``output_dim`` smallest Delta (None: all usable directions).

    ``cov`` is C (D, D), ``dcov`` Cd (D, D), both symmetric up to rounding (they are
    symmetrised here; the inputs are not modified). ``rank_threshold`` is relative to the
    largest eigenvalue of the scaled covariance (module docstring). ``n_samples``, if given, is quoted in the rank error.
    ``ridge`` (>= 0): solve as if white noise of variance ``ridge`` times each column's variance
    had been added to the input, in expectation: C + ridge diag(C) and Cd + 2 ridge diag(C)
    (white noise's derivative has twice its variance). A direction the data barely span then
    has Delta near 2, the noise's, instead of whatever rounding gives it: the regularisation of
    underdetermined fits (:class:`sfaloc.sfa.LinearSFA`). Raises a ValueError naming the
    remedies if C is zero or has fewer than ``output_dim`` usable directions.
    """
    cov = np.asarray(cov, dtype=np.float64)
    dcov = np.asarray(dcov, dtype=np.float64)
    d = cov.shape[0] if cov.ndim == 2 else -1
    if cov.shape != (d, d) or dcov.shape != (d, d) or d < 1:
        raise ValueError(f"cov and dcov must be square matrices of the same shape (D, D), got "
                         f"{cov.shape} and {dcov.shape}")
    if output_dim is not None and not 1 <= output_dim <= d:
        raise ValueError(f"output_dim={output_dim} must be between 1 and the input dimension {d}")
    if not rank_threshold >= 0:
        raise ValueError(f"rank_threshold must be >= 0, got {rank_threshold!r}")
    if not (ridge >= 0 and np.isfinite(ridge)):
        raise ValueError(f"ridge must be a finite number >= 0, got {ridge!r}")
    cov = (cov + cov.T) / 2
    dcov = (dcov + dcov.T) / 2
    k = output_dim
    chol = _cholesky_factor(cov, rank_threshold)
    if chol is not None and ridge > 0:  # full rank: the noise's covariance on the whole space
        noise = ridge * np.diag(cov)
        cov[np.diag_indices(d)] += noise
        dcov[np.diag_indices(d)] += 2 * noise
        chol = _cholesky_factor(cov, rank_threshold)
    if chol is not None:
        # Well conditioned: S C S = L L^T (S = diag(C)^-1/2). The whitened derivative
        # covariance L^-1 (S Cd S) L^-T comes from one LAPACK call (dsygst, lower triangle),
        # cheaper than forming the whitening matrix and two products with it.
        lo, sc = chol
        rank = cov.shape[0]
        dw, info = scipy.linalg.lapack.dsygst((dcov * np.outer(sc, sc)).T, lo, itype=1, lower=1,
                                              overwrite_a=1)  # symmetric: .T is no copy, as above
        if info != 0:
            raise RuntimeError(f"LAPACK dsygst failed (info={info})")
    else:
        # The rank threshold applies to the data's own covariance: the noise of ``ridge`` is added
        # inside the directions it keeps, never bringing back one it dropped.
        white, s_kept = _eigh_whitening(cov, k, rank_threshold, n_samples, ridge)
        rank = white.shape[1]
        dw = white.T @ dcov @ white
        if ridge > 0:  # the noise's derivative, 2 ridge I in scaled units, seen through the whitening
            dw[np.diag_indices(rank)] += 2 * ridge / (s_kept + ridge)
    k = rank if k is None else k
    # both eigensolvers read the lower triangle only (all that dsygst writes)
    if k < rank:
        delta, v = smallest_eigenpairs(dw, k)
    else:
        delta, v = scipy.linalg.eigh(dw, lower=True, check_finite=False, overwrite_a=True,
                                     driver="evd" if rank > 1 else None)
    if chol is not None:  # weights S L^-T v: a triangular solve on the k kept columns
        w = scipy.linalg.blas.dtrsm(1.0, lo, v, lower=1, trans_a=1) * sc[:, None]
    else:
        w = white @ v
    # sign convention: largest-magnitude weight of every output positive
    idx = np.argmax(np.abs(w), axis=0)
    sign = np.sign(w[idx, np.arange(k)])
    sign[sign == 0] = 1
    return Solution(w * sign, np.maximum(delta, 0.0), rank)  # a mean of squares: rounding below 0 clipped


def _cholesky_factor(cov: np.ndarray, rank_threshold: float) -> tuple[np.ndarray, np.ndarray] | None:
    """Fast path for well-conditioned C: ``(L, s)`` with diag(s) C diag(s) = L L^T, s = diag(C)^-1/2.

    Used only when LAPACK's condition estimate shows that no eigenvalue of C is anywhere
    near the rank threshold (margin 10 over the bound below), so the result equals
    the eigen-whitening's up to the (irrelevant) choice of whitening basis; otherwise
    returns None and :func:`_eigh_whitening` applies the eigenvalue threshold.
    """
    dg = np.diag(cov).copy()
    if not (dg > 0).all():
        return None
    sc = 1.0 / np.sqrt(dg)
    a = cov * np.outer(sc, sc)
    anorm = np.abs(a).sum(axis=0).max()
    # a is symmetric, so a.T (Fortran order, what LAPACK reads) is a itself: no copy
    lo, info = scipy.linalg.lapack.dpotrf(a.T, lower=1, clean=1, overwrite_a=1)
    if info != 0:
        return None
    # dpocon reads the upper triangle in Fortran order; pass L^T (upper) for uplo='U'
    rcond, info = scipy.linalg.lapack.dpocon(lo.T, anorm, uplo="U")
    # lambda_min(C) / lambda_max(C) >= rcond_2(A) min(dg) / max(dg) >= rcond_1(A) min(dg) / max(dg)
    # (symmetric A: ||A||_2 <= ||A||_1); margin 10 covers the estimate of rcond_1
    thr = max(rank_threshold, 1e3 * np.finfo(float).eps)
    if info != 0 or not rcond * dg.min() / dg.max() > 10 * thr:
        return None
    return lo, sc


def smallest_eigenpairs(a: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``k`` smallest eigenvalues (k,), ascending, and eigenvectors (n, k) of the symmetric
    ``a`` (n, n), 1 <= k < n; only its lower triangle is read, and it may be overwritten.

    LAPACK's steps of ``dsyevx`` with another middle: Householder reduction to a tridiagonal
    matrix (``dsytrd``, with its blocked workspace), the k eigenpairs of that by MRRR
    (``dstemr``), and the reflectors applied to the k vectors only (``dormqr``, as ``dormtr``
    does for a lower reduction). ``dsyevx`` and ``dsyevr`` (for a subset, ``dsyevr`` also falls
    back to it) find the k eigenvalues by bisection (``dstebz``) and their vectors by inverse
    iteration (``dstein``), which took a third longer than ``dstemr`` for 20 of 450 here; the
    reduction, which costs most, is the same.
    """
    lapack = scipy.linalg.lapack
    n = a.shape[0]
    lwork, info = lapack.dsytrd_lwork(n, lower=1)
    if info != 0:
        raise RuntimeError(f"LAPACK dsytrd_lwork failed (info={info})")
    q, d, e, tau, info = lapack.dsytrd(a, lower=1, lwork=int(lwork), overwrite_a=1)
    if info != 0:
        raise RuntimeError(f"LAPACK dsytrd failed (info={info})")
    e = np.append(e, 0.0)  # dstemr's off-diagonal has n entries, the last one workspace
    work, iwork, info = lapack.dstemr_lwork(d, e, 2, 0.0, 0.0, 1, k)
    if info != 0:
        raise RuntimeError(f"LAPACK dstemr_lwork failed (info={info})")
    m, w, z, info = lapack.dstemr(d, e, 2, 0.0, 0.0, 1, k, lwork=int(work), liwork=int(iwork),
                                  overwrite_d=1)
    if info != 0 or m != k:
        raise RuntimeError(f"LAPACK dstemr failed (info={info}, {m} of {k} eigenpairs)")
    v = np.asfortranarray(z[:, :k])
    # Q = H(1) ... H(n-1) of the lower reduction is the QR-type product stored in q[1:, :n-1]
    # (reflector i: 1 at row i + 1, the rest below it): it acts on rows 1.. of the vectors
    refl = q[1:, : n - 1]
    lw = lapack.dormqr("L", "N", refl, tau, v[1:], lwork=-1)[1][0]
    v[1:], _, info = lapack.dormqr("L", "N", refl, tau, v[1:], lwork=max(int(lw), k))
    if info != 0:
        raise RuntimeError(f"LAPACK dormqr failed (info={info})")
    return w[:k].copy(), v


def _eigh_whitening(cov: np.ndarray, k: int | None, rank_threshold: float,
                    n_samples: int | None, ridge: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Whitening matrix W (D, rank), W^T (C + ridge diag(C)) W = I on the kept directions, and
    their eigenvalues s (rank,) in the scaled covariance: columns of rounding-level variance
    dropped, the rest scaled to unit variance, and the directions of the scaled covariance with
    eigenvalue <= rank_threshold * its largest dropped; raises if fewer than ``k`` remain."""
    dg = np.diag(cov)
    dmax = dg.max() if dg.size else 0.0
    if not dmax > 0:
        raise ValueError(
            "the input is constant (zero variance in every direction); SFA needs varying "
            "input. " + REMEDIES
        )
    live = dg > CONSTANT_VARIANCE * dmax
    sc = 1.0 / np.sqrt(dg[live])
    a = cov[np.ix_(live, live)] * sc[:, None] * sc[None, :]
    s, u = scipy.linalg.eigh(a, check_finite=False,
                             driver="evd" if a.shape[0] > 1 else None)  # evd fails for 1x1
    keep = s > rank_threshold * s[-1]
    rank = int(keep.sum())
    if k is not None and k > rank:
        samples = "" if n_samples is None else f", {n_samples}"
        raise ValueError(
            f"only {rank} of {cov.shape[0]} input directions have usable variance "
            f"(relative threshold {rank_threshold:g}; the others are constant, "
            f"duplicated or there are too few samples{samples}), but output_dim={k} "
            "outputs were requested. " + REMEDIES
        )
    white = np.zeros((cov.shape[0], rank))
    white[live] = u[:, keep] / np.sqrt(s[keep] + ridge) * sc[:, None]
    return white, s[keep]


__all__ = ["solve_sfa", "smallest_eigenpairs", "Solution", "DEFAULT_RANK_THRESHOLD", "CONSTANT_VARIANCE", "REMEDIES"]
