"""The quadratic expansion of quadratic SFA: all monomials of degree 1 and 2, in MDP's order."""
from __future__ import annotations

import functools

import numpy as np


#: Up to this many rows the expansion is one gathered product, above it d products through a
#: transposed scratch: the faster of the two here for 8-20 columns, each about twice as fast as
#: the row-major loop they replace (100 and 2 511 rows). Either way each monomial is one
#: multiplication, so the bits do not depend on the path.
SMALL_ROWS = 256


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
    if out is None:
        out = np.empty((t, expanded_dim(d)), dtype=dt)
    if t <= SMALL_ROWS:
        # Few rows (one image on the robot, a network's patch sequence of one recording): one
        # gathered product beats d small ones (``take`` gathers faster than fancy indexing here).
        i, j = _triu_pairs(d)
        out[:, :d] = x
        np.multiply(x.take(i, axis=1), x.take(j, axis=1), out=out[:, d:])
        return out
    # Monomial by monomial in a transposed scratch: x_i x_j of every row is then one contiguous
    # run of t products, where a row-major loop writes runs of d - i products per row (a few
    # elements each); one transposing copy puts them in place.
    xt = np.ascontiguousarray(x.T)
    cols = np.empty((out.shape[1], t), dtype=dt)
    cols[:d] = xt
    k = d
    for i in range(d):
        m = d - i
        np.multiply(xt[i], xt[i:], out=cols[k : k + m])
        k += m
    out[...] = cols.T
    return out


@functools.lru_cache(maxsize=32)
def _triu_pairs(d: int) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (i, j), i <= j, in row-major upper-triangle order (MDP's monomial order)."""
    return np.triu_indices(d)


def expanded_dim(d: int) -> int:
    """Number of columns of :func:`quadratic_expansion` for ``d`` input columns."""
    return d + d * (d + 1) // 2


__all__ = ["quadratic_expansion", "expanded_dim"]
