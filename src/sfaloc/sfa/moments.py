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

Sequences: an update starts a new sequence (no derivative from the previous update's last row)
unless ``continues=True``, which joins it to the previous update, as when one long sequence
is fed in batches. So there is never a derivative across the seam between two sequences.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np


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
            self._sxx = np.zeros((d, d))
            self._sdd = np.zeros((d, d))
        b = b - self._shift
        if continues:
            deriv = np.diff(np.vstack([self._last, b]), axis=0)
        else:
            deriv = b[1:] - b[:-1]
        self._sx += b.sum(axis=0)
        self._sxx += b.T @ b
        self.n += b.shape[0]
        if deriv.shape[0]:
            self._sdd += deriv.T @ deriv
            self.n_diff += deriv.shape[0]
        self._last = b[-1:]

    def fix(self) -> Moments:
        """The moments of everything accumulated so far (the accumulator stays usable)."""
        if self.n == 0:
            raise ValueError("no rows accumulated; call update(x) first")
        if self.n_diff == 0:
            raise ValueError("no time derivative accumulated; a sequence needs at least 2 rows")
        n = self.n
        m = self._sx / n
        cov = self._sxx / n - np.outer(m, m)
        dcov = self._sdd / self.n_diff
        mean = self._shift + m
        return Moments(cov, mean, n, dcov, self.n_diff)

    def __repr__(self) -> str:
        return f"MomentAccumulator(dim={self.dim}, n={self.n}, n_diff={self.n_diff})"


__all__ = ["MomentAccumulator", "Moments"]
