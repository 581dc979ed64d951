"""The robot-side localizer: the experiment's positions, one image at a time, checked on real renders."""
import numpy as np
import pytest

from sfaloc.localization.localizer import make_localizer, prediction_agreement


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
        stages = dict(loc._stages(rec.omni(f)))
        np.testing.assert_array_equal(stages["unwrap"], rec.panoramas[f])  # same panorama bytes
        np.testing.assert_allclose(loc.localize(rec.omni(f)), res["hierarchical"].pred[f], rtol=0, atol=1e-9)


def test_fourier_robot_path_agrees_with_the_experiment(world, trained):
    """The robot path samples the features' grid directly (not bit-identical, see sfaloc.localization.localizer):
    on the quick renders it moved positions by a median 0.06 m (at most 0.3 m) and left the mean
    error within 2 % of the experiment's (measured); the margins below leave room for that."""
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

    feat = dict(loc._stages(rec.omni(5)))["features"]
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
