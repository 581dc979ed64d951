"""An archive-ready release (tools/release.py): .zenodo.json agrees with CITATION.cff, and a
release of a committed tree is an archive whose sums check, the same bytes every time."""
import hashlib
import json
import shutil
import subprocess
import tarfile
from pathlib import Path

import pytest
from tools_loader import load_tool  # tests/tools_loader.py

release = load_tool("release")
ROOT = Path(__file__).resolve().parents[2]


def test_the_committed_zenodo_json_agrees_with_citation_cff():
    assert (ROOT / ".zenodo.json").read_text() == release.zenodo_text(), \
        "run `.venv/bin/python tools/release.py --zenodo` and commit .zenodo.json"
    z, cff = json.loads((ROOT / ".zenodo.json").read_text()), release.read_cff()
    assert z["title"] == cff["title"] and z["version"] == str(cff["version"]) and z["license"] in cff["license"]
    assert "Haris" in z["references"][0]


@pytest.fixture
def repo(tmp_path):
    """A small committed repository with this project's CITATION.cff and .zenodo.json."""
    r = tmp_path / "repo"
    (r / "src").mkdir(parents=True)
    (r / "src" / "a.py").write_text("x = 1\n")
    (r / "requirements.lock").write_text("numpy==1.26.4\n")
    shutil.copy(ROOT / "CITATION.cff", r / "CITATION.cff")
    (r / ".zenodo.json").write_text(release.zenodo_text(ROOT))
    for cmd in (["init", "-q"], ["add", "-A"], ["-c", "user.email=t@t", "-c", "user.name=t", "commit", "-qm", "x"]):
        subprocess.run(["git", *cmd], cwd=r, check=True)
    return r


def test_a_release_is_an_archive_whose_sums_check_and_it_is_the_same_twice(repo, tmp_path):
    data = tmp_path / "data"
    (data / "paper").mkdir(parents=True)
    (data / "paper" / "manifest.json").write_text("{}")
    out = tmp_path / "out"
    paths = release.release(out, root=repo, data=data)
    archive = out / "sfaloc-0.1.0.tar.gz"
    assert archive in paths and (out / ".zenodo.json").is_file()
    sums = dict(reversed(l.split("  ", 1)) for l in (out / "SHA256SUMS").read_text().splitlines())
    assert sums["sfaloc-0.1.0.tar.gz"] == hashlib.sha256(archive.read_bytes()).hexdigest()
    assert {"src/a.py", "requirements.lock", "CITATION.cff", ".zenodo.json", "data/paper/manifest.json"} <= set(sums)
    with tarfile.open(archive) as tf:
        assert "sfaloc-0.1.0/src/a.py" in tf.getnames()
    first = archive.read_bytes()
    release.release(out, root=repo, data=data)
    assert archive.read_bytes() == first


def test_a_dirty_tree_or_a_stale_zenodo_json_is_refused_and_nothing_written(repo, tmp_path):
    out = tmp_path / "out"
    (repo / "src" / "a.py").write_text("x = 2\n")
    with pytest.raises(ValueError, match="uncommitted changes"):
        release.release(out, root=repo)
    subprocess.run(["git", "checkout", "-q", "src/a.py"], cwd=repo, check=True)
    (repo / ".zenodo.json").write_text("{}\n")
    subprocess.run(["git", "-c", "user.email=t@t", "-c", "user.name=t", "commit", "-qam", "y"], cwd=repo, check=True)
    with pytest.raises(ValueError, match="does not agree with CITATION.cff"):
        release.release(out, root=repo)
    assert not out.exists()
