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

from conftest import SESSION_SMALL  # tests/conftest.py: the session's small world
from sfaloc.world.dataset import DatasetError, DatasetSpec, generate_dataset, load_dataset, store, verify_dataset

TINY = DatasetSpec(seed=3, n_conditions=2, n_poses=3, resolution=96, spp=1)


@pytest.fixture
def data_root(tmp_path):
    """A temporary data folder (passed as ``root=``)."""
    return tmp_path


def _files(folder: Path) -> dict:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def _copy_of(reference, data_root: Path) -> Path:
    """A copy of the module's complete tiny dataset in ``data_root`` (what a finished render there
    leaves: test_deterministic_and_resume_is_bit_identical), for a test to change."""
    import shutil

    return shutil.copytree(reference[0], data_root / "tiny")


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """One uninterrupted tiny dataset, rendered once for the module."""
    root = tmp_path_factory.mktemp("ref")
    generate_dataset("tiny", TINY, show_progress=False, root=root)
    return root / "tiny", _files(root / "tiny"), load_dataset("tiny", root=root)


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


def test_every_recording_and_every_extra_call_has_its_own_sampling_seed():
    from sfaloc.world.dataset.views import sampling_seed

    parts = [f"recording {c}" for c in range(50)] + [f"extra {k}" for k in ("a1", "b2")]
    seeds = [sampling_seed(3, p) for p in parts]
    assert len(set(seeds)) == len(seeds) and all(0 <= s < 2 ** 31 for s in seeds)
    assert seeds == [sampling_seed(3, p) for p in parts]  # the same on every run
    assert sampling_seed(4, "recording 0") != seeds[0]  # another world, other noise


@pytest.mark.slow
def test_a_view_rendered_again_at_a_recorded_pose_does_not_share_its_noise(reference):
    """The same frame under the same condition, rendered as another recording, is the same scene
    with other sampling noise; the recording's own seed gives it back exactly (extra views:
    test_extra_views_under_a_recording_or_any_condition)."""
    import cv2

    from sfaloc.world.dataset.spec import make_plan
    from sfaloc.world.dataset.views import render_frames, spec_renderer

    folder, files, ds = reference
    recorded = ds.recordings[0].omni(1)
    scene, routes, conditions, _ = make_plan(TINY)
    with spec_renderer(TINY, scene, 1) as r:
        (_, own), = render_frames(r, 0, conditions[0], routes[0], [1])
        (_, as_other), = render_frames(r, 1, conditions[0], routes[0], [1])
    assert own == files["omni/c00/f001.png"]
    other = cv2.imdecode(np.frombuffer(as_other, np.uint8), cv2.IMREAD_COLOR)[..., ::-1]
    assert other.tobytes() != recorded.tobytes()
    assert np.abs(other.astype(float) - recorded).mean() < 4.0


@pytest.mark.slow
def test_deterministic_and_resume_is_bit_identical(reference, data_root):
    _, ref_files, _ = reference
    generate_dataset("tiny", TINY, max_new_frames=2, show_progress=False, root=data_root)  # "interrupted" after 2 frames
    assert not (data_root / "tiny" / "manifest.json").exists()
    assert verify_dataset("tiny", root=data_root)  # incomplete is reported, not silently usable
    with pytest.raises(DatasetError):
        load_dataset("tiny", root=data_root)
    generate_dataset("tiny", TINY, show_progress=False, root=data_root)  # resume
    assert _files(data_root / "tiny") == ref_files


@pytest.mark.slow
def test_damaged_file_is_detected_and_redone(reference, data_root):
    _, ref_files, _ = reference
    _copy_of(reference, data_root)
    png = data_root / "tiny" / "omni" / "c01" / "f001.png"
    png.write_bytes(png.read_bytes()[:100])  # truncated
    npz = data_root / "tiny" / "recording-00.npz"
    npz.write_bytes(npz.read_bytes()[:-10] + b"0123456789")  # damaged
    problems = verify_dataset("tiny", root=data_root)
    assert any("recording-00.npz" in p for p in problems)
    with pytest.raises(DatasetError, match="not usable"):
        load_dataset("tiny", root=data_root)
    generate_dataset("tiny", TINY, show_progress=False, root=data_root)
    assert _files(data_root / "tiny") == ref_files


@pytest.mark.slow
def test_other_dataset_in_folder_is_refused_untouched(reference, data_root):
    _copy_of(reference, data_root)
    before = _files(data_root / "tiny")
    other = DatasetSpec(**{**TINY.to_dict(), "n_poses": 4})
    with pytest.raises(DatasetError, match="different dataset.*n_poses"):
        generate_dataset("tiny", other, show_progress=False, root=data_root)
    assert _files(data_root / "tiny") == before


def test_overwrite_never_deletes_what_is_not_a_dataset(data_root):
    # a folder of the dataset's name that holds no dataset record (someone's own files, the
    # experiment cache) is refused with --overwrite too, and left as it was; "cache" names no dataset
    foreign = data_root / "tiny"
    (foreign / "models").mkdir(parents=True)
    (foreign / "models" / "mine.npz").write_bytes(b"keep me")
    with pytest.raises(DatasetError, match="holds no dataset.*not replaced even with --overwrite"):
        generate_dataset("tiny", TINY, overwrite=True, show_progress=False, root=data_root)
    assert (foreign / "models" / "mine.npz").read_bytes() == b"keep me"
    with pytest.raises(ValueError, match="'cache' cannot name a dataset.*experiment cache"):
        generate_dataset("cache", TINY, overwrite=True, show_progress=False, root=data_root)


@pytest.mark.parametrize("change, match", [
    ({"n_conditions": 0}, "n_conditions"), ({"n_poses": -1}, "n_poses"), ({"spp": 0}, "spp"),
    ({"resolution": 40}, "too small"), ({"shape": "spiral"}, "shape"), ({"odometry_noise": -1.0}, "odometry_noise"),
    ({"route_noise": 2.0}, "route_noise must be in"), ({"route_noise": "wide"}, "route_noise must be a number"),
    ({"conditions": "year", "year": {"timezone": "Nowhere/Land"}}, "unknown time zone"),
    ({"conditions": "year", "year": {"latitude": -91}}, "latitude must be"),
    ({"conditions": "year", "year": {"start": "2019-13-01"}}, "is not a date"),
    ({"conditions": "year", "year": {"sky": "hail"}}, "unknown sky 'hail'"),
    ({"conditions": "year", "year": {"latitude": 78.2, "longitude": 15.6}}, "the sun stays below"),
    ({"year": "everywhere"}, "year must be a mapping"),
])
def test_bad_spec_rejected_writing_nothing(data_root, change, match):
    spec = DatasetSpec(**{**TINY.to_dict(), **change})
    with pytest.raises(ValueError, match=match):
        generate_dataset("bad", spec, show_progress=False, root=data_root)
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
@pytest.mark.blender
def test_killed_render_leaves_nothing_that_looks_complete(tmp_path, monkeypatch):
    """SIGKILL mid-render (no chance to clean up): no manifest, only journalled frames count."""
    import yaml

    (tmp_path / "params").mkdir()
    name = "killed"
    spec = {"name": name, "seed": 3, "n_conditions": 2, "n_poses": 40, "resolution": 96, "spp": 1}
    (tmp_path / "params" / "mine.yaml").write_text(yaml.safe_dump({"dataset": spec}))
    folder = tmp_path / "data" / name
    proc = subprocess.Popen([sys.executable, "-m", "sfaloc.world.dataset", "--profile", "mine"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            env={**os.environ, "SFALOC_PARAMS": str(tmp_path / "params"),
                                 "SFALOC_DATA": str(tmp_path / "data"),
                                 "TMPDIR": str(tmp_path)})  # a SIGKILL leaves Blender's folder: not in /tmp
    try:
        deadline = time.time() + 120
        journal = folder / "omni" / "c00" / "frames.json"
        while time.time() < deadline and not (journal.exists() and len(json.loads(journal.read_text() or "{}")) >= 3):
            time.sleep(0.05)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        assert not (folder / "manifest.json").exists()
        assert verify_dataset(name, root=tmp_path / "data")
        valid = store.valid_frames(folder / "omni" / "c00")
        assert len(valid) >= 3
        # No temporary file is mistaken for a frame: only journalled frames count.
        assert all(not p.name.startswith(".") or ".tmp" in p.name for p in (folder / "omni" / "c00").iterdir())
    finally:
        if proc.poll() is None:
            proc.kill()


@pytest.mark.slow
def test_assembly_change_reassembles_without_rendering(reference, data_root, monkeypatch):
    _copy_of(reference, data_root)
    frames = sorted((data_root / "tiny" / "omni").rglob("f*.png"))
    stamps = [p.stat().st_mtime_ns for p in frames]
    from sfaloc.world.dataset import assemble

    for module in (store, assemble):  # as if the assembling code had changed what it does
        monkeypatch.setattr(module, "assembly_identity", lambda: "changed")
    assert any("assembled by a different version" in p for p in verify_dataset("tiny", root=data_root))

    def no_render(*a, **k):
        raise AssertionError("frames were rendered again")

    import sfaloc.world.render
    monkeypatch.setattr(sfaloc.world.render, "Renderer", no_render)
    generate_dataset("tiny", TINY, show_progress=False, root=data_root)
    assert verify_dataset("tiny", root=data_root) == []
    assert [p.stat().st_mtime_ns for p in frames] == stamps


@pytest.mark.slow
def test_a_damaged_view_is_reported_and_rendered_again(reference, data_root):
    """verify checks the rendered views too (against their journals), and a rerun restores them."""
    _, ref_files, _ = reference
    _copy_of(reference, data_root)
    view = data_root / "tiny" / "omni" / "c00" / "f002.png"
    view.write_bytes(view.read_bytes()[:-8] + b"garbage!")  # same size, other bytes
    (data_root / "tiny" / "omni" / "c01" / "f000.png").unlink()
    problems = verify_dataset("tiny", root=data_root)
    assert any("omni/c00" in p and "f002.png" in p for p in problems)
    assert any("omni/c01" in p and "f000.png" in p for p in problems)
    generate_dataset("tiny", TINY, show_progress=False, root=data_root)
    assert not verify_dataset("tiny", root=data_root) and _files(data_root / "tiny") == ref_files


@pytest.mark.parametrize("change, match", [
    ({"n_conditions": True}, "n_conditions"), ({"resolution": 128.0}, "resolution"),
    ({"resolution": 1_000_000}, "at most 2048"), ({"seed": -1}, "seed"), ({"seed": "0"}, "seed"),
    ({"odometry_noise": "0.1"}, "odometry_noise"), ({"camera_height": None}, "camera_height"),
])
def test_wrongly_typed_spec_rejected_writing_nothing(data_root, change, match):
    spec = DatasetSpec(**{**TINY.to_dict(), **change})
    with pytest.raises(ValueError, match=match):
        generate_dataset("bad", spec, show_progress=False, root=data_root)
    assert not (data_root / "bad").exists()


# --- identity: what a folder holds, and what makes it stale ---------------------------------
@pytest.mark.slow
def test_a_legacy_record_of_known_code_is_this_render_version(reference, data_root, capsys, monkeypatch):
    """A dataset made before render versions were recorded (a source hash instead) is read as the
    version whose pixels that code made (1): while this code rendered version 1, no render and
    spec.json brought to today's form; since the renderer is at a later version, stale."""
    import shutil

    import sfaloc.world.render
    from sfaloc.world.dataset.spec import LEGACY_RENDER_VERSIONS, identity

    folder, ref_files, _ = reference
    shutil.copytree(folder, data_root / "tiny")
    legacy_hash = next(h for h, v in LEGACY_RENDER_VERSIONS.items() if v == 1)
    manifest = json.loads((data_root / "tiny" / "manifest.json").read_text())
    del manifest["render_version"]
    (data_root / "tiny" / "manifest.json").write_text(json.dumps({**manifest, "code_hash": legacy_hash}))
    today = sfaloc.world.render.RENDER_VERSION
    assert today > 1 and any(f"renderer version 1, this code renders version {today}" in p
                             for p in verify_dataset("tiny", root=data_root))
    monkeypatch.setattr(sfaloc.world.render, "RENDER_VERSION", 1)  # the code of version 1's days
    legacy = {k: v for k, v in identity(TINY).items() if k != "render_version"}
    legacy["code_hash"] = legacy_hash
    (data_root / "tiny" / "spec.json").write_text(json.dumps(legacy))
    assert verify_dataset("tiny", root=data_root) == []
    frames = sorted((data_root / "tiny" / "omni").rglob("f*.png"))
    stamps = [p.stat().st_mtime_ns for p in frames]
    generate_dataset("tiny", TINY, show_progress=False, root=data_root)
    assert [p.stat().st_mtime_ns for p in frames] == stamps
    assert json.loads((data_root / "tiny" / "spec.json").read_text()) == identity(TINY)
    # an unknown source hash is not trusted: the dataset is stale, and rendered again
    legacy["code_hash"] = "0" * 64
    (data_root / "tiny" / "spec.json").write_text(json.dumps(legacy))
    generate_dataset("tiny", TINY, show_progress=False, root=data_root)  # rendered again
    assert "renderer version unknown" in capsys.readouterr().out
    assert json.loads((data_root / "tiny" / "spec.json").read_text()) == identity(TINY)


@pytest.mark.slow
def test_a_render_version_bump_makes_a_dataset_stale(reference, data_root, monkeypatch, capsys):
    """Same parameters, another renderer version: reported stale, and rendered again without being
    asked (nothing can use it), saying why; the parameters are not blamed."""
    import shutil

    import sfaloc.world.render

    folder, _, _ = reference
    shutil.copytree(folder, data_root / "tiny")
    version = sfaloc.world.render.RENDER_VERSION + 1
    monkeypatch.setattr(sfaloc.world.render, "RENDER_VERSION", version)
    problems = verify_dataset("tiny", root=data_root)
    assert any("renderer version" in p and "stale" in p for p in problems), problems
    generate_dataset("tiny", TINY, show_progress=False, root=data_root)
    said = capsys.readouterr().out.splitlines()[0]
    assert said == (f"tiny: rendered by renderer version {version - 1}, this code renders version {version}: "
                    "rendering it again")
    assert verify_dataset("tiny", root=data_root) == []
    assert json.loads((data_root / "tiny" / "spec.json").read_text())["render_version"] == version


@pytest.mark.slow
def test_a_parameter_change_is_blamed_on_the_parameters_not_the_code(reference, data_root):
    import shutil

    folder, _, _ = reference
    shutil.copytree(folder, data_root / "tiny")
    other = DatasetSpec(**{**TINY.to_dict(), "spp": 2})
    with pytest.raises(DatasetError) as err:
        generate_dataset("tiny", other, show_progress=False, root=data_root)
    msg = str(err.value)
    assert "spp: 1 there, 2 asked" in msg and "version" not in msg and "code" not in msg


def test_the_session_worlds_are_the_quick_profiles_and_never_data_itself(world, year_world):
    """The unit tests train on the quick profile's own world and year (tests/conftest.py), which `make
    test` renders into data/ for the notebooks too; the tests read a copy, since they write beside it."""
    from sfaloc import paths
    from sfaloc.world.dataset.spec import profile_spec

    assert (world.path.name, world.spec) == profile_spec("quick")
    assert (year_world.path.name, year_world.spec) == profile_spec("quick", "quick-year")
    for ds in (world, year_world):
        assert ds.path.resolve() != (paths.DATA / ds.path.name).resolve() and paths.DATA not in ds.path.resolve().parents


@pytest.mark.slow
def test_a_comment_edit_in_every_module_re_renders_nothing_and_keeps_the_cache(world, tmp_path):
    """Edit a comment and the first docstring of every module of the package (in a copy of src/),
    then, in a fresh process on that copy: the session dataset is valid, generating it renders
    nothing, and the cached experiment result is found (nothing is trained again)."""
    import shutil

    from sfaloc.localization.experiment import ModelParams, run_method
    from sfaloc import paths

    params = ModelParams(linear_dim=6, n_rows=4)
    mp = pytest.MonkeyPatch()
    mp.setattr(paths, "DATA", world.path.parent)  # the cache goes beside the session world
    try:
        first = run_method("fourier-position", world, (0, 1), 2, params=params, profile="quick", use_cache=True)
    finally:
        mp.undo()
    src = tmp_path / "src"
    shutil.copytree(paths.ROOT / "src" / "sfaloc", src / "sfaloc", ignore=shutil.ignore_patterns("__pycache__"))
    edited = 0
    for f in sorted((src / "sfaloc").rglob("*.py")):
        text = f.read_text()
        if text.startswith('"""'):
            text = '"""Edited. ' + text[3:]
        f.write_text(text + "\n# an edited comment\n")
        edited += 1
    assert edited > 25
    script = f"""
import sys, json
import numpy as np
import sfaloc
assert sfaloc.__file__.startswith({str(src)!r}), sfaloc.__file__
from sfaloc.world.dataset import DatasetSpec, generate_dataset, load_dataset, verify_dataset
import sfaloc.world.render as render
import sfaloc.localization.experiment as ex
root = {str(world.path.parent)!r}
name = {world.path.name!r}
assert verify_dataset(name, root=root) == [], verify_dataset(name, root=root)
def no(*a, **k):
    raise SystemExit("rendered or trained again")
render.Renderer = no
ex._fit_predict = no
spec = DatasetSpec(**{json.dumps(world.spec.to_dict())})
generate_dataset(name, spec, root=root, show_progress=False)
ds = load_dataset(name, root=root)
res = ex.run_method("fourier-position", ds, (0, 1), 2, params=ex.ModelParams(linear_dim=6, n_rows=4),
                    profile="quick", use_cache=True)
np.save(sys.argv[1], res.pred)
print("OK")
"""
    out = tmp_path / "pred.npy"
    env = {**os.environ, "PYTHONPATH": str(src), "SFALOC_DATA": str(world.path.parent),
           "SFALOC_PARAMS": str(paths.PARAMS)}
    proc = subprocess.run([sys.executable, "-c", script, str(out)], capture_output=True, text=True, env=env,
                          cwd=tmp_path)
    assert proc.returncode == 0 and "OK" in proc.stdout, proc.stdout + proc.stderr
    np.testing.assert_array_equal(np.load(out), first.pred)


# --- the battery: bad input at the dataset's doors -------------------------------------------
def test_a_file_where_the_dataset_folder_belongs(data_root):
    (data_root / "tiny").write_text("not a folder")
    with pytest.raises(DatasetError, match="is a file"):
        generate_dataset("tiny", TINY, show_progress=False, root=data_root)
    assert (data_root / "tiny").read_text() == "not a folder"
    assert "is a file" in verify_dataset("tiny", root=data_root)[0]


def test_a_file_where_the_data_folder_belongs(tmp_path):
    (tmp_path / "data").write_text("not a folder")
    with pytest.raises(DatasetError, match="is a file where a folder belongs"):
        generate_dataset("tiny", TINY, show_progress=False, root=tmp_path / "data")
    assert (tmp_path / "data").read_text() == "not a folder"


def test_an_unwritable_data_folder(data_root, monkeypatch):
    # Tests run as root in CI, where chmod does not stop a write: the refusal is simulated.
    from pathlib import Path as P

    def refuse(self, *a, **k):
        raise PermissionError(13, "Permission denied", str(self))

    monkeypatch.setattr(P, "mkdir", refuse)
    with pytest.raises(DatasetError, match="permission denied.*SFALOC_DATA"):
        generate_dataset("tiny", TINY, show_progress=False, root=data_root)


@pytest.mark.parametrize("name", ["", ".hidden", "a/b", "..", None, 3])
def test_bad_dataset_names(data_root, name):
    with pytest.raises(ValueError, match="plain folder name"):
        generate_dataset(name, TINY, show_progress=False, root=data_root)
    assert list(data_root.iterdir()) == []


@pytest.mark.parametrize("threads", [0, -1, 1.5, True, "2"])
def test_bad_thread_counts(data_root, threads):
    with pytest.raises(ValueError, match="threads"):
        generate_dataset("tiny", TINY, threads=threads, show_progress=False, root=data_root)
    assert list(data_root.iterdir()) == []


def _profile(tmp_path, text):
    (tmp_path / "params").mkdir(exist_ok=True)
    (tmp_path / "params" / "mine.yaml").write_text(text)
    return {"SFALOC_PARAMS": str(tmp_path / "params"), "SFALOC_DATA": str(tmp_path / "data")}


@pytest.mark.parametrize("text, match", [
    ("dataset: {name: x, seed: 1\n", "not valid YAML at line"),
    ("- a\n- b\n", "expected a mapping of sections"),
    ("dataset: 3\n", "section 'dataset' must be a mapping"),
    ("datasets: {a: {seed: 1}}\n", "has no `dataset:` section"),
    ("dataset: {seed: 1}\n", "dataset: name: a dataset name must be a plain folder name"),
    ("dataset: {name: ../x}\n", "dataset: name: a dataset name must be a plain folder name"),
    ("dataset: {name: x, colour: red}\n", "unknown dataset parameter(s) colour"),
    ("dataset: {name: x}\n99-nothing: {a: 1}\n", "names no notebook"),
    ("dataset: {name: x}\nanalysis: {margin: 1}\n", "analysis: unknown key(s) 'margin'"),
    ("dataset: {name: x}\nmodel: {width: 3}\n", "model: unknown key(s) 'width'"),
    ("dataset: {name: x}\nmodel: {linear_dim: 0}\n", "linear_dim: 0: sizes must be positive integers"),
    ("dataset: {name: x}\nanalysis: {equivalence_margin_m: -1}\n", "equivalence_margin_m must be a number of metres > 0"),
    ("common: {dataset: x}\ndataset: {name: x}\n", "'common' is gone"),
    ("dataset: {name: x}\ndatasets: {x: {seed: 2}}\n", "used twice"),
    ("dataset: {name: x, seed: 1.5}\n", "seed must be a non-negative integer"),
    ("dataset: {name: x, odometry_noise: lots}\n", "odometry_noise must be a number"),
    ("dataset: {name: x, camera_height: null}\n", "camera_height must be a number"),
    ("dataset: {name: x, resolution: 1000000}\n", "at most 2048"),
    ("dataset: {name: x, conditions: year, year: {timezone: Mars/Olympus}}\n", "unknown time zone 'Mars/Olympus'"),
    ("dataset: {name: x, conditions: year, year: {latitude: 120}}\n", "latitude must be a number of degrees"),
    ("dataset: {name: x, conditions: year, year: {start: 2019-02-30}}\n", "date or time that does not exist"),
    ("dataset: {name: x, conditions: year, year: {start: March}}\n", "year start 'March' is not a date"),
    ("dataset: {name: x, conditions: year, year: {sky: drizzle}}\n", "unknown sky 'drizzle'"),
    ("dataset: {name: x, conditions: year, n_conditions: 12, year: {latitude: 78.2}}\n", "the sun stays below 5 deg"),
])
def test_cli_bad_profiles(tmp_path, text, match):
    proc = _cli("--profile", "mine", env=_profile(tmp_path, text))
    err = proc.stderr.strip()
    assert proc.returncode == 2 and err.startswith("error: ") and match in err, err
    assert "Traceback" not in err and len(err.splitlines()) == 1
    assert not (tmp_path / "data").exists()


def test_cli_refuses_dataset_with_all(tmp_path):
    proc = _cli("--profile", "mine", "--all", "--dataset", "x", env=_profile(tmp_path, "dataset: {name: x}\n"))
    assert proc.returncode == 2 and "not both" in proc.stderr and not (tmp_path / "data").exists()


def test_cli_a_file_where_data_belongs(tmp_path):
    env = _profile(tmp_path, "dataset: {name: x, n_conditions: 1, n_poses: 3, resolution: 96, spp: 1}\n")
    (tmp_path / "data").write_text("a file")
    proc = _cli("--profile", "mine", env=env)
    assert proc.returncode == 2 and "is a file where a folder belongs" in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr and (tmp_path / "data").read_text() == "a file"


def test_cli_verify_of_a_missing_dataset(tmp_path):
    proc = _cli("--profile", "mine", "--verify", env=_profile(tmp_path, "dataset: {name: x}\n"))
    assert proc.returncode == 1 and "manifest.json missing" in proc.stderr and "NOT OK" in proc.stdout
    assert not (tmp_path / "data").exists()


@pytest.mark.slow
@pytest.mark.blender
@pytest.mark.parametrize("sig, status, words", [(signal.SIGTERM, 143, "stopped by SIGTERM"),
                                                (signal.SIGINT, 130, "interrupted (Ctrl-C)")])
def test_sigterm_mid_render_cleans_up_and_the_next_run_resumes(small_world, tmp_path, sig, status, words):
    """A CI cancel or `timeout` sends SIGTERM, a user Ctrl-C (SIGINT): the CLI stops with 143 or
    130 and one line, the renderer's and Blender's temporary folders are gone, the finished views
    stay journalled, and the next run completes the dataset byte-identical to an uninterrupted one
    (the session's small world, rendered in-process: tests/conftest.py)."""
    spec = "dataset: {name: small, " + ", ".join(f"{k}: {v}" for k, v in SESSION_SMALL.items()) + "}\n"
    assert small_world.spec == DatasetSpec(**SESSION_SMALL)
    env = {**_profile(tmp_path, spec), "TMPDIR": str(tmp_path / "tmp")}
    (tmp_path / "tmp").mkdir()
    folder = tmp_path / "data" / "small"
    proc = subprocess.Popen([sys.executable, "-m", "sfaloc.world.dataset", "--profile", "mine"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, **env})
    journal = folder / "omni" / "c00" / "frames.json"
    deadline = time.time() + 120
    while time.time() < deadline and not (journal.exists() and len(json.loads(journal.read_text() or "{}")) >= 2):
        time.sleep(0.05)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == status and words in err and "Traceback" not in err, err
    assert list((tmp_path / "tmp").iterdir()) == []  # no sfaloc-render-*, no Blender folder inside
    assert not (folder / "manifest.json").exists()
    assert [p.name for p in folder.rglob(".*")] == []  # no temp file of an interrupted write
    done = _cli("--profile", "mine", env=env)
    assert done.returncode == 0, done.stderr
    assert _files(folder) == _files(small_world.path)


def test_the_source_hash_is_provenance_only():
    from sfaloc.world.dataset.spec import provenance_note, world_source_hash

    assert provenance_note({"source_hash": world_source_hash()}) is None
    assert provenance_note({}) is None  # made before the hash was recorded
    note = provenance_note({"source_hash": "0" * 64})
    assert note.startswith("note: ") and "provenance only" in note and "valid" in note


@pytest.mark.slow
def test_cli_verify_notes_other_source_but_passes(reference, tmp_path):
    import shutil

    folder, _, _ = reference
    shutil.copytree(folder, tmp_path / "data" / "tiny")
    m = json.loads((folder / "manifest.json").read_text())
    (tmp_path / "data" / "tiny" / "manifest.json").write_text(json.dumps({**m, "source_hash": "0" * 64}))
    text = "dataset: {name: tiny, seed: 3, n_conditions: 2, n_poses: 3, resolution: 96, spp: 1}\n"
    proc = _cli("--profile", "mine", "--verify", env=_profile(tmp_path, text))
    assert proc.returncode == 0 and "OK" in proc.stdout and "provenance only" in proc.stderr, proc.stderr


@pytest.mark.slow
@pytest.mark.blender
def test_recordings_that_drive_their_own_paths(year_world, data_root):
    """A year whose recordings drive their own paths: each its own poses and number of views, its
    odometry drifting from the truth, every view journaled and checked per recording (the
    session's year of visits, tests/conftest.py: rendered once for this test and the localization's)."""
    import shutil

    from sfaloc.world.dataset import make_plan

    spec = year_world.spec
    assert spec.conditions == "year" and spec.route_noise == 0.3 and spec.odometry_noise == 1.0
    _, routes, _, _ = make_plan(spec)
    counts = [len(r) for r in routes]
    assert len(set(counts)) > 1, counts  # this seed's drives take different numbers of views
    ds = load_dataset(year_world.path.name, root=year_world.path.parent)
    assert [len(r) for r in ds.recordings] == counts == ds.manifest["n_frames"]
    for rec, route in zip(ds.recordings, routes):
        assert rec.panoramas.shape == (len(route), 60, 600)
        np.testing.assert_array_equal(rec.poses, route.poses)
        assert 0 < np.abs(rec.odometry[1:, :2] - rec.poses[1:, :2]).max() < 2.0  # drifts, from the true start
        np.testing.assert_array_equal(rec.odometry[0], rec.poses[0])
        # another drift level draws the same recording's errors: level 1 is what is stored, 0 the truth
        np.testing.assert_array_equal(ds.odometry(rec.index), rec.odometry)
        np.testing.assert_array_equal(ds.odometry(rec.index, 1.0), rec.odometry)
        np.testing.assert_array_equal(ds.odometry(rec.index, 0.0), rec.poses)
    assert not ds.same_poses
    with pytest.raises(ValueError, match="drive their own paths"):
        ds.positions
    assert verify_dataset(ds.path.name, root=ds.path.parent) == []
    shutil.copytree(ds.path, data_root / "own")  # the session's folder is shared: damage a copy
    assert verify_dataset("own", root=data_root) == []
    last = max(range(len(counts)), key=lambda c: counts[c])
    (data_root / "own" / "omni" / f"c{last:02d}" / f"f{counts[last] - 1:03d}.png").unlink()
    problems = verify_dataset("own", root=data_root)
    assert any(f"omni/c{last:02d}: view(s) f{counts[last] - 1:03d}.png missing" in p for p in problems), problems


def test_a_spec_recorded_before_a_field_existed_reads_as_its_default():
    from sfaloc.world.dataset.spec import identity, recorded_identity

    ident = identity(TINY)
    old = json.loads(json.dumps(ident))
    del old["spec"]["route_noise"], old["spec"]["year"]
    assert recorded_identity(old) == ident


def test_extra_views_under_a_recording_or_any_condition(world, monkeypatch):
    """Views at poses of a recording, rendered again, are that recording's scene with sampling
    noise of their own (close to its frames, never equal: a test view shares no noise pattern
    with a training view); a Condition object renders like the recording index it equals; other
    conditions differ; a second call reads the cached file."""
    from sfaloc.world.dataset import make_plan, render_extra_views
    from sfaloc.world.probes import condition_of_kind

    rec = world.recordings[1]
    frames = [0, 7]
    views = render_extra_views(world, rec.poses[frames], condition=1, threads=1)
    for v, f in zip(views, frames):
        assert v.tobytes() != rec.omni(f).tobytes()
        assert np.abs(v.astype(float) - rec.omni(f)).mean() < 4.0
    cond = make_plan(world.spec)[2][1]
    np.testing.assert_array_equal(render_extra_views(world, rec.poses[frames], condition=cond, threads=1), views)
    fog = render_extra_views(world, rec.poses[frames[:1]], condition=condition_of_kind(cond, "fog"), threads=1)
    assert np.abs(fog[0].astype(int) - views[0]).mean() > 2
    import sfaloc.world.render as render

    monkeypatch.setattr(render, "Renderer", None)  # a cached call renders nothing
    np.testing.assert_array_equal(render_extra_views(world, rec.poses[frames], condition=1), views)
    last = len(world.recordings) - 1
    with pytest.raises(ValueError, match=f"condition must be a recording index in 0..{last} or a Condition"):
        render_extra_views(world, rec.poses[frames], condition=last + 1)
    with pytest.raises(ValueError, match="poses must be finite"):
        render_extra_views(world, np.full((1, 3), np.nan))


def test_extra_view_sets_are_one_renderers_work_and_the_bytes_of_a_call_each(world, tmp_path, monkeypatch):
    """render_extra_view_sets (notebook 11's twelve test sets) starts one renderer for all the sets
    it has to render, and each set is the same bytes as render_extra_views makes of it alone, with a
    renderer of its own; sets already cached start nothing; a bad set is refused before anything
    is rendered."""
    import shutil

    from sfaloc.world.dataset import generate, load_dataset, make_plan, render_extra_view_sets, render_extra_views
    from sfaloc.world.probes import condition_of_kind

    shutil.copytree(world.path, tmp_path / world.path.name, ignore=shutil.ignore_patterns("extra"))
    ds = load_dataset(world.path.name, root=tmp_path)
    pose = ds.recordings[0].poses[[3]]
    sets = [(pose, 2), (pose, condition_of_kind(make_plan(ds.spec)[2][2], "fog"))]
    started = []
    real = generate.spec_renderer
    monkeypatch.setattr(generate, "spec_renderer", lambda *a, **k: started.append(a) or real(*a, **k))

    together = render_extra_view_sets(ds, sets, threads=1)
    assert len(started) == 1 and [v.shape for v in together] == [(1, 128, 128, 3)] * 2
    assert together[0].tobytes() != together[1].tobytes()
    for f in (ds.path / "extra").iterdir():
        f.unlink()
    alone = [render_extra_views(ds, p, condition=c, threads=1) for p, c in sets]
    assert len(started) == 3 and [a.tobytes() for a in alone] == [t.tobytes() for t in together]
    again = render_extra_view_sets(ds, sets, threads=1)
    assert len(started) == 3 and [a.tobytes() for a in again] == [t.tobytes() for t in together]
    kept = sorted((ds.path / "extra").iterdir())
    with pytest.raises(ValueError, match="condition must be a recording index"):
        render_extra_view_sets(ds, [(ds.recordings[0].poses[[5]], 0), (pose, 99)])
    assert len(started) == 3 and sorted((ds.path / "extra").iterdir()) == kept


@pytest.mark.slow
@pytest.mark.parametrize("manifest", ["[]", '{"spec": []}', '{"checksums": 5}', '"text"'])
def test_verify_and_rerun_of_a_manifest_of_the_wrong_shape(reference, tmp_path, manifest):
    # valid JSON, but not a manifest: --verify says NOT OK (no traceback), a rerun repairs it
    import shutil

    folder, files, _ = reference
    shutil.copytree(folder, tmp_path / "data" / "tiny")
    (tmp_path / "data" / "tiny" / "manifest.json").write_text(manifest)
    text = "dataset: {name: tiny, seed: 3, n_conditions: 2, n_poses: 3, resolution: 96, spp: 1}\n"
    env = _profile(tmp_path, text)
    proc = _cli("--profile", "mine", "--verify", env=env)
    assert proc.returncode == 1 and "NOT OK" in proc.stdout and "Traceback" not in proc.stderr, proc.stderr
    proc = _cli("--profile", "mine", env=env)
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stderr
    assert _files(tmp_path / "data" / "tiny") == files
