"""The dataset store: real tiny Blender renders, manifest and checksums, resume, damage, bad input."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from sfaloc.world import dataset as dsmod
from sfaloc.world.dataset import DatasetError, DatasetSpec, generate_dataset, load_dataset, verify_dataset

TINY = DatasetSpec(seed=3, n_conditions=2, n_poses=3, resolution=96, spp=1)


@pytest.fixture
def data_root(tmp_path, monkeypatch):
    """Point every dataset folder at a temporary data/ root."""
    monkeypatch.setattr(dsmod, "dataset_dir", lambda name: tmp_path / name)
    return tmp_path


def _files(folder: Path) -> dict:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """One uninterrupted tiny dataset, rendered once for the module."""
    root = tmp_path_factory.mktemp("ref")
    mp = pytest.MonkeyPatch()
    mp.setattr(dsmod, "dataset_dir", lambda name: root / name)
    generate_dataset("tiny", TINY, show_progress=False)
    files = _files(root / "tiny")
    ds = load_dataset("tiny")
    mp.undo()
    return root / "tiny", files, ds


@pytest.mark.slow
def test_complete_dataset_layout_and_manifest(reference):
    folder, files, ds = reference
    m = json.loads(files["manifest.json"])
    assert m["spec"] == TINY.to_dict() and m["n_recordings"] == 2
    assert set(m["checksums"]) >= {"recording-00.npz", "recording-01.npz", "top_view.png"}
    assert m["packages"]["bpy"] and m["packages"]["numpy"] == np.__version__
    assert len(ds.recordings) == 2
    r = ds.recordings[0]
    assert r.panoramas.shape == (3, 60, 600) and r.panoramas.dtype == np.uint8
    assert r.panoramas_rgb.shape == (3, 60, 600, 3)
    assert r.poses.shape == (3, 3) and np.array_equal(r.odometry, r.poses)
    assert r.omni(0).shape == (96, 96, 3)
    # Different conditions give different images of the same place.
    assert np.abs(ds.recordings[0].panoramas.astype(int) - ds.recordings[1].panoramas).mean() > 1.0
    assert ds.recordings[0].condition != ds.recordings[1].condition


@pytest.mark.slow
def test_deterministic_and_resume_is_bit_identical(reference, data_root):
    _, ref_files, _ = reference
    generate_dataset("tiny", TINY, max_new_frames=2, show_progress=False)  # "interrupted" after 2 frames
    assert not (data_root / "tiny" / "manifest.json").exists()
    assert verify_dataset("tiny")  # incomplete is reported, not silently usable
    with pytest.raises(DatasetError):
        load_dataset("tiny")
    generate_dataset("tiny", TINY, show_progress=False)  # resume
    assert _files(data_root / "tiny") == ref_files


@pytest.mark.slow
def test_damaged_file_is_detected_and_redone(reference, data_root):
    _, ref_files, _ = reference
    generate_dataset("tiny", TINY, show_progress=False)
    png = data_root / "tiny" / "omni" / "c01" / "f001.png"
    png.write_bytes(png.read_bytes()[:100])  # truncated
    npz = data_root / "tiny" / "recording-00.npz"
    npz.write_bytes(npz.read_bytes()[:-10] + b"0123456789")  # damaged
    problems = verify_dataset("tiny")
    assert any("recording-00.npz" in p for p in problems)
    with pytest.raises(DatasetError, match="not usable"):
        load_dataset("tiny")
    generate_dataset("tiny", TINY, show_progress=False)
    assert _files(data_root / "tiny") == ref_files


@pytest.mark.slow
def test_other_dataset_in_folder_is_refused_untouched(reference, data_root):
    generate_dataset("tiny", TINY, show_progress=False)
    before = _files(data_root / "tiny")
    other = DatasetSpec(**{**TINY.to_dict(), "n_poses": 4})
    with pytest.raises(DatasetError, match="different dataset.*n_poses"):
        generate_dataset("tiny", other, show_progress=False)
    assert _files(data_root / "tiny") == before


@pytest.mark.parametrize("change, match", [
    ({"n_conditions": 0}, "n_conditions"), ({"n_poses": -1}, "n_poses"), ({"spp": 0}, "spp"),
    ({"resolution": 40}, "too small"), ({"shape": "spiral"}, "shape"), ({"odometry_noise": -1.0}, "odometry_noise"),
])
def test_bad_spec_rejected_writing_nothing(data_root, change, match):
    spec = DatasetSpec(**{**TINY.to_dict(), **change})
    with pytest.raises(ValueError, match=match):
        generate_dataset("bad", spec, show_progress=False)
    assert not (data_root / "bad").exists()


def _cli(*args, env=None):
    return subprocess.run([sys.executable, "-m", "sfaloc.world.dataset", *args], capture_output=True, text=True,
                          env={**os.environ, **(env or {})})


@pytest.mark.parametrize("dataset, match", [
    ({"n_conditions": 0}, "n_conditions"), ({"resolution": 50}, "too small"), ({"n_conditions": True}, "n_conditions"),
])
def test_cli_bad_profile_values_clear_error_nonzero_exit(tmp_path, dataset, match):
    import yaml

    (tmp_path / "params").mkdir()
    (tmp_path / "params" / "mine.yaml").write_text(yaml.safe_dump({"dataset": {"name": "x", **dataset}}))
    proc = _cli("--profile", "mine", env={"SFALOC_PARAMS": str(tmp_path / "params"), "SFALOC_DATA": str(tmp_path / "data")})
    assert proc.returncode == 2 and match in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "data").exists()


def test_cli_unknown_profile_and_dataset():
    proc = _cli("--profile", "huge")
    assert proc.returncode == 2 and "unknown profile" in proc.stderr
    proc = _cli("--profile", "quick", "--dataset", "nowhere")
    assert proc.returncode == 2 and "declares no dataset 'nowhere'" in proc.stderr


def test_cli_help_explains_options():
    proc = _cli("--help")
    assert proc.returncode == 0
    for opt in ("--profile", "--dataset", "--all", "--overwrite", "--verify"):
        assert opt in proc.stdout


@pytest.mark.slow
def test_killed_render_leaves_nothing_that_looks_complete(tmp_path, monkeypatch):
    """SIGKILL mid-render (no chance to clean up): no manifest, only journalled frames count."""
    import yaml

    (tmp_path / "params").mkdir()
    name = "killed"
    spec = {"name": name, "seed": 3, "n_conditions": 2, "n_poses": 40, "resolution": 96, "spp": 1}
    (tmp_path / "params" / "mine.yaml").write_text(yaml.safe_dump({"dataset": spec}))
    folder = tmp_path / "data" / name
    monkeypatch.setattr(dsmod, "dataset_dir", lambda n: tmp_path / "data" / n)
    proc = subprocess.Popen([sys.executable, "-m", "sfaloc.world.dataset", "--profile", "mine"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            env={**os.environ, "SFALOC_PARAMS": str(tmp_path / "params"),
                                 "SFALOC_DATA": str(tmp_path / "data")})
    try:
        deadline = time.time() + 120
        journal = folder / "omni" / "c00" / "frames.json"
        while time.time() < deadline and not (journal.exists() and len(json.loads(journal.read_text() or "{}")) >= 3):
            time.sleep(0.05)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        assert not (folder / "manifest.json").exists()
        assert verify_dataset(name)
        valid = dsmod._valid_frames(folder / "omni" / "c00")
        assert len(valid) >= 3
        # No temporary file is mistaken for a frame: only journalled frames count.
        assert all(not p.name.startswith(".") or ".tmp" in p.name for p in (folder / "omni" / "c00").iterdir())
    finally:
        if proc.poll() is None:
            proc.kill()


@pytest.mark.slow
def test_assembly_change_reassembles_without_rendering(reference, data_root, monkeypatch):
    generate_dataset("tiny", TINY, show_progress=False)
    frames = sorted((data_root / "tiny" / "omni").rglob("f*.png"))
    stamps = [p.stat().st_mtime_ns for p in frames]
    monkeypatch.setattr(dsmod, "assembly_hash", lambda: "changed")
    assert any("assembled by a different version" in p for p in verify_dataset("tiny"))

    def no_render(*a, **k):
        raise AssertionError("frames were rendered again")

    import sfaloc.world.render
    monkeypatch.setattr(sfaloc.world.render, "Renderer", no_render)
    generate_dataset("tiny", TINY, show_progress=False)
    assert verify_dataset("tiny") == []
    assert [p.stat().st_mtime_ns for p in frames] == stamps


@pytest.mark.slow
def test_a_damaged_view_is_reported_and_rendered_again(reference, data_root):
    """verify checks the rendered views too (against their journals), and a rerun restores them."""
    _, ref_files, _ = reference
    generate_dataset("tiny", TINY, show_progress=False)
    view = data_root / "tiny" / "omni" / "c00" / "f002.png"
    view.write_bytes(view.read_bytes()[:-8] + b"garbage!")  # same size, other bytes
    (data_root / "tiny" / "omni" / "c01" / "f000.png").unlink()
    problems = verify_dataset("tiny")
    assert any("omni/c00" in p and "f002.png" in p for p in problems)
    assert any("omni/c01" in p and "f000.png" in p for p in problems)
    generate_dataset("tiny", TINY, show_progress=False)
    assert not verify_dataset("tiny") and _files(data_root / "tiny") == ref_files


@pytest.mark.parametrize("change, match", [
    ({"n_conditions": True}, "n_conditions"), ({"resolution": 128.0}, "resolution"),
    ({"resolution": 1_000_000}, "at most 2048"), ({"seed": -1}, "seed"), ({"seed": "0"}, "seed"),
    ({"odometry_noise": "0.1"}, "odometry_noise"), ({"camera_height": None}, "camera_height"),
])
def test_wrongly_typed_spec_rejected_writing_nothing(data_root, change, match):
    spec = DatasetSpec(**{**TINY.to_dict(), **change})
    with pytest.raises(ValueError, match=match):
        generate_dataset("bad", spec, show_progress=False)
    assert not (data_root / "bad").exists()
