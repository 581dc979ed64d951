"""The quadratic expansion of quadratic SFA: all monomials of degree 1 and 2, in MDP's order."""
from __future__ import annotations

import functools

import numpy as np


def quadratic_expansion(x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """All monomials of degree 1 and 2 of the columns of ``x``, in MDP's order.

    For D input columns this gives D + D (D + 1) / 2 columns: first x_0 .. x_{D-1}, then
    x_i x_j for i <= j in row-major upper-triangle order (x_0 x_0, x_0 x_1, ..., x_1 x_1, ...),
    exactly the columns of ``mdp.nodes.QuadraticExpansionNode``. Returns float64 unless ``x``
    is float32 (then float32). ``out``, if given, is a (T, expanded_dim(D)) array to write into.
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


__all__ = ["quadratic_expansion", "expanded_dim"]
