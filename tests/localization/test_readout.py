"""Known-answer tests of the readouts (SFA outputs -> positions) and the two safety measures."""
from __future__ import annotations

import numpy as np
import pytest

from sfaloc.localization.baselines import NearestNeighbourLocalizer
from sfaloc.localization.readout import (
    READOUTS,
    CodebookReadout,
    KNNReadout,
    LinearReadout,
    QuadraticReadout,
    RBFReadout,
    Readout,
    bound_to_area,
    make_readout,
    novelty,
)
from sfaloc.localization.regression import fit_regression, localization_errors


def rounded_square(u: np.ndarray, half: float = 6.0, r: float = 1.5) -> np.ndarray:
    """(len(u), 2) points, metres, on a square of half-side ``half`` with corners of radius
    ``r``, at the fractions ``u`` in [0, 1) of its length (arc-length parametrisation)."""
    a = half - r
    seg, arc = 2 * a, np.pi * r / 2
    s = np.mod(u, 1.0) * 4 * (seg + arc)
    q = np.floor(s / (seg + arc))
    rem = s - q * (seg + arc)
    th = (rem - seg) / r
    edge = rem < seg
    px = np.where(edge, half, a + r * np.cos(th))
    py = np.where(edge, -a + rem, a + r * np.sin(th))
    c, sn = np.cos(q * np.pi / 2), np.sin(q * np.pi / 2)  # edge q is edge 0 turned by q quarter turns
    return np.c_[c * px - sn * py, sn * px + c * py]


def loop_data(rng, n: int, noise: float = 0.01):
    """SFA-like outputs of a closed loop: (cos t, sin t, cos 2t, sin 2t) + noise, and positions
    on the rounded square at phase t. The positions are not linear in the outputs (the square's
    coordinates have higher harmonics), so a linear readout has an error of decimetres."""
    t = rng.uniform(0, 2 * np.pi, n)
    out = np.c_[np.cos(t), np.sin(t), np.cos(2 * t), np.sin(2 * t)] + rng.normal(0, noise, (n, 4))
    return out, rounded_square(t / (2 * np.pi))


def test_rounded_square_is_a_closed_loop_of_the_right_size():
    u = np.linspace(0, 1, 2001)
    p = rounded_square(u)
    steps = np.hypot(*np.diff(p, axis=0).T)
    np.testing.assert_allclose(steps, steps[0], rtol=1e-4)  # arc length: equal steps (chords on the corners), no jump
    np.testing.assert_allclose(p[0], p[-1], atol=1e-12)
    assert np.abs(p).max() == pytest.approx(6.0)


# --------------------------------------------------------------------------- linear


def test_linear_recovers_affine_map_and_equals_fit_regression(rng):
    x = rng.normal(size=(200, 8))
    w, b = rng.normal(size=(8, 2)), np.array([7.5, -3.0])
    m = LinearReadout().fit(x, x @ w + b)
    xt = rng.normal(size=(50, 8))
    np.testing.assert_allclose(m.predict(xt), xt @ w + b, atol=1e-10)
    y = rng.normal(size=(200, 2))  # not linear: a genuine least-squares problem
    np.testing.assert_array_equal(LinearReadout().fit(x, y).predict(xt), fit_regression(x, y).predict(xt))
    assert m.nbytes == (8 * 2 + 2) * 8


# --------------------------------------------------------------------------- quadratic


def _quadratic_map(x):
    return np.c_[0.5 + x[:, 0] ** 2 / 6 - 0.05 * x[:, 0] * x[:, 1] + 0.7 * x[:, 2],
                 -0.2 + x[:, 1] ** 2 / 12 + x[:, 1] * x[:, 2]]


def test_quadratic_recovers_quadratic_map_linear_cannot(rng):
    scale = np.array([6.0, 6.0, 1.0])  # positions up to ~8 m
    x = rng.uniform(-1, 1, (300, 3)) * scale + [0.0, 2.0, -1.0]
    xt = rng.uniform(-1, 1, (100, 3)) * scale + [0.0, 2.0, -1.0]
    y, yt = _quadratic_map(x), _quadratic_map(xt)
    exact = QuadraticReadout(alpha=0.0).fit(x, y)
    assert np.abs(exact.predict(xt) - yt).max() < 1e-6
    # the default ridge (1e-6, relative) biases by about that relative amount: microns here
    default = QuadraticReadout().fit(x, y)
    assert np.abs(default.predict(xt) - yt).max() < 1e-5 * np.abs(y).max()
    linear_err = localization_errors(LinearReadout().fit(x, y).predict(xt), yt).mean()
    print(f"quadratic map: linear readout mean error {linear_err:.3f} m")
    assert linear_err > 0.5
    assert default.coef_.shape == (3 + 6, 2)
    assert default.nbytes == (3 + 3 + 9 * 2 + 2) * 8


def test_quadratic_ridge_keeps_underdetermined_fit_finite(rng):
    # 8 outputs give 44 monomials: 30 images cannot determine them; the ridge keeps it sane
    x, y = rng.normal(size=(30, 8)), rng.normal(size=(30, 2))
    p = QuadraticReadout().fit(x, y).predict(rng.normal(size=(20, 8)))
    assert p.shape == (20, 2) and np.all(np.isfinite(p))


# --------------------------------------------------------------------------- RBF


def test_rbf_beats_linear_on_a_closed_loop(rng):
    out, xy = loop_data(rng, 1000)
    out_t, xy_t = loop_data(rng, 500)  # held-out points of the same loop
    lin = localization_errors(LinearReadout().fit(out, xy).predict(out_t), xy_t).mean()
    rbf_model = RBFReadout().fit(out, xy)
    rbf = localization_errors(rbf_model.predict(out_t), xy_t).mean()
    print(f"rounded-square loop, 1000 train / 500 test: linear {lin:.3f} m, RBF {rbf:.3f} m "
          f"(width {rbf_model.width_:.3f} std, {len(rbf_model.centres_)} centres)")
    assert lin > 0.4  # the linear readout cannot unfold the loop's higher harmonics
    assert rbf < 0.2
    assert rbf < lin / 4


def test_rbf_is_deterministic_for_a_seed(rng):
    out, xy = loop_data(rng, 600)
    out_t, _ = loop_data(rng, 50)
    a = RBFReadout(n_centres=60, seed=3).fit(out, xy)
    b = RBFReadout(n_centres=60, seed=3).fit(out, xy)
    np.testing.assert_array_equal(a.centres_, b.centres_)
    np.testing.assert_array_equal(a.predict(out_t), b.predict(out_t))
    c = RBFReadout(n_centres=60, seed=4).fit(out, xy)
    assert not np.array_equal(a.centres_, c.centres_)


def test_rbf_default_width_is_median_nearest_centre_distance(rng):
    out, xy = loop_data(rng, 400)
    m = RBFReadout(n_centres=40).fit(out, xy)
    c = m.centres_
    d = np.linalg.norm(c[:, None] - c[None], axis=2)
    np.fill_diagonal(d, np.inf)
    assert m.width_ == pytest.approx(np.median(d.min(axis=1)), rel=1e-9)
    assert RBFReadout(n_centres=40, width=0.7).fit(out, xy).width_ == 0.7


def test_rbf_size_does_not_grow_with_training_set(rng):
    sizes = []
    for n in (500, 2000):
        out, xy = loop_data(rng, n)
        m = RBFReadout(n_centres=50).fit(out, xy)
        assert m.centres_.shape == (50, 4)
        sizes.append(m.nbytes)
    assert sizes[0] == sizes[1]
    # centres (50, 4) + weights (50 + 4, 2) + intercept (2,) + mean, std (4,) each
    assert sizes[0] == (50 * 4 + 54 * 2 + 2 + 8) * 8
    assert not RBFReadout.stores_training


def test_rbf_with_fewer_points_than_centres_uses_them_all(rng):
    out, xy = loop_data(rng, 30)
    m = RBFReadout(n_centres=200).fit(out, xy)
    assert m.centres_.shape == (30, 4)
    np.testing.assert_allclose(m.centres_, (out - out.mean(0)) / out.std(0))
    p = m.predict(loop_data(rng, 10)[0])
    assert p.shape == (10, 2) and np.all(np.isfinite(p))
    one = RBFReadout().fit(out[:1], xy[:1])  # a single image: one centre, width 1, predicts it
    np.testing.assert_allclose(one.predict(out[:1]), xy[:1], atol=1e-9)


# --------------------------------------------------------------------------- codebook


def test_codebook_prototype_positions_are_cluster_means_and_predictions_interpolate():
    # two well-separated clusters of outputs, each at one place: prototypes = the clusters
    out = np.array([[0.0, 0.0], [0.0, 0.2], [10.0, 10.0], [10.0, 10.2]])
    xy = np.array([[1.0, 1.0], [1.0, 3.0], [-4.0, 5.0], [-6.0, 5.0]])
    m = CodebookReadout(n_centres=2, k=1).fit(out, xy)
    got = sorted(map(tuple, m.positions_))
    assert got == [(-5.0, 5.0), (1.0, 2.0)]
    np.testing.assert_allclose(m.predict(np.array([[0.1, 0.1], [9.0, 9.0]])), [[1.0, 2.0], [-5.0, 5.0]])
    # k = 2: inverse-distance weights; halfway between the prototypes -> the mean of their places
    m2 = CodebookReadout(n_centres=2, k=2).fit(out, xy)
    mid = (m2.centres_.mean(0) * m2.std_ + m2.mean_)[None]
    np.testing.assert_allclose(m2.predict(mid), [[-2.0, 3.5]], atol=1e-9)
    # an output on a prototype takes that prototype's place alone
    on = m2.centres_[:1] * m2.std_ + m2.mean_
    np.testing.assert_allclose(m2.predict(on), m2.positions_[:1], atol=1e-6)


def test_codebook_beats_linear_on_a_closed_loop_and_stays_in_the_hull(rng):
    out, xy = loop_data(rng, 1000)
    out_t, xy_t = loop_data(rng, 500)
    cb = localization_errors(CodebookReadout(n_centres=100).fit(out, xy).predict(out_t), xy_t).mean()
    lin = localization_errors(LinearReadout().fit(out, xy).predict(out_t), xy_t).mean()
    print(f"rounded-square loop: linear {lin:.3f} m, codebook (100 prototypes) {cb:.3f} m")
    assert cb < 0.2 and cb < lin / 4
    # outputs far outside anything trained on: answers stay among the training places
    wild = rng.normal(0, 1000, (200, 4))
    p = CodebookReadout(n_centres=100).fit(out, xy).predict(wild)
    assert np.abs(p).max() <= np.abs(xy).max() + 1e-9
    q = LinearReadout().fit(out, xy).predict(wild)
    assert np.abs(q).max() > 100  # what the paper's readout does with them


def test_codebook_size_fixed_and_deterministic(rng):
    sizes = []
    for n in (500, 2000):
        out, xy = loop_data(rng, n)
        m = CodebookReadout(n_centres=50).fit(out, xy)
        assert m.centres_.shape == (50, 4) and m.positions_.shape == (50, 2)
        sizes.append(m.nbytes)
    assert sizes[0] == sizes[1] == (50 * 4 + 50 * 2 + 4 + 4) * 8
    assert not CodebookReadout.stores_training
    out, xy = loop_data(rng, 300)
    a, b = CodebookReadout(40, seed=1).fit(out, xy), CodebookReadout(40, seed=1).fit(out, xy)
    np.testing.assert_array_equal(a.predict(out), b.predict(out))
    few = CodebookReadout(n_centres=300, k=3).fit(out[:2], xy[:2])  # fewer images than prototypes and k
    assert few.centres_.shape == (2, 4) and np.all(np.isfinite(few.predict(out[:5])))


# --------------------------------------------------------------------------- kNN


def test_knn_k1_exact_on_training_points_and_matches_baseline(rng):
    out = rng.normal(size=(300, 8)) * rng.uniform(0.1, 10, 8)
    xy = rng.uniform(-7.5, 7.5, (300, 2))
    m = KNNReadout(k=1).fit(out, xy)
    np.testing.assert_array_equal(m.predict(out), xy)
    # = the nearest-neighbour baseline in standardised output space
    z = lambda a: (a - out.mean(0)) / out.std(0)  # noqa: E731
    test = rng.normal(size=(40, 8)) * out.std(0)
    nn = NearestNeighbourLocalizer().fit(z(out), xy)
    np.testing.assert_array_equal(m.predict(test), nn.predict(z(test)))


def test_knn_mean_of_k_nearest_brute_force_and_chunks(rng):
    from sfaloc.localization.baselines import nearest

    out, xy = rng.normal(size=(80, 3)), rng.normal(size=(80, 2))
    test = rng.normal(size=(37, 3))
    z = lambda a: (a - out.mean(0)) / out.std(0)  # noqa: E731
    d = np.linalg.norm(z(test)[:, None] - z(out)[None], axis=2)
    expected = xy[np.argsort(d, axis=1)[:, :3]].mean(axis=1)
    m = KNNReadout(k=3).fit(out, xy)
    np.testing.assert_allclose(m.predict(test), expected, atol=1e-12)
    # the search it uses, in several blocks (the last one partial): the same neighbours
    idx, _ = nearest(z(test), z(out), 3, chunk_size=5)
    np.testing.assert_allclose(xy[idx].mean(axis=1), expected, atol=1e-12)
    np.testing.assert_allclose(KNNReadout(k=80).fit(out, xy).predict(test[:2]), [xy.mean(0)] * 2)


def test_knn_size_grows_with_training_set(rng):
    small = KNNReadout().fit(rng.normal(size=(500, 8)), rng.normal(size=(500, 2)))
    big = KNNReadout().fit(rng.normal(size=(2000, 8)), rng.normal(size=(2000, 2)))
    assert big.nbytes - small.nbytes == 1500 * (8 + 2) * 8
    assert KNNReadout.stores_training
    assert [n for n, cls in READOUTS.items() if cls.stores_training] == ["knn"]


# --------------------------------------------------------------------------- interface


@pytest.mark.parametrize("name", sorted(READOUTS))
def test_common_interface(rng, name):
    out, xy = loop_data(rng, 200)
    m = make_readout(name)
    assert isinstance(m, READOUTS[name]) and isinstance(m, Readout)
    assert m.fit(out, xy) is m and m.n_outputs_ == 4
    p = m.predict(out[:7])
    assert p.shape == (7, 2) and p.dtype == np.float64
    assert isinstance(m.nbytes, int) and m.nbytes > 0
    assert isinstance(type(m).stores_training, bool)
    repr(m)


def test_make_readout_names_and_kwargs():
    assert set(READOUTS) == {"linear", "quadratic", "rbf", "codebook", "knn"}
    with pytest.raises(ValueError, match="unknown readout 'spline'.*linear, quadratic, rbf, codebook, knn"):
        make_readout("spline")
    assert make_readout("knn", k=3).k == 3
    m = make_readout("rbf", n_centres=7, width=0.5, alpha=0.1, seed=2)
    assert (m.n_centres, m.width, m.alpha, m.seed) == (7, 0.5, 0.1, 2)


@pytest.mark.parametrize("name", sorted(READOUTS))
def test_input_errors(rng, name):
    out, xy = loop_data(rng, 100)
    m = make_readout(name)
    with pytest.raises(ValueError, match="not fitted; call fit"):
        m.predict(out)
    with pytest.raises(ValueError, match="not fitted"):
        m.nbytes
    bad = out.copy()
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match="outputs contains NaN"):
        m.fit(bad, xy)
    with pytest.raises(ValueError, match="xy must have 2 columns"):
        m.fit(out, xy[:, :1])
    with pytest.raises(ValueError, match="outputs has 100 rows but xy has 99"):
        m.fit(out, xy[:99])
    m.fit(out, xy)
    with pytest.raises(ValueError, match="outputs must have 4 columns; got shape \\(5, 8\\)"):
        m.predict(np.zeros((5, 8)))
    with pytest.raises(ValueError, match="must be 2-D"):
        m.predict(out[0])
    with pytest.raises(ValueError, match="outputs contains NaN"):
        m.predict(bad)


@pytest.mark.parametrize("make", [
    lambda: RBFReadout(n_centres=0), lambda: RBFReadout(width=-1.0), lambda: RBFReadout(width=np.nan),
    lambda: RBFReadout(alpha=-1e-3), lambda: RBFReadout(seed=1.5), lambda: QuadraticReadout(alpha=np.inf),
    lambda: KNNReadout(k=0), lambda: KNNReadout(k=True), lambda: CodebookReadout(n_centres=0),
    lambda: CodebookReadout(k=1.5), lambda: CodebookReadout(seed="a"),
])
def test_bad_parameters(make):
    with pytest.raises(ValueError):
        make()


def test_knn_needs_k_training_points(rng):
    with pytest.raises(ValueError, match="k=5 neighbours need at least 5 training outputs; got 3"):
        KNNReadout(k=5).fit(rng.normal(size=(3, 2)), rng.normal(size=(3, 2)))


# --------------------------------------------------------------------------- safety measures


def test_bound_to_area():
    pred = np.array([[800.0, 0.0], [3.0, -2.0], [-1000.0, 950.0], [7.5, -7.5]])
    got = bound_to_area(pred, 7.5)
    np.testing.assert_array_equal(got, [[7.5, 0.0], [3.0, -2.0], [-7.5, 7.5], [7.5, -7.5]])
    assert pred[0, 0] == 800.0  # input untouched
    for bad in (0.0, -1.0, np.nan, np.inf, True):
        with pytest.raises(ValueError, match="half_size"):
            bound_to_area(pred, bad)
    with pytest.raises(ValueError, match="pred must have 2 columns"):
        bound_to_area(np.zeros((3, 3)), 1.0)


def test_novelty_known_values():
    # training outputs on a line, 1 apart in standardised units after scaling: spacing 1
    train = np.column_stack([np.arange(11.0), np.zeros(11)])  # std of column 0: sqrt(10); column 1 constant
    sd = np.sqrt(10.0)
    got = novelty(np.array([[5.0, 0.0], [5.5, 0.0], [5.0, 3 * sd / sd]]), train)
    # spacing in standardised units: 1 / sd; a point on a training output: 0; half way: 0.5 spacing;
    # 3 units off in the constant dimension (std 1 there): 3 / (1 / sd) spacings
    np.testing.assert_allclose(got, [0.0, 0.5, 3.0 * sd], rtol=1e-9)
    assert got.shape == (3,) and got.dtype == np.float64
    np.testing.assert_allclose(novelty(train, train), np.zeros(11), atol=1e-9)
    # a view inside the box of the training outputs but far from all of them is novel (a ring)
    ang = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    ring = np.column_stack([np.cos(ang), np.sin(ang)])
    centre, on = novelty(np.zeros((1, 2)), ring)[0], novelty(ring[:1] * 1.001, ring)[0]
    assert centre > 30 and on < 0.5
    # coinciding training outputs: the spacing is the median of the non-zero ones
    dup = np.repeat(train, 3, axis=0)
    np.testing.assert_allclose(novelty(np.array([[5.5, 0.0]]), dup), [0.5], rtol=1e-9)
    with pytest.raises(ValueError, match="outputs must have 2 columns"):
        novelty(np.zeros((2, 4)), train)


@pytest.mark.parametrize("name", ["codebook", "knn"])
def test_a_fit_predicts_with_another_k_as_a_fresh_fit_would(name, rng):
    x, y = rng.normal(size=(300, 4)), rng.uniform(-5, 5, size=(300, 2))
    q = rng.normal(size=(40, 4))
    fitted = make_readout(name, k=3).fit(x, y)
    np.testing.assert_array_equal(fitted.predicting_with(k=1).predict(q), make_readout(name, k=1).fit(x, y).predict(q))
    np.testing.assert_array_equal(fitted.predict(q), make_readout(name, k=3).fit(x, y).predict(q))  # untouched
    with pytest.raises(ValueError, match="fit depends on"):
        fitted.predicting_with(seed=1)
    with pytest.raises(ValueError, match="k must be a positive integer"):
        fitted.predicting_with(k=0)
