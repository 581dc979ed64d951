"""Settings are chosen on the training conditions only (sfaloc.localization.selection): a test
condition's images change no choice, the chosen setting is the one that validates best, and the
run records its grid, scores and choice."""
from dataclasses import replace

import numpy as np
import pytest
from altered_dataset import with_test_images  # tests/altered_dataset.py

from sfaloc.localization.experiment import ModelParams, run_method, validation_errors
from sfaloc.localization.selection import MAP_GRID, choose, folds, grid


@pytest.fixture
def cache(tmp_path, monkeypatch):
    from sfaloc import paths

    monkeypatch.setattr(paths, "DATA", tmp_path)  # the cache goes beside the test, not into data/


PARAMS = ModelParams(linear_dim=6, n_rows=4)


@pytest.mark.parametrize("method, readout", [("fourier-position", "codebook"), ("nn-fourier-selected", "linear"),
                                             ("nn-hog-selected", "linear"), ("pca-fourier", "knn"),
                                             ("hierarchical-position", "codebook")])
def test_the_test_condition_changes_no_choice(world, cache, rng, method, readout):
    params = replace(PARAMS, readout=readout, n_rotations=1)
    a = choose(method, world, (0, 1), params, run_method, validation_errors, profile="quick", test=2)
    noise = rng.integers(0, 256, world.recordings[2].panoramas.shape, dtype=np.uint8)
    b = choose(method, with_test_images(world, 2, noise), (0, 1), params, run_method, validation_errors, profile="quick", test=2)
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
    sel = choose("nn-fourier-selected", world, (0,), PARAMS, run_method, validation_errors, profile="quick", test=1)
    assert sel["held_out"] == [] and sel["chosen"] == MAP_GRID[0] and "nothing to hold out" in sel["how"]
    assert choose("nn-fourier", world, (0, 1), PARAMS, run_method, validation_errors, profile="quick") is None  # the raw map chooses nothing
    assert choose("fourier-position", world, (0, 1), PARAMS, run_method, validation_errors, profile="quick") is None  # the paper's readout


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


def test_the_gradient_histogram_map_chooses_its_bands_too(world, cache):
    res = run_method("nn-hog-selected", world, (0, 1), 2, replace(PARAMS, select=True), profile="quick")
    chosen = res.extra["selection"]["chosen"]
    assert set(chosen) == {"nn_k", "normalise", "hog_bands"}
    assert len(res.extra["selection"]["scores"]) == len(grid("nn-hog-selected", "linear")) == 18
    # its answers are those of the plain map with the chosen setting, on the descriptor, not on Fourier magnitudes
    plain = run_method("nn-hog-selected", world, (0, 1), 2, replace(PARAMS, select=False, **chosen), profile="quick")
    np.testing.assert_array_equal(res.pred, plain.pred)
    fourier = run_method("nn-fourier-selected", world, (0, 1), 2,
                         replace(PARAMS, select=False, nn_k=chosen["nn_k"], normalise=chosen["normalise"]), profile="quick")
    assert not np.array_equal(plain.novelty, fourier.novelty)
    with pytest.raises(ValueError, match="hog_bands must be a positive integer"):
        ModelParams(hog_bands=0)


@pytest.mark.parametrize("method, readout", [("fourier-position", "codebook"), ("fourier-position", "knn"),
                                             ("nn-fourier-selected", "linear"), ("nn-hog-selected", "linear"),
                                             ("pca-fourier", "rbf")])
def test_a_folds_scores_are_the_plain_runs_means(world, cache, method, readout):
    # validation_errors computes only what a score needs; each score must still be exactly the
    # mean error of the whole run that the candidate would make
    from sfaloc.localization.experiment import validation_errors

    params = replace(PARAMS, readout=readout, select=False)
    cands = grid(method, readout)
    fast = validation_errors(method, world, (0, 1), 2, cands, params, profile="quick")
    plain = [run_method(method, world, (0, 1), 2, replace(params, **c), profile="quick").mean for c in cands]
    assert fast == plain


def test_the_choice_is_kept_and_a_damaged_one_made_again(world, cache, monkeypatch, capsys):
    from sfaloc.localization import selection
    from sfaloc.paths import cache_dir

    params = replace(PARAMS, readout="codebook", select=True)
    first = run_method("fourier-position", world, (0, 1), 2, params, profile="quick").extra["selection"]
    (path,) = cache_dir("quick").glob("fourier-position-choice-*.json")

    def no_second_choice(*args, **kwargs):
        raise AssertionError("the kept choice was not used")

    with monkeypatch.context() as m:
        m.setattr(selection, "choose", no_second_choice)
        assert run_method("fourier-position", world, (0, 1), 2, params, profile="quick").extra["selection"] == first
    path.write_text('{"chosen": ')  # cut short
    again = run_method("fourier-position", world, (0, 1), 2, params, profile="quick").extra["selection"]
    assert again == first and path.name in capsys.readouterr().err


def test_a_damaged_result_file_is_computed_again_and_named(world, cache, capsys):
    from sfaloc.paths import cache_dir

    params = replace(PARAMS, select=False)
    a = run_method("fourier-position", world, (0, 1), 2, params, profile="quick")
    for f in cache_dir("quick").glob("fourier-position-*.npz"):
        f.write_bytes(f.read_bytes()[: len(f.read_bytes()) // 2])  # truncated: BadZipFile or EOFError
    b = run_method("fourier-position", world, (0, 1), 2, params, profile="quick")
    np.testing.assert_array_equal(a.pred, b.pred)
    assert "could not be read" in capsys.readouterr().err
