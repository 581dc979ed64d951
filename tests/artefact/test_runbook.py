"""The notebook runner: a failure names the cell, keeps the failed notebook, leaves no output."""
import nbformat
from nbformat.v4 import new_code_cell, new_notebook

from sfaloc.artefact import runbook


def _notebook(path, body):
    nb = new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    p = new_code_cell('profile: str = "quick"  # profile')
    p.metadata["tags"] = ["parameters"]
    nb.cells = [p, new_code_cell(body)]
    nbformat.write(nb, path)
    return path


def test_failure_names_cell_and_keeps_notebook(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(runbook, "BUILD", tmp_path / "build")
    nb = _notebook(tmp_path / "99-fails.ipynb", "raise ValueError('boom from cell 2')")
    out = tmp_path / "out" / "99-fails.ipynb"
    assert runbook.run(nb, "quick", out) == 1
    err = capsys.readouterr().err
    assert "99-fails" in err and "ValueError" in err and "boom from cell 2" in err
    assert not out.exists() and not list(out.parent.glob(".*"))
    assert (tmp_path / "build" / "quick" / "failed" / "99-fails.ipynb").exists()


def test_success_writes_output_and_parameters_injected(tmp_path):
    nb = _notebook(tmp_path / "98-ok.ipynb", "assert profile == 'paper'")
    out = tmp_path / "out" / "98-ok.ipynb"
    assert runbook.run(nb, "paper", out) == 0
    assert out.exists()


def test_unknown_profile_and_undeclared_section_key(tmp_path, monkeypatch):
    import pytest

    nb = _notebook(tmp_path / "97-x.ipynb", "pass")
    with pytest.raises(ValueError, match="unknown profile"):
        runbook.notebook_parameters(nb, "huge")
    monkeypatch.setattr(runbook, "notebook_section", lambda p, nb: {"nonsense": 1})
    with pytest.raises(ValueError, match="does not declare"):
        runbook.notebook_parameters(nb, "quick")


def test_any_params_file_is_a_profile(tmp_path, monkeypatch):
    """A user copies params/quick.yaml to params/mine.yaml: it is a profile, with its own folder."""
    import shutil

    import pytest

    from sfaloc import paths

    params = tmp_path / "params"
    params.mkdir()
    shutil.copy(paths.PARAMS / "quick.yaml", params / "mine.yaml")
    monkeypatch.setattr(paths, "PARAMS", params)
    monkeypatch.setattr(paths, "BUILD", tmp_path / "build")
    assert paths.profiles() == ["mine"]
    assert paths.check_profile("mine") == "mine"
    assert paths.figures_dir("mine") == tmp_path / "build" / "mine" / "figures"
    with pytest.raises(ValueError, match="copy params/quick.yaml"):
        paths.check_profile("quick")  # not in this params folder
    with pytest.raises(ValueError, match="unknown profile"):
        paths.check_profile("../etc")  # a profile name is a plain file name


def test_the_profile_parameter_is_the_file_name(tmp_path, monkeypatch):
    import pytest

    nb = _notebook(tmp_path / "96-x.ipynb", "pass")
    assert runbook.notebook_parameters(nb, "paper")["profile"] == "paper"
    # a notebook section that tries to set the profile's name
    monkeypatch.setattr(runbook, "notebook_section", lambda p, nb: {"profile": "quick"})
    with pytest.raises(ValueError, match="a profile's name is its file name"):
        runbook.notebook_parameters(nb, "paper")


def test_profile_parameters_are_defaults_plus_profile():
    quick = runbook.profile_parameters("06-incremental", "quick")
    paper = runbook.profile_parameters("06-incremental", "paper")
    assert quick["profile"] == "quick" and paper["profile"] == "paper"
    assert isinstance(quick["methods"], list) and paper["hier_ns"] == [1, 3, 5, 7, 9]
    assert paper["methods"] == quick["methods"]  # not set by the paper profile: the default
