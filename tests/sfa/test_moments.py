"""The moment accumulator (sfaloc.sfa.moments): batched == all at once == numpy, clear errors."""
from __future__ import annotations

import numpy as np
import pytest

from sfaloc.sfa.moments import BLOCK_ROWS, MomentAccumulator


def _walk(rng, n=500, d=4, offset=0.0):
    return np.cumsum(rng.standard_normal((n, d)), axis=0) + offset


def _reference(x):
    d = np.diff(x, axis=0)
    return np.cov(x, rowvar=False, bias=True), x.mean(axis=0), d.T @ d / len(d)


def test_equals_numpy(rng):
    x = _walk(rng)
    acc = MomentAccumulator()
    acc.update(x)
    m = acc.fix()
    cov, mean, dcov = _reference(x)
    np.testing.assert_allclose(m.cov, cov, rtol=1e-12, atol=1e-12 * np.abs(cov).max())
    np.testing.assert_allclose(m.mean, mean, rtol=1e-13)
    np.testing.assert_allclose(m.dcov, dcov, rtol=1e-12)
    assert (m.n, m.n_diff) == (500, 499)
    cov_, mean_, n_ = m[:3]  # unpacks as (covariance, mean, n) first
    assert n_ == 500 and cov_ is m.cov


@pytest.mark.parametrize("batch", [2, 37, 499])
def test_batches_of_one_sequence_equal_all_at_once(rng, batch):
    x = _walk(rng, offset=50.0)
    whole = MomentAccumulator()
    whole.update(x)
    parts = MomentAccumulator()
    for s in range(0, len(x), batch):
        parts.update(x[s : s + batch], continues=s > 0)
    a, b = whole.fix(), parts.fix()
    assert (a.n, a.n_diff) == (b.n, b.n_diff) == (500, 499)
    for f in ("cov", "mean", "dcov"):
        np.testing.assert_allclose(getattr(b, f), getattr(a, f), rtol=1e-11, atol=1e-11)


def test_no_derivative_across_the_seam_of_two_sequences(rng):
    x = _walk(rng)
    a, b = x[:200], x[200:] + 100.0  # a jump at the seam: it must not count as motion
    acc = MomentAccumulator()
    acc.update(a)
    acc.update(b)
    m = acc.fix()
    d = np.vstack([np.diff(a, axis=0), np.diff(b, axis=0)])
    assert m.n_diff == len(x) - 2
    np.testing.assert_allclose(m.dcov, d.T @ d / len(d), rtol=1e-12)
    np.testing.assert_allclose(m.cov, np.cov(np.vstack([a, b]), rowvar=False, bias=True), rtol=1e-11)


def test_far_from_zero_signals_do_not_cancel(rng):
    """Signals of unit scale sitting at 1e8: the naive sum x x^T / n - m m^T loses every digit
    (1e16 * eps ~ 1); the shifted sums keep the covariance."""
    x = _walk(rng, n=2000, d=3)
    x = (x - x.mean(axis=0)) / x.std(axis=0)
    acc = MomentAccumulator()
    for s in range(0, 2000, 300):
        acc.update(x[s : s + 300] + 1e8, continues=s > 0)
    m = acc.fix()
    cov, _, dcov = _reference(x)
    np.testing.assert_allclose(m.cov, cov, atol=1e-6)
    np.testing.assert_allclose(m.dcov, dcov, rtol=1e-6)


def test_integers_are_accumulated_as_float64(rng):
    u8 = rng.integers(0, 255, (300, 5), dtype=np.uint8)
    a, b = MomentAccumulator(), MomentAccumulator()
    a.update(u8)
    b.update(u8.astype(np.float64))
    for f in ("cov", "mean", "dcov"):
        np.testing.assert_array_equal(getattr(a.fix(), f), getattr(b.fix(), f))
    assert a.fix().cov.dtype == np.float64


def test_fix_does_not_consume(rng):
    x = _walk(rng)
    acc = MomentAccumulator()
    acc.update(x[:300])
    first = acc.fix()
    np.testing.assert_array_equal(acc.fix().cov, first.cov)
    acc.update(x[300:], continues=True)
    np.testing.assert_allclose(acc.fix().cov, _reference(x)[0], rtol=1e-11, atol=1e-11)


def test_wrong_shapes_give_clear_errors(rng):
    acc = MomentAccumulator(dim=3)
    with pytest.raises(ValueError, match=r"x has shape \(10,\); .*2-D \(T, D\)"):
        acc.update(np.zeros(10))
    with pytest.raises(ValueError, match="2-D"):
        acc.update(np.zeros((2, 3, 4)))
    with pytest.raises(ValueError, match="no rows"):
        acc.update(np.zeros((0, 3)))
    with pytest.raises(ValueError, match="frames has 4 columns but earlier data had 3"):
        acc.update(np.zeros((5, 4)), what="frames")
    with pytest.raises(ValueError, match="continues=True but no earlier update"):
        acc.update(np.zeros((5, 3)), continues=True)
    with pytest.raises(ValueError, match="no rows accumulated"):
        acc.fix()
    acc.update(rng.standard_normal((1, 3)))
    with pytest.raises(ValueError, match="no time derivative"):
        acc.fix()
    acc.update(rng.standard_normal((4, 3)))
    with pytest.raises(ValueError, match="7 columns but earlier data had 3"):
        acc.update(np.zeros((5, 7)))
    assert acc.fix().n == 5


@pytest.mark.parametrize("n", [BLOCK_ROWS, BLOCK_ROWS + 1, 2 * BLOCK_ROWS + 3])
def test_a_long_update_is_swept_in_blocks_without_losing_a_derivative(rng, n):
    """update sweeps a batch in blocks of BLOCK_ROWS rows: every derivative across a block's seam
    counts, the next update (continues=True) joins the last block, and the sums fill both triangles."""
    x = _walk(rng, n=n, d=5, offset=3.0)
    acc = MomentAccumulator()
    acc.update(x[: n - 2])
    acc.update(x[n - 2 :], continues=True)
    m = acc.fix()
    cov, mean, dcov = _reference(x)
    assert (m.n, m.n_diff) == (n, n - 1)
    np.testing.assert_allclose(m.cov, cov, rtol=1e-11, atol=1e-12 * np.abs(cov).max())
    np.testing.assert_allclose(m.dcov, dcov, rtol=1e-11)
    assert np.array_equal(m.cov, m.cov.T) and np.array_equal(m.dcov, m.dcov.T)
