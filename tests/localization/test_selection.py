"""Settings are chosen on the training conditions only (sfaloc.localization.selection): a test
condition's images change no choice, the chosen setting is the one that validates best, and the
run records its grid, scores and choice."""
from dataclasses import replace

import numpy as np
import pytest
from altered_dataset import with_test_images  # tests/altered_dataset.py

from sfaloc.localization.experiment import ModelParams, run_method
from sfaloc.localization.selection import MAP_GRID, choose, folds, grid


@pytest.fixture
def cache(tmp_path, monkeypatch):
    from sfaloc import paths

    monkeypatch.setattr(paths, "DATA", tmp_path)  # the cache goes beside the test, not into data/


PARAMS = ModelParams(linear_dim=6, n_rows=4)


@pytest.mark.parametrize("method, readout", [("fourier-position", "codebook"), ("nn-fourier-selected", "linear"),
                                             ("pca-fourier", "knn"), ("hierarchical-position", "codebook")])
def test_the_test_condition_changes_no_choice(world, cache, rng, method, readout):
    params = replace(PARAMS, readout=readout, n_rotations=1)
    a = choose(method, world, (0, 1), params, run_method, profile="quick", test=2)
    noise = rng.integers(0, 256, world.recordings[2].panoramas.shape, dtype=np.uint8)
    b = choose(method, with_test_images(world, 2, noise), (0, 1), params, run_method, profile="quick", test=2)
    assert a == b
    assert a["held_out"] == [0, 1] and len(a["scores"]) == len(grid(method, readout))


def test_the_choice_is_the_best_validation_score_and_the_run_records_it(world, cache):
    params = replace(PARAMS, readout="codebook", select=True)
    res = run_method("fourier-position", world, (0, 1), 2, params, profile="quick")
    sel = res.extra["selection"]
    best = min(sel["scores"], key=lambda s: s["validation_mean_m"])
    assert sel["chosen_text"] == best["candidate"]
    # the final run is the plain run with the chosen setting, trained on both conditions
    plain = run_method("fourier-position", world, (0, 1), 2, replace(params, select=False, **sel["chosen"]),
                       profile="quick")
    np.testing.assert_array_equal(res.pred, plain.pred)
    # each score is the mean error on the held-out training condition, trained on the other one
    c = replace(params, select=False, **sel["chosen"])
    by_hand = np.mean([run_method("fourier-position", world, (1,), 0, c, profile="quick").mean,
                       run_method("fourier-position", world, (0,), 1, c, profile="quick").mean])
    assert best["validation_mean_m"] == pytest.approx(by_hand)


def test_one_training_condition_takes_the_declared_default(world, cache):
    sel = choose("nn-fourier-selected", world, (0,), PARAMS, run_method, profile="quick", test=1)
    assert sel["held_out"] == [] and sel["chosen"] == MAP_GRID[0] and "nothing to hold out" in sel["how"]
    assert choose("nn-fourier", world, (0, 1), PARAMS, run_method, profile="quick") is None  # the raw map chooses nothing
    assert choose("fourier-position", world, (0, 1), PARAMS, run_method, profile="quick") is None  # the paper's readout


def test_folds_spread_over_the_training_order():
    assert folds((4,)) == []
    assert folds((4, 7)) == [4, 7]
    assert folds(tuple(range(9))) == [0, 4, 8]
    assert folds((3, 4, 5, 6, 7, 8, 9, 0, 1)) == [3, 7, 1]


def test_the_selected_map_may_average_neighbours_and_normalise(world, cache):
    res = run_method("nn-fourier-selected", world, (0, 1), 2, replace(PARAMS, select=True), profile="quick")
    chosen = res.extra["selection"]["chosen"]
    assert set(chosen) == {"nn_k", "normalise"}
    three = run_method("nn-fourier", world, (0, 1), 2, replace(PARAMS, nn_k=3), profile="quick")
    one = run_method("nn-fourier", world, (0, 1), 2, PARAMS, profile="quick")
    assert not np.array_equal(three.pred, one.pred)
    with pytest.raises(ValueError, match="nn_k must be a positive integer"):
        ModelParams(nn_k=0)
