"""The robot-side localizer computes exactly what the experiment computes, one image at a time."""
import numpy as np
import pytest

from sfaloc.pipeline import make_localizer


@pytest.fixture(scope="module")
def quick_ds():
    from sfaloc.dataset import ensure_dataset

    return ensure_dataset("quick", "quick")


def test_localizer_matches_dataset_and_experiment(quick_ds):
    from sfaloc.experiment import ModelParams, run_method
    from sfaloc.regression import fit_regression

    params = ModelParams(linear_dim=10, n_rows=10)
    res = run_method("fourier-position", quick_ds, (0, 1), 2, params=params, use_cache=False)
    reg = fit_regression(res.train_outputs, res.train_positions)
    loc = make_localizer("fourier", res.model, reg, quick_ds.spec.resolution, n_rows=10)
    rec = quick_ds.recordings[2]
    for f in (0, 17, 63):
        stages = dict(loc._stages(rec.omni(f)))
        np.testing.assert_array_equal(stages["unwrap"], rec.panoramas[f])  # same panorama bytes
        np.testing.assert_allclose(loc.localize(rec.omni(f)), res.pred[f], rtol=0, atol=1e-9)
    times = loc.time_stages([rec.omni(0)], repeats=1)
    assert set(times) == {"unwrap", "features", "sfa", "regression", "total"}


def test_make_localizer_rejects_unknown_kind():
    with pytest.raises(ValueError, match="kind"):
        make_localizer("magic", None, None, 128)
