"""The SFA eigenproblem on plain matrices (sfaloc.sfa.solver): known answers, no data."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from sfaloc.sfa.solver import DEFAULT_RANK_THRESHOLD, solve_sfa

S2 = np.sqrt(2)


def _check_constraints(cov, dcov, sol):
    """W^T C W = I (unit variance, decorrelated) and W^T Cd W = diag(Delta)."""
    w = sol.weights
    np.testing.assert_allclose(w.T @ cov @ w, np.eye(w.shape[1]), atol=1e-12)
    np.testing.assert_allclose(w.T @ dcov @ w, np.diag(sol.delta), atol=1e-12)


def test_diagonal_matrices_give_ratios_in_ascending_order():
    """Uncoupled signals: Delta_i = Cd_ii / C_ii, weight 1 / sqrt(C_ii) on signal i alone."""
    cov = np.diag([4.0, 1.0, 9.0])
    dcov = np.diag([2.0, 3.0, 0.9])
    sol = solve_sfa(cov, dcov)
    np.testing.assert_allclose(sol.delta, [0.1, 0.5, 3.0], rtol=1e-13)
    np.testing.assert_allclose(sol.weights, [[0, 0.5, 0], [0, 0, 1], [1 / 3, 0, 0]], atol=1e-14)
    assert sol.rank == 3
    _check_constraints(cov, dcov, sol)


def test_two_signals_solved_by_hand():
    """C = diag(1, 4), Cd = [[2, 2], [2, 8]]. Whitening by S = diag(1, 1/2) gives
    S Cd S = [[2, 1], [1, 2]]: eigenvalues 1 and 3, eigenvectors (1, -1)/sqrt2 and (1, 1)/sqrt2,
    so W = S V = [[1, 1], [-1/2, 1/2]] / sqrt2 (largest entry of each column positive)."""
    cov = np.diag([1.0, 4.0])
    dcov = np.array([[2.0, 2.0], [2.0, 8.0]])
    sol = solve_sfa(cov, dcov)
    np.testing.assert_allclose(sol.delta, [1.0, 3.0], rtol=1e-13)
    np.testing.assert_allclose(sol.weights, np.array([[1.0, 1.0], [-0.5, 0.5]]) / S2, atol=1e-14)
    _check_constraints(cov, dcov, sol)
    one = solve_sfa(cov, dcov, output_dim=1)  # only the slowest: the same first column
    np.testing.assert_allclose(one.delta, [1.0], rtol=1e-13)
    np.testing.assert_allclose(one.weights, sol.weights[:, :1], atol=1e-14)


def test_one_by_one():
    sol = solve_sfa(np.array([[4.0]]), np.array([[2.0]]))
    np.testing.assert_allclose(sol.delta, [0.5])
    np.testing.assert_allclose(sol.weights, [[0.5]])


def test_equals_generalized_eigh_on_random_matrices(rng):
    a = rng.standard_normal((6, 6))
    b = rng.standard_normal((6, 6))
    cov, dcov = a @ a.T + 0.5 * np.eye(6), b @ b.T
    sol = solve_sfa(cov, dcov, output_dim=4)
    np.testing.assert_allclose(sol.delta, scipy.linalg.eigh(dcov, cov, eigvals_only=True)[:4], rtol=1e-10)
    _check_constraints(cov, dcov, sol)
    # the sign convention: the entry of largest magnitude of every column is positive
    w = sol.weights
    assert np.all(w[np.argmax(np.abs(w), axis=0), np.arange(4)] > 0)


def test_rank_deficient_covariance_is_whitened_with_threshold():
    """A signal with zero variance is dropped; the others are solved as if it were absent."""
    cov = np.diag([1.0, 0.0, 4.0])
    dcov = np.diag([3.0, 5.0, 4.0])
    sol = solve_sfa(cov, dcov)
    assert sol.rank == 2 and sol.weights.shape == (3, 2)
    np.testing.assert_allclose(sol.delta, [1.0, 3.0], rtol=1e-13)
    np.testing.assert_allclose(sol.weights, [[0, 1], [0, 0], [0.5, 0]], atol=1e-14)
    with pytest.raises(ValueError, match=r"only 2 of 3 .*usable variance.*too few samples, 17.*"
                                         r"output_dim=3.*more .*samples.*fewer output.*noise"):
        solve_sfa(cov, dcov, output_dim=3, n_samples=17)


def test_rank_threshold_drops_combinations_not_small_units():
    """The threshold is applied to the scaled covariance: a column of small units is kept, a
    direction that is nearly a combination of others is dropped, and scaling changes nothing."""
    from sfaloc.sfa.solver import CONSTANT_VARIANCE

    assert DEFAULT_RANK_THRESHOLD > 1e-12
    # a small-unit column (std 1e-6 of the other) next to a duplicated pair (forces the eigen path)
    cov = np.diag([1.0, 1.0, 1e-12])
    cov[0, 1] = cov[1, 0] = 1.0
    dcov = np.diag([1.0, 1.0, 1e-12 * 0.01])  # the small column is the slowest signal
    sol = solve_sfa(cov, dcov)
    assert sol.rank == 2  # the duplicate dropped, the small column kept
    np.testing.assert_allclose(sol.delta[0], 0.01, rtol=1e-9)
    assert abs(sol.weights[2, 0]) > 1e5 and np.allclose(sol.weights[:2, 0], 0, atol=1e-6)
    # a nearly collinear pair: correlation eigenvalue 5e-13 relative, dropped at 1e-10, kept at 1e-14
    near = np.array([[1.0, 1.0], [1.0, 1.0 + 1e-12]])
    assert solve_sfa(near, np.eye(2)).rank == 1
    assert solve_sfa(near, np.eye(2), rank_threshold=1e-14).rank == 2
    # scale-free: the same answers for C and D multiplied by 1e6, or for one column in other units
    assert solve_sfa(near * 1e6, np.eye(2) * 1e6).rank == 1
    np.testing.assert_allclose(solve_sfa(cov * 1e6, dcov * 1e6).delta, sol.delta, rtol=1e-9)
    # a column at the level of rounding (a constant pixel) is dropped before scaling
    assert solve_sfa(np.diag([1.0, CONSTANT_VARIANCE / 2]), np.diag([1.0, 1.0])).rank == 1


def test_delta_is_never_negative():
    """Directions whose derivative is exactly zero (constant within every chunk) give Delta 0, not
    a rounding error below it."""
    from sfaloc.sfa import LinearSFA

    rng = np.random.default_rng(4)  # a seed where the unclipped solver gives -5e-16 (measured)
    mix, _ = np.linalg.qr(rng.standard_normal((4, 4)))  # mixed, so no derivative entry is exactly 0
    chunks = []
    for level in rng.standard_normal(30):  # 30 chunks: two signals constant within each chunk
        c = np.empty((20, 4))
        c[:, :2] = level * np.array([1.0, -2.0]) + rng.standard_normal(2)
        c[:, 2:] = rng.standard_normal((20, 2))
        chunks.append(c @ mix)
    m = LinearSFA().fit(chunks)
    assert m.delta_.min() >= 0.0
    np.testing.assert_allclose(m.delta_[:2], 0.0, atol=1e-12)


def test_constant_input_is_refused():
    with pytest.raises(ValueError, match="constant.*Remedies"):
        solve_sfa(np.zeros((3, 3)), np.zeros((3, 3)))


def test_inputs_are_not_modified_and_bad_shapes_refused(rng):
    a = rng.standard_normal((4, 4))
    cov, dcov = a @ a.T + np.eye(4), np.eye(4)
    before = cov.copy(), dcov.copy()
    solve_sfa(cov, dcov)
    np.testing.assert_array_equal(cov, before[0])
    np.testing.assert_array_equal(dcov, before[1])
    with pytest.raises(ValueError, match="square matrices of the same shape"):
        solve_sfa(cov, dcov[:3, :3])
    with pytest.raises(ValueError, match="square"):
        solve_sfa(cov[0], dcov[0])
    with pytest.raises(ValueError, match="between 1 and the input dimension 4"):
        solve_sfa(cov, dcov, output_dim=5)
    with pytest.raises(ValueError, match="rank_threshold"):
        solve_sfa(cov, dcov, rank_threshold=-1)


def test_cholesky_fast_path_equals_eigen_whitening(rng):
    """Well-conditioned C takes the Cholesky path; it must give the eigen-whitening's answer."""
    from sfaloc.sfa.solver import _cholesky_factor, _eigh_whitening

    a = rng.standard_normal((5, 5))
    b = rng.standard_normal((5, 5))
    cov, dcov = a @ a.T + np.eye(5), b @ b.T
    assert _cholesky_factor(cov, DEFAULT_RANK_THRESHOLD) is not None  # the fast path is taken
    sol = solve_sfa(cov, dcov)
    white, _ = _eigh_whitening(cov, None, DEFAULT_RANK_THRESHOLD, None)
    delta, v = np.linalg.eigh(white.T @ dcov @ white)
    w = white @ v
    np.testing.assert_allclose(sol.delta, delta, rtol=1e-10)
    np.testing.assert_allclose(np.abs(sol.weights), np.abs(w), atol=1e-10)


def test_fewer_samples_than_dimensions_warns_and_says_how_it_is_regularised():
    import warnings

    from sfaloc.sfa import LinearSFA, QuadraticSFA, UnderdeterminedWarning

    rng = np.random.default_rng(5)
    with pytest.warns(UnderdeterminedWarning, match=r"20 samples of 30 input dimensions.*rank <= 19.*whitens over "
                                                    r"the 19 directions.*scaled covariance"):
        m = LinearSFA(output_dim=3).fit(rng.standard_normal((20, 30)))
    assert m.rank_ == 19
    with pytest.warns(UnderdeterminedWarning, match="40 samples of 65 input dimensions"):  # 10 inputs: 65 monomials
        QuadraticSFA(output_dim=2).fit(rng.standard_normal((40, 10)))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # enough samples: no warning
        LinearSFA(output_dim=3).fit(rng.standard_normal((200, 30)))


def _smooth_underdetermined(rng, n, d=60):
    """n samples of d smooth features of a slow loop (a spectrum that decays: ill-conditioned)."""
    tt = np.linspace(0, 2 * np.pi, n)
    lat = np.stack([np.cos(tt), np.sin(2 * tt), rng.standard_normal(n)], 1)
    mix = np.random.default_rng(7).standard_normal((3, d))
    freqs = np.random.default_rng(8).uniform(1, 20, d)
    return np.abs(lat @ mix + 0.3 * np.sin(np.outer(tt, freqs)) + 1e-4 * rng.standard_normal((n, d)) + 3)


def test_the_ridge_makes_an_underdetermined_fit_stable(rng):
    """60 samples of 60 dimensions: a 1e-12 relative perturbation of the input moves the outputs on
    new data by far less with the ridge ("auto") than without (ridge=0), the case that moved an
    answer by metres (docs/conditioning-quick-interleaved.md)."""
    import warnings

    from sfaloc.sfa import LinearSFA

    x, new = _smooth_underdetermined(rng, 60), _smooth_underdetermined(rng, 200)
    xp = x * (1 + 1e-12 * rng.standard_normal(x.shape))
    moved = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for ridge in (0.0, "auto"):
            a = LinearSFA(4, ridge=ridge).fit(x)
            b = LinearSFA(4, ridge=ridge).fit(xp)
            ya, yb = a.transform(new), b.transform(new)
            moved[ridge] = np.abs(ya - yb).max() / np.abs(ya).max()
    assert a.ridge_ > 0
    assert moved["auto"] < 1e-9 and moved[0.0] > 20 * moved["auto"], moved


def test_the_ridge_leaves_determined_fits_alone_and_keeps_the_output_contract(rng):
    import warnings

    from sfaloc.sfa import LinearSFA

    x = _smooth_underdetermined(rng, 400)
    auto, none = LinearSFA(4).fit(x), LinearSFA(4, ridge=0).fit(x)
    assert auto.ridge_ == 0 and np.array_equal(auto.weights_, none.weights_)
    small = _smooth_underdetermined(rng, 50)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = LinearSFA(4).fit(small)
    y = m.transform(small)
    assert m.ridge_ > 0
    np.testing.assert_allclose(y.var(axis=0), 1.0, rtol=1e-9)  # unit variance on the training data
    np.testing.assert_allclose(np.mean(np.diff(y, axis=0) ** 2, axis=0), m.delta_, rtol=1e-9)
    assert np.all(np.diff(m.delta_) >= 0)
    with pytest.raises(ValueError, match="ridge"):
        LinearSFA(4, ridge=-1.0)


@pytest.mark.parametrize("spectrum", ["distinct", "clustered"])
def test_smallest_eigenpairs_equal_eigh(rng, spectrum):
    """The k smallest eigenpairs by tridiagonal reduction + MRRR: the eigenvalues of scipy's eigh,
    ascending; orthonormal vectors with A v = v w, also where eigenvalues coincide (clustered:
    three equal ones among the wanted, where only the subspace is defined)."""
    from sfaloc.sfa.solver import smallest_eigenpairs

    n, k = 40, 7
    q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    w = np.sort(rng.uniform(0.01, 5.0, n))
    if spectrum == "clustered":
        w[2:5] = w[2]
    a = (q * w) @ q.T
    a = (a + a.T) / 2
    ref = scipy.linalg.eigh(a, subset_by_index=(0, k - 1), eigvals_only=True)
    delta, v = smallest_eigenpairs(np.tril(a) + np.triu(np.full((n, n), np.nan), 1), k)  # reads the lower triangle only
    np.testing.assert_allclose(delta, ref, rtol=1e-10, atol=1e-12)
    assert np.all(np.diff(delta) >= 0) and v.shape == (n, k)
    np.testing.assert_allclose(v.T @ v, np.eye(k), atol=1e-10)
    np.testing.assert_allclose(a @ v, v * delta, atol=1e-10)
