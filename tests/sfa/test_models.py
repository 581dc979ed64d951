"""Saving and loading models (sfaloc.sfa.models, sfaloc.sfa.base): round trips for every class,
files written by older code, and a clear error for every kind of bad file."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from sfaloc.sfa import FORMAT_VERSION, LinearSFA, ModelFileError, QuadraticSFA, TwoStepSFA, load_model
from sfaloc.sfa.hierarchy import HierarchicalSFA, HierarchyConfig
from sfaloc.sfa.models import MODEL_CLASSES

FORMAT1 = Path(__file__).parent / "data" / "format1"

# 4 x 16 panoramas: layer 1 fields 2x4 every 1x2 (wrapped) -> 3 x 8; layer 2 one node over all
TINY = HierarchyConfig(image_shape=(4, 16), fields=((2, 4), (3, 8)), strides=((1, 2), (1, 8)),
                       hidden_dim=3, node_dim=3, output_dim=2, noise_std=0.05)


def _smooth(rng, n=400, d=6):
    return np.cumsum(rng.standard_normal((n, d)), axis=0) @ rng.standard_normal((d, d))


def _fitted(name, rng):
    """(a fitted model of class ``name``, its input)."""
    if name == "HierarchicalSFA":
        t = np.linspace(0, 2 * np.pi, 60)
        pan = np.sin(t)[:, None, None] * np.arange(16) / 16 + 0.1 * rng.standard_normal((60, 4, 16))
        return HierarchicalSFA(TINY, seed=0).fit([pan[:30], pan[30:]]), pan
    x = _smooth(rng)
    m = {"LinearSFA": LinearSFA(3), "QuadraticSFA": QuadraticSFA(4),
         "TwoStepSFA": TwoStepSFA(linear_dim=4, output_dim=3)}[name]
    return m.fit([x[:250], x[250:]]), x


def test_every_model_class_is_registered():
    assert set(MODEL_CLASSES) == {"LinearSFA", "QuadraticSFA", "TwoStepSFA", "HierarchicalSFA"}
    assert all(cls.__name__ == name for name, cls in MODEL_CLASSES.items())


@pytest.mark.parametrize("name", sorted(MODEL_CLASSES))
def test_save_load_round_trip(name, rng, tmp_path):
    m, x = _fitted(name, rng)
    p = tmp_path / f"{name}.npz"
    m.save(p)
    with np.load(p, allow_pickle=False) as f:
        meta = json.loads(str(f["__meta__"]))
    assert meta["class"] == name and meta["format_version"] == FORMAT_VERSION
    m2 = load_model(p)
    assert type(m2) is type(m) and m2.output_dim == m.output_dim
    assert m2.input_dim_ == m.input_dim_
    np.testing.assert_array_equal(m2.transform(x), m.transform(x))
    np.testing.assert_array_equal(m2.delta_, m.delta_)
    np.testing.assert_array_equal(m2.eta_, m.eta_)
    # saving the loaded model writes the same bytes: nothing is lost or reinterpreted
    m2.save(tmp_path / "again.npz")
    assert (tmp_path / "again.npz").read_bytes() == p.read_bytes()


def test_linear_file_layout_is_pinned(rng, tmp_path):
    """The entries and metadata of a saved LinearSFA, as in format version 1. If this fails the
    format changed: bump FORMAT_VERSION and keep reading (or refusing) the old version."""
    assert FORMAT_VERSION == 1
    m = LinearSFA(2).fit(_smooth(rng))
    m.save(tmp_path / "m.npz")
    with np.load(tmp_path / "m.npz", allow_pickle=False) as f:
        assert sorted(f.files) == ["__meta__", "delta", "eta", "mean", "weights"]
        meta = json.loads(str(f["__meta__"]))
    assert meta == {"class": "LinearSFA", "format_version": 1, "input_dim": 6, "n_samples": 400,
                    "n_diff": 399, "rank": 6,
                    "params": {"batch_size": 8192, "output_dim": 2, "rank_threshold": 1e-10}}


@pytest.mark.parametrize("name", sorted(MODEL_CLASSES))
def test_files_written_by_the_old_code_load(name):
    """tests/sfa/data/format1: models saved by the code before the library's split (as in the
    experiment caches); they load and give the outputs they gave then."""
    expected = np.load(FORMAT1 / "expected.npz")
    m = load_model(FORMAT1 / f"{name}.npz")
    assert type(m).__name__ == name
    np.testing.assert_allclose(m.transform(expected[f"{name}/x"]), expected[f"{name}/y"],
                               rtol=1e-10, atol=1e-12)


# --------------------------------------------------------------------------------------------
# bad files: a ValueError whose one line names the file, says what is wrong and what to do
# --------------------------------------------------------------------------------------------
def _folder_state(folder: Path) -> dict:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def _refused(path: Path, *wrong: str) -> str:
    """load_model(path) raises a one-line ValueError naming the file and holding the phrases
    ``wrong`` outside the file's name; nothing is written."""
    before = _folder_state(path.parent)
    with pytest.raises(ValueError) as info:
        load_model(path)
    msg = str(info.value)
    assert isinstance(info.value, ModelFileError)
    assert str(path) in msg and "\n" not in msg
    rest = msg.replace(str(path), "")  # the phrases must not come from the path
    assert "again" in rest  # what to do: train and save it again
    for w in wrong:
        assert w in rest
    assert _folder_state(path.parent) == before
    return msg


def _good_file(rng, folder: Path) -> Path:
    p = folder / "good.npz"
    LinearSFA(2).fit(_smooth(rng)).save(p)
    return p


def test_truncated_file(rng, tmp_path):
    good = _good_file(rng, tmp_path).read_bytes()
    for n in (len(good) // 2, len(good) - 10, 2):
        bad = tmp_path / f"model-{n}.npz"
        bad.write_bytes(good[:n])
        _refused(bad, "truncated")


def test_file_that_is_not_npz(tmp_path):
    bad = tmp_path / "model.npz"
    bad.write_text("position,error\n1,2\n")
    _refused(bad, "not a saved sfaloc model", "not an .npz")
    npy = tmp_path / "model.npy"
    np.save(npy, np.zeros(3))
    _refused(npy, "not an .npz")


def test_empty_file(tmp_path):
    bad = tmp_path / "model.npz"
    bad.touch()
    _refused(bad, "empty")


def test_missing_file(tmp_path):
    missing = tmp_path / "model.npz"
    _refused(missing, "does not exist")
    assert not missing.exists()
    with pytest.raises(FileNotFoundError):  # also what callers of open() expect
        load_model(missing)


def test_npz_without_model_metadata(tmp_path):
    bad = tmp_path / "model.npz"
    np.savez(bad, features=np.zeros((3, 4)))
    _refused(bad, "not a saved sfaloc model", "__meta__")


def test_npz_of_unknown_model_class(tmp_path):
    bad = tmp_path / "model.npz"
    np.savez(bad, __meta__=np.array(json.dumps({"class": "GaussianProcess", "format_version": 1})))
    _refused(bad, "unknown class 'GaussianProcess'", "LinearSFA")


def test_npz_of_another_format_version(rng, tmp_path):
    p = _good_file(rng, tmp_path)
    with np.load(p, allow_pickle=False) as f:
        arrays = {k: f[k] for k in f.files}
    meta = json.loads(str(arrays.pop("__meta__")))
    bad = tmp_path / "model.npz"
    np.savez(bad, __meta__=np.array(json.dumps(dict(meta, format_version=FORMAT_VERSION + 1))), **arrays)
    _refused(bad, f"format version {FORMAT_VERSION + 1}", f"reads version {FORMAT_VERSION}")


def test_npz_with_damaged_metadata_or_missing_arrays(rng, tmp_path):
    bad = tmp_path / "model-a.npz"
    np.savez(bad, __meta__=np.array("{not json"))
    _refused(bad, "__meta__", "not JSON")
    p = _good_file(rng, tmp_path)
    with np.load(p, allow_pickle=False) as f:
        arrays = {k: f[k] for k in f.files if k != "weights"}
    part = tmp_path / "model-b.npz"
    np.savez(part, **arrays)
    _refused(part, "incomplete", "LinearSFA", "weights")
