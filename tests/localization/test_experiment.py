"""The experiment's composition: splits, slowness measures, and the end-to-end claim on the
quick dataset (reordered training localizes below chance and beats no reordering)."""
import numpy as np
import pytest

from sfaloc.localization.experiment import (ModelParams, delta_of, incremental_splits, run_method, variance_explained)


def test_incremental_splits_follow_the_paper_protocol():
    splits = incremental_splits(10, n_repeats=2, seed=1)
    first = [s for s in splits if s["repeat"] == 0]
    assert [s["n"] for s in first] == list(range(1, 10))
    for s in first:
        assert s["train"] == tuple(range(s["n"])) and s["test"] == s["n"]  # train 1..n, test n+1
    for s in splits:
        assert s["test"] not in s["train"] and len(s["train"]) == s["n"]
    assert incremental_splits(10, 2, seed=1) == splits
    with pytest.raises(ValueError):
        incremental_splits(1)


def test_delta_of_white_noise_and_constant(rng):
    white = rng.standard_normal((20000, 2))
    assert np.allclose(delta_of(white), 2.0, atol=0.05)
    const_chunks = [np.full((50, 1), 1.0), np.full((50, 1), -1.0)]
    assert delta_of(const_chunks)[0] == 0.0  # no derivative across the seam


def test_variance_explained_known_answer(rng):
    labels = np.repeat(np.arange(10), 20)
    signal = labels.astype(float)[:, None]
    noise = rng.standard_normal((200, 1))
    assert variance_explained(signal, labels)[0] == pytest.approx(1.0)
    assert variance_explained(noise, labels)[0] < 0.15


def test_run_method_rejects_bad_splits(world):
    with pytest.raises(ValueError, match="unseen"):
        run_method("fourier-position", world, (0, 1), 1, use_cache=False)
    with pytest.raises(ValueError, match="unknown method"):
        run_method("magic", world, (0,), 1, use_cache=False)


@pytest.mark.slow
def test_reordering_localizes_on_unseen_condition(world):
    """The paper's end-to-end claim on the session world, with margins chosen from measured runs."""
    from sfaloc.localization.regression import chance_error

    params = ModelParams(linear_dim=10, n_rows=10)  # the quick profile's model (params/quick.yaml)
    # Train on conditions 0, 1, test on 2. On the session world (tests/conftest.py; 2026-12-16):
    # position 1.8 m, concatenated 6.5 m, chance 7.2 m. With only 2 training conditions the
    # concatenated model has spare outputs for position, so the gap is smaller than with many.
    train, test = (0, 1), 2
    pos = run_method("fourier-position", world, train, test, params=params, use_cache=False)
    cat = run_method("fourier-concatenated", world, train, test, params=params, use_cache=False)
    chance = chance_error(world.positions, world.positions)
    print(f"position {pos.mean:.2f} m, concatenated {cat.mean:.2f} m, chance {chance:.2f} m")
    assert pos.mean < 0.5 * chance
    assert pos.mean < cat.mean - 1.0
    # Same inputs, same numbers.
    again = run_method("fourier-position", world, train, test, params=params, use_cache=False)
    np.testing.assert_array_equal(again.pred, pos.pred)
