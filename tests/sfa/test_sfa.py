"""Known-answer tests of the SFA engine (sfaloc.sfa), each a fact from the SFA literature."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from sfaloc.sfa import LinearSFA, QuadraticSFA, TwoStepSFA, quadratic_expansion
from sfaloc.sfa.expansion import SMALL_ROWS


def _abscorr(a, b):
    return abs(np.corrcoef(a, b)[0, 1])


def _toy(n=4000):
    """Wiskott & Sejnowski (2002): x1 = sin t + cos^2(11 t), x2 = cos 11 t."""
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return t, np.column_stack([np.sin(t) + np.cos(11 * t) ** 2, np.cos(11 * t)])


def _cosines(rng, n=5000, kmax=5):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    s = np.column_stack([np.cos(k * t) for k in range(1, kmax + 1)])
    a = rng.standard_normal((kmax, kmax)) + 3 * np.eye(kmax)  # invertible, well conditioned
    return t, s, s @ a + rng.standard_normal(kmax)


def _smooth(rng, n=1500, d=6):
    """Random-walk-ish smooth multichannel signal plus a little noise."""
    z = np.cumsum(rng.standard_normal((n, d)), axis=0)
    return z @ rng.standard_normal((d, d)) + 0.1 * rng.standard_normal((n, d))


def test_toy_quadratic_recovers_sin_linear_does_not():
    t, x = _toy()
    yq = QuadraticSFA(output_dim=1).fit(x).transform(x)[:, 0]
    yl = LinearSFA(output_dim=1).fit(x).transform(x)[:, 0]
    assert _abscorr(yq, np.sin(t)) > 0.999
    assert _abscorr(yl, np.sin(t)) < 0.95


def test_mixed_cosines_delta_ratios(rng):
    t, s, x = _cosines(rng)
    m = LinearSFA().fit(x)
    ratio = m.delta_ / m.delta_[0]
    np.testing.assert_allclose(ratio, [1, 4, 9, 16, 25], rtol=2e-3)
    y = m.transform(x)
    for k in range(5):
        assert _abscorr(y[:, k], s[:, k]) > 0.9999


def test_delta_equals_eigenvalues_and_constraints(rng):
    x = _smooth(rng)
    m = LinearSFA(output_dim=4).fit(x)
    y = m.transform(x)
    np.testing.assert_allclose(np.mean(np.diff(y, axis=0) ** 2, axis=0), m.delta_, rtol=1e-9)
    np.testing.assert_allclose(y.mean(axis=0), 0, atol=1e-9)
    np.testing.assert_allclose(y.T @ y / len(y), np.eye(4), atol=1e-9)
    assert np.all(np.diff(m.delta_) >= 0)
    np.testing.assert_allclose(m.eta_, len(x) / (2 * np.pi) * np.sqrt(m.delta_))
    # the same eigenvalues as the generalized problem solved directly
    xc = x - x.mean(0)
    d = np.diff(x, axis=0)
    ref = scipy.linalg.eigh(d.T @ d / len(d), xc.T @ xc / len(x), eigvals_only=True)[:4]
    np.testing.assert_allclose(m.delta_, ref, rtol=1e-8)


def test_affine_invariance(rng):
    x = _smooth(rng)
    a = rng.standard_normal((6, 6)) + 2 * np.eye(6)
    b = rng.standard_normal(6) * 100
    y1 = LinearSFA(3).fit(x).transform(x)
    m2 = LinearSFA(3).fit(x @ a + b)
    y2 = m2.transform(x @ a + b)
    for k in range(3):
        assert _abscorr(y1[:, k], y2[:, k]) > 1 - 1e-9
    yq1 = QuadraticSFA(3).fit(x[:, :3]).transform(x[:, :3])
    xa = x[:, :3] @ a[:3, :3] + b[:3]
    yq2 = QuadraticSFA(3).fit(xa).transform(xa)
    for k in range(3):
        assert _abscorr(yq1[:, k], yq2[:, k]) > 1 - 1e-6


def test_time_reversal_invariance(rng):
    x = _smooth(rng)
    m1, m2 = LinearSFA(4).fit(x), LinearSFA(4).fit(x[::-1])
    np.testing.assert_allclose(m1.delta_, m2.delta_, rtol=1e-10)
    y1, y2 = m1.transform(x), m2.transform(x)
    for k in range(4):
        assert _abscorr(y1[:, k], y2[:, k]) > 1 - 1e-9


def test_shuffled_sequence_gives_delta_two(rng):
    """Negative control: without temporal structure every output has Delta ~ 2."""
    _, _, x = _cosines(rng, n=20000)
    m = LinearSFA().fit(x[rng.permutation(len(x))])
    np.testing.assert_allclose(m.delta_, 2.0, atol=0.1)


def test_no_derivative_across_chunk_seam(rng):
    x = _smooth(rng, n=600)
    a, b = x[:250], x[250:]
    m_chunks = LinearSFA().fit([a, b])
    m_concat = LinearSFA().fit(x)
    xc = x - x.mean(0)
    cov = xc.T @ xc / len(x)
    d_in = np.vstack([np.diff(a, axis=0), np.diff(b, axis=0)])
    seam = (b[0] - a[-1])[None]
    for m, d in ((m_chunks, d_in), (m_concat, np.vstack([d_in, seam]))):
        ref = scipy.linalg.eigh(d.T @ d / len(d), cov, eigvals_only=True)
        np.testing.assert_allclose(m.delta_, ref, rtol=1e-8)
    assert m_chunks.n_diff_ == len(x) - 2 and m_concat.n_diff_ == len(x) - 1
    assert not np.allclose(m_chunks.delta_, m_concat.delta_, rtol=1e-6)


def test_batches_and_partial_fit_equal_one_pass(rng):
    x = _smooth(rng, n=1000)
    ref = LinearSFA(3).fit([x[:400], x[400:]])
    small = LinearSFA(3, batch_size=37).fit([x[:400], x[400:]])
    part = LinearSFA(3).partial_fit(x[:400]).partial_fit(x[400:]).finish_fit()
    for m in (small, part):
        np.testing.assert_allclose(m.delta_, ref.delta_, rtol=1e-9)
        np.testing.assert_allclose(m.transform(x), ref.transform(x), atol=1e-7)


def test_sign_convention_and_reruns_identical(rng):
    x = _smooth(rng)
    m1, m2 = LinearSFA(4).fit(x), LinearSFA(4).fit(x.copy())
    np.testing.assert_array_equal(m1.transform(x), m2.transform(x))
    w = m1.weights_
    assert np.all(w[np.argmax(np.abs(w), axis=0), np.arange(4)] > 0)


def test_rank_deficient_input_is_whitened_with_threshold(rng):
    x = _smooth(rng, n=800, d=5)
    xd = np.column_stack([x, x[:, :2], np.full(len(x), 7.0), x[:, 0] - 2 * x[:, 1]])
    m = LinearSFA().fit(xd)
    assert m.rank_ == 5 and m.output_dim == 5
    ref = LinearSFA().fit(x)
    np.testing.assert_allclose(m.delta_, ref.delta_, rtol=1e-6)
    with pytest.raises(ValueError, match="more .*samples.*fewer output.*noise"):
        LinearSFA(output_dim=7).fit(xd)
    # more dimensions than samples
    with pytest.raises(ValueError, match="usable variance"):
        LinearSFA(output_dim=20).fit(rng.standard_normal((10, 30)))
    with pytest.raises(ValueError, match="constant"):
        LinearSFA(1).fit(np.ones((50, 3)))


def test_single_input_column():
    t = np.linspace(0, 2 * np.pi, 1000, endpoint=False)
    m = LinearSFA(1).fit(3 * np.cos(t)[:, None] + 1)
    np.testing.assert_allclose(m.transform(np.cos(t)[:, None] * 3 + 1)[:, 0], np.sqrt(2) * np.cos(t),
                               atol=1e-9)


def test_quadratic_expansion_columns():
    x = np.array([[1.0, 2.0, 3.0]])
    np.testing.assert_array_equal(quadratic_expansion(x), [[1, 2, 3, 1, 2, 3, 4, 6, 9]])


@pytest.mark.parametrize("rows", [1, SMALL_ROWS, SMALL_ROWS + 1, 300])
@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_quadratic_expansion_is_each_product_exactly_in_either_path(rng, rows, dtype):
    # few rows take one gathered product, more go monomial by monomial through a transposed
    # scratch: both must give each x_i x_j as the one multiplication it is, bit for bit, in
    # MDP's order, also from a strided input and into a caller's buffer
    x = rng.standard_normal((rows, 14)).astype(dtype)[:, ::2]  # (rows, 7), not contiguous
    i, j = np.triu_indices(7)
    want = np.concatenate([x, x[:, i] * x[:, j]], axis=1)
    got = quadratic_expansion(x)
    assert got.dtype == dtype and got.shape == (rows, 7 + 28)
    np.testing.assert_array_equal(got, want)
    buf = np.full((rows, 35), np.nan, dtype=dtype)
    assert quadratic_expansion(x, out=buf) is buf
    np.testing.assert_array_equal(buf, want)


def test_two_step_shapes(rng):
    x = _smooth(rng, d=10)
    m = TwoStepSFA(linear_dim=5, output_dim=3).fit(x)
    y = m.transform(x)
    assert y.shape == (len(x), 3) and m.output_dim == 3 and m.delta_.shape == (3,)
    np.testing.assert_allclose(np.mean(np.diff(y, axis=0) ** 2, axis=0), m.delta_, rtol=1e-8)


def test_bad_inputs_give_clear_errors(rng):
    x = _smooth(rng)
    with pytest.raises(RuntimeError, match="not fitted.*fit"):
        LinearSFA(2).transform(x)
    with pytest.raises(RuntimeError, match="not fitted"):
        TwoStepSFA(3, 2).transform(x)
    m = LinearSFA(2).fit(x)
    with pytest.raises(ValueError, match="columns.*trained on 6"):
        m.transform(x[:, :4])
    bad = x.copy()
    bad[3, 2] = np.nan
    with pytest.raises(ValueError, match="NaN or inf"):
        LinearSFA(2).fit(bad)
    bad[3, 2] = np.inf
    with pytest.raises(ValueError, match="NaN or inf"):
        m.transform(bad)
    q = QuadraticSFA(2).fit(x)
    for val in (np.nan, -np.inf):  # the check runs on the outputs: every bad input must reach them
        bad[3, 2] = val
        with pytest.raises(ValueError, match="NaN or inf"):
            q.transform(bad)
    with pytest.raises(ValueError, match="overflowed.*rescale"):
        q.transform(x * 1e200)
    with pytest.raises(ValueError, match="at least 2"):
        LinearSFA(1).fit(x[:1])
    with pytest.raises(ValueError, match="larger than the input dimension"):
        LinearSFA(7).fit(x)
    with pytest.raises(ValueError, match="larger than the expanded"):
        QuadraticSFA(28).fit(x)
    with pytest.raises(ValueError, match="2-D"):
        LinearSFA(1).fit(x[:, 0])
    with pytest.raises(ValueError, match="2-D"):
        m.transform(x[None])
    with pytest.raises(ValueError, match="positive integer"):
        LinearSFA(0)
