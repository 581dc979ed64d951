"""The robot-side localizer: the experiment's positions, one image at a time, checked on real renders;
its fast Fourier path against the composition of the library's functions (reference_stages)."""
import copy
import dataclasses
import pickle

import numpy as np
import pytest

from sfaloc.localization.localizer import make_localizer, prediction_agreement

# The fast Fourier path against reference_stages on the same image. Measured: the grey bytes
# equal; the features within 1e-7 of their norm (cv2.dft in float32 against the reference's
# float32 product, which is itself 8e-8 from the float64 spectrum, cv2.dft 1e-8); the models
# amplify that to at most 1.6e-5 m in position (the session's quick world, test below; 7e-6 m on
# 100 views at 300 px and 4 spp, python -m sfaloc.localization.timing). Allowed: ten times that.
FEATURE_RTOL = 1e-6
POSITION_ATOL_M = 1e-4


@pytest.fixture(scope="module")
def trained(world):
    from sfaloc.localization.experiment import ModelParams, run_method
    from sfaloc.localization.regression import fit_regression

    params = ModelParams(linear_dim=10, n_rows=10)
    res = {k: run_method(f"{k}-position", world, (0, 1), 2, params=params, use_cache=False)
           for k in ("fourier", "hierarchical")}
    regs = {k: fit_regression(r.train_outputs, r.train_positions) for k, r in res.items()}
    return params, res, regs


def test_hierarchical_localizer_is_the_experiment(world, trained):
    _, res, regs = trained
    loc = make_localizer("hierarchical", res["hierarchical"].model, regs["hierarchical"], world.spec.resolution)
    rec = world.recordings[2]
    for f in (0, 63):
        stages = dict(loc.stages(rec.omni(f)))
        np.testing.assert_array_equal(stages["unwrap"], rec.panoramas[f])  # same panorama bytes
        np.testing.assert_allclose(loc.localize(rec.omni(f)), res["hierarchical"].pred[f], rtol=0, atol=1e-9)


def test_fourier_robot_path_agrees_with_the_experiment(world, trained):
    """The robot path samples the features' grid directly (not bit-identical, see sfaloc.localization.localizer):
    on the session's quick world it moves positions by a median 0.04 m (at most 0.11 m) and leaves the
    mean error within 0.2 % of the experiment's (measured 2026-12-24; on the smaller world the tests had
    before, a median 0.06 m, at most 0.3 m, within 2 %); the margins below leave room for that."""
    params, res, regs = trained
    r = res["fourier"]
    loc = make_localizer("fourier", r.model, regs["fourier"], world.spec.resolution, n_rows=params.n_rows)
    rec = world.recordings[2]
    pred = loc.localize_many(rec.omni(f) for f in range(len(rec)))
    agree = prediction_agreement(pred, r.pred, r.true)
    assert agree["median_diff_m"] < 0.2, agree
    assert agree["max_diff_m"] < 1.0, agree
    assert agree["mean_error_robot_m"] < 1.1 * agree["mean_error_experiment_m"], agree
    # the features themselves: within 2 % of the experiment's (measured 0.5-1 %)
    from sfaloc.localization.fourier import fourier_features

    feat = dict(loc.stages(rec.omni(5)))["features"].copy()
    ref = fourier_features(rec.panoramas[5], params.n_rows)[0]
    assert feat.shape == ref.shape
    assert np.linalg.norm(feat - ref) < 0.02 * np.linalg.norm(ref)
    times = loc.time_stages([rec.omni(0)], repeats=1)
    assert set(times) == {"unwrap", "features", "sfa", "regression", "total"}


def test_transform_one_equals_transform(trained):
    _, res, _ = trained
    m = res["fourier"].model
    x = np.random.default_rng(0).standard_normal((3, m.input_dim_)) * 50 + 100
    for row in x:
        np.testing.assert_allclose(m.transform_one(row), m.transform(row[None])[0], rtol=1e-12, atol=1e-12)
    with pytest.raises(ValueError, match="shape"):
        m.transform_one(x)
    bad = x[0].copy()
    bad[3] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        m.transform_one(bad)


def test_localizer_rejects_bad_input(world, trained):
    params, res, regs = trained
    loc = make_localizer("fourier", res["fourier"].model, regs["fourier"], world.spec.resolution, n_rows=10)
    with pytest.raises(ValueError, match=f"expected a {world.spec.resolution} x {world.spec.resolution}"):
        loc.localize(np.zeros((64, 64, 3), np.uint8))
    with pytest.raises(ValueError, match="n_rows"):
        make_localizer("fourier", res["fourier"].model, regs["fourier"], 128, n_rows=31)


def test_make_localizer_rejects_unknown_kind():
    with pytest.raises(ValueError, match="kind"):
        make_localizer("magic", None, None, 128)


def test_fast_path_equals_reference_on_renders(world, trained):
    """The fast path (cv2.dft, folded SFA) computes what the library's per-frame functions do."""
    params, res, regs = trained
    loc = make_localizer("fourier", res["fourier"].model, regs["fourier"], world.spec.resolution, n_rows=params.n_rows)
    rec = world.recordings[2]
    worst = 0.0
    for f in range(len(rec)):
        fast = {k: np.array(v, copy=True) for k, v in loc.stages(rec.omni(f))}
        ref = dict(loc.reference_stages(rec.omni(f)))
        np.testing.assert_array_equal(fast["unwrap"], ref["unwrap"])
        assert np.linalg.norm(fast["features"] - ref["features"]) < FEATURE_RTOL * np.linalg.norm(ref["features"])
        worst = max(worst, float(np.abs(fast["regression"] - ref["regression"]).max()))
    print(f"largest position difference, fast vs reference path: {worst:.2e} m")
    assert worst < POSITION_ATOL_M


# -- without renders: a two-step SFA trained on the features of smooth random images ----------
OMNI = 96


def _images(rng, n):
    import cv2

    base = [cv2.GaussianBlur(rng.integers(0, 256, (OMNI, OMNI, 3), dtype=np.uint8), (0, 0), 2) for _ in range(4)]
    return [np.clip(b + rng.integers(-12, 12, b.shape), 0, 255).astype(np.uint8) for b in base for _ in range(n // 4)]


@pytest.fixture(scope="module")
def synthetic():
    """(localizer with n_rows=10, images, its model and regression): trained on the reference path's features."""
    import warnings

    from sfaloc.localization.regression import fit_regression
    from sfaloc.sfa import TwoStepSFA

    rng = np.random.default_rng(29)
    imgs = _images(rng, 480)
    feats = np.array([_reference_features(img) for img in imgs])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # few images for the expanded dimension: the point is the arithmetic
        model = TwoStepSFA(linear_dim=8, output_dim=4).fit(feats)
    reg = fit_regression(model.transform(feats), rng.uniform(-4, 4, (len(imgs), 2)))
    return make_localizer("fourier", model, reg, OMNI, n_rows=10), imgs, model, reg


def _reference_features(img):
    import cv2

    from sfaloc.localization.fourier import dft_basis, row_magnitudes
    from sfaloc.world.unwrap import make_unwrap_maps, to_grey, unwrap

    small = cv2.resize(to_grey(unwrap(img, make_unwrap_maps(OMNI, 300, 30))), (300, 10), interpolation=cv2.INTER_AREA)
    return row_magnitudes(small.astype(np.float32), dft_basis(300, 0, 15).astype(np.float32)).astype(np.float64).ravel()


def test_fast_path_equals_reference(synthetic):
    loc, imgs, model, _ = synthetic
    for img in imgs[::9]:
        fast = {k: np.array(v, copy=True) for k, v in loc.stages(img)}
        ref = dict(loc.reference_stages(img))
        np.testing.assert_array_equal(fast["unwrap"], ref["unwrap"])
        np.testing.assert_array_equal(ref["features"], _reference_features(img))
        assert np.linalg.norm(fast["features"] - ref["features"]) < FEATURE_RTOL * np.linalg.norm(ref["features"])
        # the folded SFA on the fast path's own features: the model's transform_one to rounding
        np.testing.assert_allclose(fast["sfa"], model.transform_one(fast["features"]), rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(fast["regression"], ref["regression"], rtol=0, atol=POSITION_ATOL_M)
    assert set(loc.time_stages(imgs[:2], repeats=1, reference=True)) == set(loc.time_stages(imgs[:2], repeats=1))


def test_fast_path_keeps_answers_inside_the_area(synthetic):
    """Answers off the area are moved to its nearest point, as readout.bound_to_area does."""
    from sfaloc.localization.regression import LinearRegressor
    from sfaloc.world.trajectory import AREA_SIZE

    loc, imgs, _, reg = synthetic
    for shift in ([100.0, -100.0], [0.0, 1e6], [-AREA_SIZE, 0.0]):
        far = dataclasses.replace(loc, regressor=LinearRegressor(reg.coef_, reg.intercept_ + shift))
        for img in imgs[:3]:
            fast, ref = far.localize(img), dict(far.reference_stages(img))["regression"]
            np.testing.assert_allclose(fast, ref, rtol=0, atol=POSITION_ATOL_M)
            assert np.abs(fast).max() <= AREA_SIZE / 2 and np.isclose(np.abs(fast).max(), AREA_SIZE / 2)


def test_the_folded_two_step_model_is_the_model(rng):
    """TwoStepSFA.folded's two products equal transform_one (and transform) on any input."""
    import warnings

    from sfaloc.sfa import TwoStepSFA

    x = rng.standard_normal((400, 12)).cumsum(axis=0) + 5
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = TwoStepSFA(linear_dim=6, output_dim=3).fit(x)
    w1, w2 = model.folded()
    assert w1.shape == (13, 6) and w2.shape == (49, 3)
    for row in x[::37]:
        y = np.append(row, 1.0) @ w1
        s = np.outer(np.append(y, 1.0), np.append(y, 1.0)).ravel() @ w2
        np.testing.assert_allclose(s, model.transform_one(row), rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(s, model.transform(row[None])[0], rtol=1e-10, atol=1e-10)


def test_localizers_do_not_share_buffers(synthetic):
    """Two localizers of one model, and copies, each keep their own buffers: interleaved frames
    give what each frame gives alone, and localize_many's rows are not one buffer repeated."""
    loc, imgs, model, reg = synthetic
    alone = [loc.localize(img) for img in imgs[:6]]
    assert len({tuple(p) for p in alone}) > 1
    other = make_localizer("fourier", model, reg, OMNI, n_rows=10)
    twins = (copy.copy(loc), dataclasses.replace(loc), copy.deepcopy(loc), pickle.loads(pickle.dumps(loc)), other)
    for twin in twins:
        assert twin._frame is not loc._frame
        assert not np.shares_memory(twin._frame.spectra, loc._frame.spectra)
    for twin in twins:
        for i in (0, 2, 4):  # frame i on the twin half-way through frame i + 1 on loc, and back
            g, h = twin.stages(imgs[i]), loc.stages(imgs[i + 1])
            next(g), next(h)
            rest_h = dict(h)
            rest_g = dict(g)
            np.testing.assert_array_equal(rest_g["regression"], alone[i])
            np.testing.assert_array_equal(rest_h["regression"], alone[i + 1])
    np.testing.assert_array_equal(loc.localize_many(imgs[:6]), np.array(alone))


@pytest.mark.parametrize("bad, what", [
    (np.zeros((OMNI, OMNI, 3), np.float32), "dtype float32"),
    (np.zeros((OMNI, OMNI, 3), np.uint16), "dtype uint16"),
    (np.zeros((OMNI, OMNI), np.uint8), r"shape \(96, 96\)"),
    (np.zeros((OMNI, OMNI, 4), np.uint8), r"shape \(96, 96, 4\)"),
    (np.zeros((OMNI + 1, OMNI, 3), np.uint8), r"shape \(97, 96, 3\)"),
])
def test_bad_frames_get_a_clear_error(synthetic, bad, what):
    loc = synthetic[0]
    for stages in (loc.stages, loc.reference_stages):
        with pytest.raises(ValueError, match=rf"expected a {OMNI} x {OMNI} RGB image .*{what}"):
            dict(stages(bad))


def test_fast_path_takes_views(synthetic):
    loc, imgs, _, _ = synthetic
    img = imgs[0]
    want = loc.localize(img)
    flipped = np.ascontiguousarray(img[::-1])[::-1]  # a non-contiguous view of the same pixels
    np.testing.assert_array_equal(loc.localize(flipped), want)
    with pytest.raises(ValueError, match="dtype int64"):  # a nested list reads as int64, not a camera frame
        loc.localize(img.tolist())


def test_fourier_localizer_needs_a_fitted_two_step_model(synthetic):
    from sfaloc.sfa import TwoStepSFA

    reg = synthetic[3]
    for model in (None, TwoStepSFA()):
        with pytest.raises(ValueError, match="fitted TwoStepSFA"):
            make_localizer("fourier", model, reg, OMNI, n_rows=10)


def test_make_localizer_rejects_too_many_coefficients(synthetic):
    _, _, model, reg = synthetic
    with pytest.raises(ValueError, match="frequencies"):
        make_localizer("fourier", model, reg, OMNI, n_rows=10, n_coeffs=151, include_dc=False)


def test_both_paths_are_timed_side_by_side_and_the_unwrap_against_its_floor(synthetic):
    """Notebook 07's timings: both paths in alternating rounds; and the unwrap stage's floor, its
    parts, their sum and the stage itself on frames from memory (more than a last-level cache holds)."""
    from sfaloc.localization.timing import COLD_BYTES, stage_table, time_both_paths, unwrap_floor

    loc, imgs, _, _ = synthetic
    t = time_both_paths(loc, imgs[:3], rounds=2)
    assert set(t["stages"]) == set(t["stages_reference"]) == {*loc.STAGES, "total"} and t["rounds"] == 2
    assert t["ratio_to_reference"] > 0
    res = {"frames": 3, "threads": 1, "fourier": {**t, "reference_agreement": {"max_diff_m": 1e-6, "frames": 3}}}
    assert "robot path / reference: x" in stage_table(res) and "median of 2 alternating rounds" in stage_table(res)
    fl = unwrap_floor(loc, imgs[:4], rounds=1)
    assert fl["cold_frames"] * imgs[0].nbytes >= COLD_BYTES
    assert all(fl[k] > 0 for k in ("read_s", "remap_hot_s", "grey_hot_s", "stage_cold_s"))
    assert fl["floor_s"] == pytest.approx(fl["read_s"] + fl["remap_hot_s"] + fl["grey_hot_s"])
    res["fourier"]["unwrap_floor"] = fl
    assert f"({fl['cold_frames']} frames cycled)" in stage_table(res)
