"""The moments SFA needs, accumulated batch by batch (in the spirit of MDP's ``CovarianceMatrix``).

For rows x_t (time) of D signals, :class:`MomentAccumulator` sums x_t, x_t x_t^T and
d_t d_t^T of the discrete time derivative d_t = x_{t+1} - x_t, so that data of any length can
be fed in pieces. :meth:`MomentAccumulator.fix` turns the sums into

* ``cov``: the centred covariance of x, normalised by the number of rows n (ddof=0);
* ``mean``: the mean of x;
* ``dcov``: the *uncentred* second-moment matrix of the derivative, normalised by the number of
  derivative rows (n - 1 for one sequence).

Sums are taken in float64 relative to a reference shift (the mean of the first batch), which
keeps x x^T from cancelling against the mean when the signals sit far from zero. The
derivative is computed from the shifted rows (the shift cancels in it, up to rounding).

Speed: a batch is swept in blocks of ``BLOCK_ROWS`` rows. Each block is shifted and
differenced into two small buffers, reused for every block and update (no fresh copy of the batch, whose
pages the system would first have to fault in; the block stays in cache for the product), and
its two Gram matrices are added by BLAS ``syrk`` into the lower triangles of the sums (half the
products of a general matrix product; the upper triangles are filled once, in :meth:`fix`).

Sequences: an update starts a new sequence (no derivative from the previous update's last row)
unless ``continues=True``, which joins it to the previous update, as when one long sequence
is fed in batches. So there is never a derivative across the seam between two sequences.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.linalg.blas import dsyrk

#: Rows per block of a batch's sweep (module docstring): two (BLOCK_ROWS, D) float64 buffers, a
#: few hundred kB to a few MB, so the block just written is still in cache when ``syrk`` reads it.
BLOCK_ROWS = 256


class Moments(NamedTuple):
    """The result of :meth:`MomentAccumulator.fix`: ``cov`` (D, D), ``mean`` (D,), ``n`` (rows),
    ``dcov`` (D, D), ``n_diff`` (derivative rows)."""

    cov: np.ndarray
    mean: np.ndarray
    n: int
    dcov: np.ndarray
    n_diff: int


class MomentAccumulator:
    """Sums of x, x x^T and of the derivative's d d^T, fed by :meth:`update`, read by :meth:`fix`.

    ``dim`` is the number of columns D (None: taken from the first update). Every update
    converts its rows to float64 (one copy of that batch, never of the whole data), so feed
    large data in batches. It does not check for NaN or inf: the caller does, on its raw input.
    """

    def __init__(self, dim: int | None = None):
        self.dim = None if dim is None else int(dim)
        self.n = 0  # rows accumulated
        self.n_diff = 0  # derivative rows accumulated
        self._shift = None
        self._last = None  # last shifted row of the previous update, for continues=True
        self._work = None  # the two block buffers of update (module docstring), reused

    def update(self, x, continues: bool = False, what: str = "x") -> None:
        """Add the rows of ``x`` (T, D), consecutive in time.

        ``continues=True``: ``x`` continues the sequence of the previous update, so the
        derivative from that update's last row to ``x[0]`` is added too. ``what`` names ``x``
        in error messages.
        """
        b = np.asarray(x, dtype=np.float64)
        if b.ndim != 2:
            raise ValueError(f"{what} has shape {b.shape}; the moments need a 2-D (T, D) array "
                             "(rows are time steps, columns are signals)")
        if b.shape[0] == 0:
            raise ValueError(f"{what} has no rows; pass at least one time step")
        if self.dim is not None and b.shape[1] != self.dim:
            raise ValueError(f"{what} has {b.shape[1]} columns but earlier data had {self.dim}")
        if continues and self._last is None:
            raise ValueError("continues=True but no earlier update to continue; start with "
                             "continues=False")
        if self._shift is None:
            d = self.dim = b.shape[1]
            self._shift = b.mean(axis=0)
            self._sx = np.zeros(d)
            # Fortran order: syrk adds into them in place (lower triangles only, module docstring;
            # the strict upper triangles stay zero, which _symmetric relies on)
            self._sxx = np.zeros((d, d), order="F")
            self._sdd = np.zeros((d, d), order="F")
        t = b.shape[0]
        rows = min(t, BLOCK_ROWS)
        if self._work is None or self._work[0].shape[0] < rows:  # kept for the next updates
            self._work = np.empty((rows, self.dim)), np.empty((rows, self.dim))
        # the block, shifted, and its derivative rows (the seam to the row before it first)
        cen, der = self._work
        prev = self._last if continues else None  # shifted row before the block (None: a new sequence)
        for s in range(0, t, rows):
            m = min(rows, t - s)
            c = cen[:m]
            np.subtract(b[s : s + m], self._shift, out=c)
            self._sx += c.sum(axis=0)
            _add_gram(self._sxx, c)
            k = m - 1  # derivative rows inside the block, plus one across its seam if there is a prev
            if prev is not None:
                np.subtract(c[:1], prev, out=der[:1])
                np.subtract(c[1:], c[:-1], out=der[1:m])
                k = m
            else:
                np.subtract(c[1:], c[:-1], out=der[: m - 1])
            if k:
                _add_gram(self._sdd, der[:k])
                self.n_diff += k
            prev = c[m - 1 : m].copy()  # the buffer is overwritten by the next block
        self.n += t
        self._last = prev

    def fix(self) -> Moments:
        """The moments of everything accumulated so far (the accumulator stays usable)."""
        if self.n == 0:
            raise ValueError("no rows accumulated; call update(x) first")
        if self.n_diff == 0:
            raise ValueError("no time derivative accumulated; a sequence needs at least 2 rows")
        n = self.n
        m = self._sx / n
        cov = _symmetric(self._sxx)
        cov /= n
        cov -= np.outer(m, m)
        dcov = _symmetric(self._sdd)
        dcov /= self.n_diff
        mean = self._shift + m
        return Moments(cov, mean, n, dcov, self.n_diff)

    def __repr__(self) -> str:
        return f"MomentAccumulator(dim={self.dim}, n={self.n}, n_diff={self.n_diff})"


def _add_gram(acc: np.ndarray, x: np.ndarray) -> None:
    """acc += x^T x on the lower triangle of ``acc`` (D, D), Fortran order, in place; x (T, D).

    ``x.T`` of a C-ordered x is a Fortran-ordered (D, T) matrix A, and syrk's A A^T is x^T x, so
    BLAS reads x where it lies."""
    out = dsyrk(1.0, x.T, beta=1.0, c=acc, lower=1, overwrite_c=1)
    if out is not acc:  # pragma: no cover - f2py copies only an array of the wrong layout
        acc[...] = out


def _symmetric(lower: np.ndarray) -> np.ndarray:
    """A new (D, D) symmetric matrix from the sums :func:`_add_gram` fills: their lower
    triangle, whose strict upper triangle stays zero (never written)."""
    out = np.add(lower, lower.T, order="C")  # exact: off the diagonal x + 0, on it 2x
    out[np.diag_indices(out.shape[0])] *= 0.5  # and halved back, exactly (powers of two)
    return out


__all__ = ["MomentAccumulator", "Moments", "BLOCK_ROWS"]
