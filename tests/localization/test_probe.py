"""A trained run localizing views its dataset does not hold (sfaloc.localization.probe)."""
from dataclasses import replace

import numpy as np
import pytest

from sfaloc.localization.experiment import ModelParams, run_method
from sfaloc.localization.probe import localize_panoramas, panoramas_of


@pytest.mark.parametrize("method,readout", [("fourier-position", "linear"), ("fourier-position", "codebook"),
                                            ("hierarchical-position", "linear"), ("nn-fourier", "linear"),
                                            ("nn-fourier-selected", "linear"), ("nn-hog-selected", "linear"),
                                            ("fourier-position", "knn")])
def test_the_test_recording_again_gives_the_runs_answers(world, method, readout):
    """Also with a setting the run chose on its training conditions (applied as the run chose it)."""
    params = ModelParams(linear_dim=6, n_rows=4, readout=readout)
    res = run_method(method, world, (0, 1), 2, params=params, use_cache=False)
    got = localize_panoramas(res, world, world.recordings[2].panoramas, params)
    np.testing.assert_allclose(got["pred"], res.pred, atol=1e-9)
    np.testing.assert_allclose(got["novelty"], res.novelty, atol=1e-9)
    np.testing.assert_allclose(got["outside_m"], res.outside_m, atol=1e-9)


def test_panoramas_of_rendered_views_are_the_datasets(world):
    rec = world.recordings[0]
    omni = np.stack([rec.omni(f) for f in (0, 5)])
    np.testing.assert_array_equal(panoramas_of(omni), rec.panoramas[[0, 5]])
    with pytest.raises(ValueError, match=r"\(K, R, R, 3\)"):
        panoramas_of(omni[0])


def test_refuses_what_it_cannot_do(world):
    params = ModelParams(linear_dim=6, n_rows=4)
    pca = run_method("pca-fourier", world, (0, 1), 2, params=params, use_cache=False)
    with pytest.raises(ValueError, match="only the SFA models and the nearest-neighbour maps"):
        localize_panoramas(pca, world, world.recordings[2].panoramas, params)
    res = run_method("fourier-position", world, (0, 1), 2, params=params, use_cache=False)
    with pytest.raises(ValueError, match="interleave"):
        localize_panoramas(res, world, world.recordings[2].panoramas, replace(params, interleave=True))
