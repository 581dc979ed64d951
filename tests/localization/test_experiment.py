"""The experiment's composition: splits, slowness measures, and the end-to-end claim on the
quick dataset (reordered training localizes below chance and beats no reordering)."""
from dataclasses import replace

import numpy as np
import pytest
from altered_dataset import with_test_images  # tests/altered_dataset.py

from sfaloc.localization.experiment import (ModelParams, delta_of, invariance_index, run_method,
                                            variance_explained)


def test_invariance_index_known_answers(rng):
    place = np.tile(np.arange(20), 5)  # 5 conditions x 20 places
    cond = np.repeat(np.arange(5), 20)
    invariant = np.sin(place / 3.0)[:, None] * np.ones((1, 3))
    assert invariance_index(invariant, place, cond)["index"] == pytest.approx(0.0, abs=1e-12)
    # output 1 follows the place, output 2 (as strong) the condition: half the variance each
    mixed = np.column_stack([(place - place.mean()) / place.std(), (cond - cond.mean()) / cond.std()])
    idx = invariance_index(mixed, place, cond)
    assert idx["place_fraction"] == pytest.approx(0.5) and idx["condition_fraction"] == pytest.approx(0.5)
    assert idx["index"] == pytest.approx(1.0)
    with pytest.raises(ValueError, match="one row per image"):
        invariance_index(mixed[:-1], place, cond)
    with pytest.raises(ValueError, match="constant"):
        invariance_index(np.ones((100, 2)), place, cond)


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
    # Train on conditions 0, 1, test on 2. On the session world (the quick world, tests/conftest.py;
    # 2026-12-24): position 1.49 m, concatenated 5.06 m, chance 7.19 m. With only 2 training conditions the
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


@pytest.mark.slow
def test_the_year_joined_by_drifting_odometry_localizes_the_next_visit(year_world):
    """The year's end-to-end claim (notebook 09) on the session year: no shared poses, correspondences
    from drifting odometry alone, and still the reordered model localizes the next visit."""
    from sfaloc.localization.regression import chance_error
    from sfaloc.localization.reorder import match_errors

    ds = year_world
    assert not ds.same_poses
    ref = ds.recordings[0]
    joined, exact = [], []  # true distance of the poses joined by drifting and by exact odometry
    for r in ds.recordings[1:]:
        joined.append(np.nanmean(match_errors(ref.odometry[:, :2], r.odometry[:, :2], ref.poses[:, :2],
                                              r.poses[:, :2], 0.75)[1]))
        exact.append(np.nanmean(match_errors(ref.poses[:, :2], r.poses[:, :2], ref.poses[:, :2], r.poses[:, :2],
                                             0.75)[1]))
    print(f"joined {np.round(joined, 2)} m, exact odometry {np.round(exact, 2)} m")
    # 60 views ~0.9 m apart: the paths' offset and the spacing alone give ~0.3 m; drift adds to it, boundedly
    assert np.mean(exact) < np.mean(joined) < 1.2
    params = ModelParams(linear_dim=8, n_rows=4, tolerance=0.75)  # notebook 09's quick model
    # Train on every visit but the last, in date order, and test on the last (the year's largest n). Measured
    # on the session year (the quick year, tests/conftest.py; 2026-12-24): position 3.43 m, concatenated
    # 7.42 m, shuffled 7.71 m, chance 7.26 m. The bound on chance is 0.6 of it (0.5 on the smaller year these
    # tests had before, where position reached 0.42 of chance; here 0.47).
    train, test = tuple(range(len(ds.recordings) - 1)), len(ds.recordings) - 1
    res = {m: run_method(m, ds, train, test, params=params, use_cache=False).mean
           for m in ("fourier-position", "fourier-concatenated", "fourier-shuffled")}
    xy = np.concatenate([r.poses[:, :2] for r in ds.recordings])
    chance = chance_error(xy, xy)
    print(res, f"chance {chance:.2f} m")
    assert res["fourier-position"] < 0.6 * chance
    assert res["fourier-position"] < res["fourier-concatenated"] - 1.0
    assert res["fourier-position"] < res["fourier-shuffled"] - 2.0


def test_a_readout_is_a_model_parameter_and_the_map_has_none(year_world):
    with pytest.raises(ValueError, match="unknown readout 'spline'"):
        ModelParams(readout="spline")
    with pytest.raises(ValueError, match="has no readout"):
        run_method("nn-fourier", year_world, (0, 1), 2, params=ModelParams(n_rows=4, linear_dim=8, readout="rbf"),
                   use_cache=False)
    params = ModelParams(linear_dim=8, n_rows=4, tolerance=0.75)
    lin = run_method("fourier-position", year_world, (0, 1, 2, 3), 4, params=params, use_cache=False)
    rbf = run_method("fourier-position", year_world, (0, 1, 2, 3), 4, params=replace(params, readout="rbf"),
                     use_cache=False)
    # the same SFA model (same outputs), another map from its outputs to the position
    np.testing.assert_array_equal(lin.test_outputs, rbf.test_outputs)
    assert not np.array_equal(lin.pred, rbf.pred)


def test_no_answer_outside_the_area_and_unusual_images_are_flagged(world):
    """A test image unlike any training image (the panoramas turned upside down and inverted) makes
    the paper's linear readout extrapolate; the answers stay in the area, and the run says by how
    much the raw answers were outside and how novel each image was."""
    from sfaloc.world.trajectory import AREA_SIZE

    params = ModelParams(linear_dim=10, n_rows=10)
    train, test = (0, 1), 2
    normal = run_method("fourier-position", world, train, test, params=params, use_cache=False)
    odd = with_test_images(world, test, 255 - world.recordings[test].panoramas[:, ::-1])
    wild = run_method("fourier-position", odd, train, test, params=params, use_cache=False)
    for res in (normal, wild):
        assert np.abs(res.pred).max() <= AREA_SIZE / 2
        assert res.errors.max() <= AREA_SIZE * np.sqrt(2)
        assert res.novelty.shape == res.outside_m.shape == (len(res.true),) and res.novelty.min() >= 0
        assert res.in_sample_errors.shape == (len(res.train_positions),)
    print(f"raw answers outside the area: normal {normal.outside_m.max():.1f} m, odd {wild.outside_m.max():.1f} m; "
          f"novelty median normal {np.median(normal.novelty):.2f}, odd {np.median(wild.novelty):.2f}")
    assert wild.outside_m.max() > 5.0  # the raw linear answers left the area by metres
    assert normal.outside_m.max() < 1.0  # a normal image: at most a step beyond the route's edge
    assert np.median(wild.novelty) > 10 * max(np.median(normal.novelty), 0.1)
    # the model's error on its own images is below its error on the unseen condition
    assert normal.in_sample_mean < normal.mean
    # the codebook readout answers among the training places even unbounded
    cb = run_method("fourier-position", odd, train, test, params=replace(params, readout="codebook"), use_cache=False)
    assert cb.outside_m.max() == 0.0
    assert normal.p95 == pytest.approx(np.percentile(normal.errors, 95))


def test_ablations_are_model_parameters(world):
    """Normalised rows and the one-step (unexpanded) model run end to end and are other models."""
    from sfaloc.sfa import LinearSFA

    params = ModelParams(linear_dim=10, n_rows=10)
    base = run_method("fourier-position", world, (0, 1), 2, params=params, use_cache=False)
    flat = run_method("fourier-position", world, (0, 1), 2, params=replace(params, expansion="none"), use_cache=False)
    assert isinstance(flat.model, LinearSFA) and flat.test_outputs.shape == base.test_outputs.shape
    norm = run_method("nn-fourier", world, (0, 1), 2, params=replace(params, normalise=True), use_cache=False)
    plain = run_method("nn-fourier", world, (0, 1), 2, params=params, use_cache=False)
    assert not np.array_equal(norm.pred, plain.pred) or norm.novelty.tolist() != plain.novelty.tolist()
    hier = run_method("hierarchical-position", world, (0, 1), 2, params=replace(params, normalise=True),
                      use_cache=False)
    assert np.isfinite(hier.errors).all()
    with pytest.raises(ValueError, match="unknown expansion 'cubic'"):
        ModelParams(expansion="cubic")
    with pytest.raises(ValueError, match="normalise must be True or False"):
        ModelParams(normalise=1)


def test_error_detail_averages_the_repeats():
    from sfaloc.localization.experiment import RunResult, error_detail

    def run(errors, outside, novelty, in_sample):
        e = np.asarray(errors, float)
        z = np.zeros((len(e), 2))
        return RunResult("m", (0,), 1, z, z, e, z, z, z, np.zeros(0), 0.0, in_sample_errors=np.asarray(in_sample, float),
                         novelty=np.asarray(novelty, float), outside_m=np.asarray(outside, float))

    results = {("m", 0, 3): run([1, 2, 3, 10], [0, 0, 2.5, 0], [0, 0, 1, 3], [0.5, 0.5]),
               ("m", 1, 3): run([2, 2, 2, 2], [0, 0, 0, 0.5], [0, 0, 0, 0], [1.0, 2.0]),
               ("m", 0, 2): run([9, 9, 9, 9], [9, 9, 9, 9], [9, 9, 9, 9], [9, 9]),
               ("other", 0, 3): run([0, 0, 0, 0], [0] * 4, [0] * 4, [0, 0])}
    (row,) = error_detail(results, ["m", "missing"], 3)
    assert row["repeats"] == 2
    assert row["mean_m"] == pytest.approx((4.0 + 2.0) / 2)
    assert row["median_m"] == pytest.approx((2.5 + 2.0) / 2)
    assert row["p95_m"] == pytest.approx((np.percentile([1, 2, 3, 10], 95) + 2.0) / 2)
    assert row["in_sample_mean_m"] == pytest.approx((0.5 + 1.5) / 2)
    assert row["outside_max_m"] == 2.5 and row["far_outside_frac"] == pytest.approx(1 / 8)
    assert row["novelty_median"] == pytest.approx((0.5 + 0.0) / 2)


def test_every_readout_of_a_model_shares_its_cached_training(world, tmp_path, monkeypatch):
    """A second readout of the same SFA model reads the stored model and outputs (no training);
    its answers equal those of a fresh, uncached run."""
    from sfaloc import paths
    from sfaloc.localization import experiment

    monkeypatch.setattr(paths, "DATA", tmp_path)
    params = ModelParams(linear_dim=6, n_rows=4)
    lin = run_method("fourier-position", world, (0, 1), 2, params=params, profile="quick")
    fits = []
    real = experiment.make_model
    monkeypatch.setattr(experiment, "make_model", lambda *a, **k: fits.append(a) or real(*a, **k))
    cb = run_method("fourier-position", world, (0, 1), 2, params=replace(params, readout="codebook", select=False),
                    profile="quick")
    assert fits == []  # nothing trained again
    assert cb.model_path == lin.model_path and cb.load_model().nbytes == lin.load_model().nbytes
    np.testing.assert_array_equal(cb.test_outputs, lin.test_outputs)
    fresh = run_method("fourier-position", world, (0, 1), 2, params=replace(params, readout="codebook", select=False),
                       use_cache=False)
    np.testing.assert_array_equal(cb.pred, fresh.pred)
    assert len(fits) == 1
    models = sorted(p.name for p in (tmp_path / "cache" / "quick").glob("*.model.npz"))
    assert len(models) == 1, models
    # another model parameter is another model
    run_method("fourier-position", world, (0, 1), 2, params=replace(params, output_dim=4), profile="quick")
    assert len(list((tmp_path / "cache" / "quick").glob("*.model.npz"))) == 2


def test_run_incremental_reads_the_sfa_models_out_again_under_their_own_names(world, tmp_path, monkeypatch):
    from sfaloc import paths
    from sfaloc.localization.experiment import method_and_readout, run_incremental

    monkeypatch.setattr(paths, "DATA", tmp_path)  # the cache goes beside the test, not into data/

    params = ModelParams(linear_dim=6, n_rows=4)
    rows, results = run_incremental(world, ["fourier-position", "nn-fourier"], n_repeats=1, params=params,
                                    profile="quick", show_progress=False, readouts=["codebook"])
    names = [r["method"] for r in rows]
    ns = range(1, len(world.recordings))  # every n, one recording left to test
    assert names == ["fourier-position", "nn-fourier"] * len(ns) + ["fourier-position+codebook"] * len(ns)
    assert set(results) == {(m, 0, n) for m in ("fourier-position", "nn-fourier", "fourier-position+codebook")
                            for n in ns}
    alone = run_method("fourier-position", world, (0, 1), 2, params=replace(params, readout="codebook"), profile="quick")
    np.testing.assert_array_equal(results[("fourier-position+codebook", 0, 2)].pred, alone.pred)
    assert method_and_readout("hierarchical-position+rbf") == ("hierarchical-position", "rbf")
    assert method_and_readout("nn-fourier") == ("nn-fourier", "linear")


def test_run_incremental_records_each_split_and_tests_every_condition(world, tmp_path, monkeypatch):
    """One order per condition by default: at the largest n every recording is tested once, and
    each row says which recordings trained it."""
    from sfaloc import paths
    from sfaloc.localization.experiment import run_incremental

    monkeypatch.setattr(paths, "DATA", tmp_path)
    n_rec = len(world.recordings)
    rows, _ = run_incremental(world, ["nn-fourier"], params=ModelParams(linear_dim=6, n_rows=4), profile="quick",
                              show_progress=False)
    last = [r for r in rows if r["n"] == n_rec - 1]
    assert sorted(r["test"] for r in last) == list(range(n_rec))
    for r in rows:
        train = [int(t) for t in r["train"].split()]
        assert len(train) == r["n"] and r["test"] not in train


def test_the_same_condition_control_tests_between_the_training_poses(world, tmp_path, monkeypatch):
    from sfaloc import paths
    from sfaloc.localization.experiment import same_condition_control

    monkeypatch.setattr(paths, "DATA", tmp_path)
    params = ModelParams(linear_dim=6, n_rows=4)
    ctl = same_condition_control(world, 2, params, profile="quick")
    assert len(ctl["unseen"]) == len(ctl["same"]) == len(ctl["splits"]) == 2
    assert [s["n"] for s in ctl["splits"]] == [1, 1]
    same = run_method("fourier-position", world, (0,), 0, params=replace(params, interleave=True), profile="quick")
    assert same.mean == ctl["same"][0]
    assert len(same.true) == len(world.recordings[0].poses[1::2])  # the odd frames only
    with pytest.raises(ValueError, match="also a training recording"):
        run_method("fourier-position", world, (0,), 0, params=params, profile="quick")


def test_an_underdetermined_fit_is_kept_as_a_fact_not_a_warning(world, tmp_path, monkeypatch, recwarn):
    # 150 inputs and ~100 training images: the first SFA step is underdetermined. The run says so in
    # its result (and a cached rerun, and another readout of the same model, say the same), no warning
    from dataclasses import replace as _replace

    from sfaloc import paths
    from sfaloc.localization.experiment import ModelParams, run_method, underdetermined_summary
    from sfaloc.sfa import UnderdeterminedWarning

    monkeypatch.setattr(paths, "DATA", tmp_path)
    p = ModelParams(linear_dim=6, n_rows=10, select=False)
    a = run_method("fourier-position", world, (0,), 1, p, profile="quick")
    b = run_method("fourier-position", world, (0,), 1, _replace(p, readout="knn"), profile="quick")
    c = run_method("fourier-position", world, (0,), 1, p, profile="quick")  # from the cache
    assert a.extra["underdetermined"] and a.extra["underdetermined"] == b.extra["underdetermined"] \
        == c.extra["underdetermined"]
    assert "samples of 150 input dimensions" in a.extra["underdetermined"][0]
    assert not [w for w in recwarn if issubclass(w.category, UnderdeterminedWarning)]
    text = underdetermined_summary({"x": a, "y": b})
    assert text.startswith("2 of 2 runs trained an underdetermined SFA step") and "n = 1" in text
    assert underdetermined_summary([]) == ""


def test_the_gradient_histograms_of_every_band_count_are_made_in_one_pass(world, monkeypatch):
    """The map's selection tries the descriptor at every band count of hog.BAND_CHOICES: asking
    for one makes all of them from one pass over the recording's gradients, each the same bits
    as made alone, and the other band counts are then made no more."""
    import sfaloc.localization.experiment as ex
    import sfaloc.localization.hog as hog

    monkeypatch.setattr(ex, "_FEATURES", {})
    passes, real = [], hog.hog_features_by_bands
    monkeypatch.setattr(hog, "hog_features_by_bands", lambda p, bands: passes.append(bands) or real(p, bands))
    params = ModelParams(normalise=True, hog_bands=6)
    first = ex.recording_inputs(world, 1, "hog", params)
    assert passes == [(6, 15, 30)]
    for b in hog.BAND_CHOICES:
        f = ex.recording_inputs(world, 1, "hog", replace(params, hog_bands=b))
        assert not f.flags.writeable
        assert f.tobytes() == ex.panorama_inputs(world.recordings[1].panoramas, "hog", replace(params, hog_bands=b)).tobytes()
    assert ex.recording_inputs(world, 1, "hog", params) is first and len(passes) == 1 + len(hog.BAND_CHOICES)
    ex.recording_inputs(world, 1, "hog", replace(params, hog_bands=12))  # another count: its own pass, with the choices
    assert passes[-1] == (12, 15, 6, 30)


def test_inputs_are_made_per_recording_when_a_run_first_needs_them(world, monkeypatch):
    """A run makes the features of its own recordings only, once per process; a dataset that
    differs in one recording shares the others' features and has that recording's made anew."""
    import sfaloc.localization.experiment as ex

    monkeypatch.setattr(ex, "_FEATURES", {})
    made, make = [], ex.panorama_inputs

    def counted(panoramas, kind, params):
        made.append(next(r for r, rec in enumerate(world.recordings) if rec.panoramas is panoramas))
        return make(panoramas, kind, params)

    monkeypatch.setattr(ex, "panorama_inputs", counted)
    params = ModelParams(linear_dim=6, n_rows=4)
    run_method("fourier-position", world, (0, 1), 2, params=params, use_cache=False)
    assert made == [0, 1, 2]  # the training recordings and the test recording, not the fourth
    run_method("fourier-concatenated", world, (1, 0), 2, params=params, use_cache=False)
    assert made == [0, 1, 2]  # made once, for every later run
    feats = ex.model_inputs(world, "fourier", params)  # every recording, in order
    assert made == [0, 1, 2, 3] and len(feats) == len(world.recordings)
    assert feats[0] is ex.recording_inputs(world, 0, "fourier", params) and not feats[0].flags.writeable
    np.testing.assert_array_equal(feats[3], make(world.recordings[3].panoramas, "fourier", params))

    noise = np.random.default_rng(0).integers(0, 256, world.recordings[2].panoramas.shape, dtype=np.uint8)
    monkeypatch.setattr(ex, "panorama_inputs", make)
    other = ex.model_inputs(with_test_images(world, 2, noise), "fourier", params)
    assert other[0] is feats[0] and other[3] is feats[3]  # the recordings both datasets share
    np.testing.assert_array_equal(other[2], make(noise, "fourier", params))
    assert not np.array_equal(other[2], feats[2])
    with pytest.raises(ValueError, match="unknown input kind 'colour'"):
        ex.model_inputs(world, "colour", params)


# A process that runs one split of fourier-position on the dataset at argv[1] (cache under its
# SFALOC_DATA), noting each model it fits in argv[2] and taking argv[3] s longer over it, and saves
# the test answers to argv[4]; argv[5]: the readout.
TWO_RUNS = """
import os, sys, time
from pathlib import Path

import sfaloc
import numpy as np
from sfaloc.localization import experiment
from sfaloc.world.dataset import load_dataset

real = experiment._fit_quietly
def noted(model, chunks):
    with open(sys.argv[2], "a") as fh:
        fh.write(f"{os.getpid()}\\n")
    print("fitting", flush=True)
    time.sleep(float(sys.argv[3]))
    return real(model, chunks)
experiment._fit_quietly = noted
path = Path(sys.argv[1])
ds = load_dataset(path.name, root=path.parent, check=False)
params = experiment.ModelParams(linear_dim=6, n_rows=4, readout=sys.argv[5], select=False)
res = experiment.run_method("fourier-position", ds, (0, 1), 2, params=params, profile="quick")
np.save(sys.argv[4], res.test_outputs)
"""


def test_two_processes_that_want_one_model_train_it_once(world, tmp_path):
    """The experiment cache computes an entry once: a second process (another notebook, a student
    copy) that wants the model a first one is training waits for it, says so, and reads it."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "SFALOC_DATA": str(tmp_path / "data")}
    fits = tmp_path / "fits.txt"

    def start(readout, extra_s, out):
        return subprocess.Popen([sys.executable, "-c", TWO_RUNS, str(world.path), str(fits), str(extra_s),
                                 str(tmp_path / out), readout], env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)

    first = start("linear", 3.0, "first.npy")
    assert first.stdout.readline().strip() == "fitting"  # it holds the model's lock now
    second = start("codebook", 0.0, "second.npy")  # another readout of the same model
    out2, err2 = second.communicate(timeout=300)
    out1, err1 = first.communicate(timeout=300)
    assert first.returncode == 0 and second.returncode == 0, err1 + err2
    assert fits.read_text().split() == [str(first.pid)]  # trained once, by the first
    assert f"waiting for process {first.pid}, which computes" in out2 and ".outputs.npz" in out2
    np.testing.assert_array_equal(np.load(tmp_path / "second.npy"), np.load(tmp_path / "first.npy"))
    cache = tmp_path / "data" / "cache" / "quick"
    assert len(list(cache.glob("*.model.npz"))) == 1 and not list(cache.glob(".*"))  # no lock left behind
