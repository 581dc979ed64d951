"""The cost of a localizer against its map size (sfaloc.localization.cost): what is measured."""
import numpy as np
import pytest

from sfaloc.localization.cost import localization_cost, time_per_frame
from sfaloc.localization.experiment import ModelParams


def test_time_per_frame_is_the_median_of_single_calls():
    calls = []
    t = time_per_frame(lambda f: calls.append(f.copy()), np.arange(12.0).reshape(4, 3), repeats=2)
    assert len(calls) == 8 and np.array_equal(calls[0], [0.0, 1.0, 2.0]) and t >= 0
    with pytest.raises(ValueError, match="non-empty"):
        time_per_frame(lambda f: None, np.zeros((0, 3)))


def test_the_map_grows_with_the_recordings_and_the_sfa_model_does_not(world, tmp_path, monkeypatch):
    from sfaloc import paths

    monkeypatch.setattr(paths, "DATA", tmp_path)
    params = ModelParams(linear_dim=6, n_rows=4)
    rows = localization_cost(world, [1, 2], readouts=("linear", "knn"), params=params, frames=5, repeats=1)
    by = {(r["method"], r["n"]): r for r in rows}
    assert set(by) == {(m, n) for m in ("fourier-position+linear", "fourier-position+knn", "nn-fourier")
                       for n in (1, 2)}
    d = 4 * 15  # features per image
    nn1, nn2 = by[("nn-fourier", 1)], by[("nn-fourier", 2)]
    assert nn2["model_bytes"] - nn1["model_bytes"] == 100 * (d + 2) * 8  # one recording of 100 views more
    assert nn1["stores_training"] and by[("fourier-position+knn", 1)]["stores_training"]
    lin1, lin2 = by[("fourier-position+linear", 1)], by[("fourier-position+linear", 2)]
    assert lin1["model_bytes"] == lin2["model_bytes"] and not lin1["stores_training"]
    assert by[("fourier-position+knn", 2)]["model_bytes"] > by[("fourier-position+knn", 1)]["model_bytes"]
    assert all(r["seconds_per_frame"] > 0 and np.isfinite(r["mean_m"]) for r in rows)
    assert [r["train_images"] for r in rows if r["method"] == "nn-fourier"] == [100, 200]
    last = len(world.recordings) - 1  # the most recordings a model can train on, one left to test
    with pytest.raises(ValueError, match=f"ns must be numbers of training recordings in 1..{last}"):
        localization_cost(world, [last + 1], params=params)


def test_an_sfa_model_counts_the_bytes_it_saves(rng):
    from sfaloc.sfa import LinearSFA, TwoStepSFA

    x = np.cumsum(rng.normal(size=(300, 10)), axis=0)
    lin = LinearSFA(3).fit(x)
    # mean (10,), weights (10, 3), delta (3,), eta (3,)
    assert lin.nbytes == (10 + 30 + 3 + 3) * 8
    two = TwoStepSFA(linear_dim=4, output_dim=2).fit(x)
    assert two.nbytes == two.step1.nbytes + two.step2.nbytes
    with pytest.raises(RuntimeError, match="not fitted"):
        LinearSFA(3).nbytes
