"""The notebook runner: a failure names the cell, keeps the failed notebook, leaves no output."""
import nbformat
import pytest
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


def test_a_profile_read_again_is_the_file_as_it_is_now_and_not_what_a_caller_changed(tmp_path, monkeypatch):
    """load_profile parses a file's text once per process; what a caller does to the dict it got,
    and an edit of the file, both show in the next read as they would without that."""
    from sfaloc import paths
    from sfaloc.profiles import load_profile

    params = _profile_folder(tmp_path)
    monkeypatch.setattr(paths, "PARAMS", params)
    first = load_profile("mine")
    first["dataset"]["name"] = "changed"
    assert load_profile("mine") == {"dataset": {"name": "tiny"}}
    (params / "mine.yaml").write_text("dataset:\n  name: other\n  n_poses: 7\n")
    assert load_profile("mine") == {"dataset": {"name": "other", "n_poses": 7}}
    (params / "mine.yaml").write_text("dataset: [\n")
    with pytest.raises(ValueError, match="not valid YAML"):
        load_profile("mine")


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
    assert isinstance(quick["methods"], list) and paper["hier_ns"] == [1, 5, 9]
    assert paper["methods"] == quick["methods"]  # not set by the paper profile: the default


def test_the_model_is_declared_once_and_a_section_may_set_its_own():
    """params/<profile>.yaml's model: reaches every notebook that declares its sizes; notebook 08's
    section (smaller worlds) keeps its own smaller model."""
    from sfaloc.profiles import model_section

    model = model_section("paper")
    for nb in ("03-reordering", "04-fourier", "06-incremental", "09-year", "10-readout", "11-harder-tests"):
        got = runbook.profile_parameters(nb, "paper")
        assert (got["linear_dim"], got["n_rows"]) == (model["linear_dim"], model["n_rows"]) == (20, 30), nb
    assert runbook.profile_parameters("06-incremental", "paper")["output_dim"] == 8
    seeds = runbook.profile_parameters("08-dataset-seeds", "paper")
    assert (seeds["linear_dim"], seeds["n_rows"]) == (10, 10)
    assert "output_dim" not in runbook.profile_parameters("03-reordering", "paper")  # not declared there
    from sfaloc.paths import PARAMS

    assert (PARAMS / "paper.yaml").read_text().count("linear_dim:") == 2  # the model and notebook 08


def _profile_folder(tmp_path):
    params = tmp_path / "params"
    params.mkdir()
    (params / "mine.yaml").write_text("dataset:\n  name: tiny\n")
    return params


@pytest.mark.slow
def test_sigterm_stops_the_run_and_leaves_nothing(tmp_path):
    """A cancelled CI job sends SIGTERM: the run ends (exit 143) with one error line, and neither the
    executed notebook, nor its temporary file, nor the folders the run made remain, nor its kernel."""
    import os
    import signal
    import subprocess
    import sys
    import time

    params = _profile_folder(tmp_path)
    nb = _notebook(tmp_path / "95-sleeps.ipynb", "print('sleeping', flush=True)\nimport os, time\n"
                   "open(os.environ['KERNEL_PID_FILE'], 'w').write(str(os.getpid()))\ntime.sleep(120)")
    out = tmp_path / "out" / "deep" / "95-sleeps.ipynb"
    kernel_pid_file = tmp_path / "kernel.pid"
    before = sorted(tmp_path.rglob("*"))
    proc = subprocess.Popen([sys.executable, "-m", "sfaloc.artefact.runbook", str(nb), "--profile", "mine",
                             "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "SFALOC_PARAMS": str(params), "KERNEL_PID_FILE": str(kernel_pid_file)})
    try:
        deadline = time.time() + 90
        while time.time() < deadline and not (kernel_pid_file.exists() and kernel_pid_file.read_text()):
            time.sleep(0.1)
        assert kernel_pid_file.exists(), "the notebook never started"
        assert list(out.parent.glob(".*.tmp.ipynb")), "no temporary notebook while running"
        kernel = int(kernel_pid_file.read_text())
        kernel_pid_file.unlink()
        proc.send_signal(signal.SIGTERM)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    deadline = time.time() + 20
    while time.time() < deadline and _alive(kernel):
        time.sleep(0.1)
    assert not _alive(kernel), "the notebook's kernel outlived the run"
    assert proc.returncode == 143, stderr
    assert "Traceback" not in stderr, stderr
    errors = [line for line in stderr.splitlines() if line.startswith("error: ")]
    assert errors == [f"error: {nb} stopped by SIGTERM; nothing was written to {out}"], stderr
    assert not out.exists() and not (tmp_path / "out").exists()
    assert sorted(tmp_path.rglob("*")) == before


def _alive(pid: int) -> bool:
    """Whether process ``pid`` runs (a zombie, dead but not yet reaped, does not)."""
    import os

    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False
    except OSError:
        return os.path.exists(f"/proc/{pid}")


def test_bad_input_is_refused_before_anything_is_made(tmp_path, monkeypatch):
    params = _profile_folder(tmp_path)
    from sfaloc import paths

    monkeypatch.setattr(paths, "PARAMS", params)
    nb = _notebook(tmp_path / "94-x.ipynb", "pass")
    (tmp_path / "afile").write_text("")
    for out, match in [(tmp_path / "afile" / "sub" / "x.ipynb", "afile is a file"),
                       (tmp_path, "is a folder"), (tmp_path / "o" / "x.txt", "does not end in .ipynb"),
                       (nb, "the notebook itself")]:
        with pytest.raises(ValueError, match=match):
            runbook.run(nb, "mine", out)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["94-x.ipynb", "afile", "params"]


def test_a_bad_profile_or_out_is_refused_before_the_notebook_libraries_load(tmp_path):
    """The command line's refusals of a mistyped profile or --out come before nbformat and papermill
    are imported (most of a refused command's time): in a fresh interpreter, neither is loaded."""
    import subprocess
    import sys

    nb = _notebook(tmp_path / "93-x.ipynb", "pass")
    probe = ("import sys\nfrom pathlib import Path\nfrom sfaloc.artefact import runbook\n"
             "for profile, out in [('nope', 'o/x.ipynb'), ('quick', 'o/x.txt'), ('quick', sys.argv[1])]:\n"
             "    try:\n        runbook.check_run(Path(sys.argv[1]), profile, Path(out).resolve())\n"
             "    except ValueError as err:\n        print('refused:', err)\n"
             "print('loaded:', sorted(m for m in ('nbformat', 'papermill') if m in sys.modules))\n")
    done = subprocess.run([sys.executable, "-c", probe, str(nb)], capture_output=True, text=True, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert done.stdout.count("refused:") == 3 and "unknown profile 'nope'" in done.stdout, done.stdout
    assert done.stdout.splitlines()[-1] == "loaded: []", done.stdout


def test_a_run_sweeps_temporaries_of_killed_runs(tmp_path, monkeypatch):
    import subprocess
    import sys

    from sfaloc import paths

    monkeypatch.setattr(paths, "PARAMS", _profile_folder(tmp_path))
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True).stdout.strip()
    out = tmp_path / "out" / "93-ok.ipynb"
    out.parent.mkdir()
    stale = out.parent / f".93-ok.abcd1234.{dead}.tmp.ipynb"
    stale.write_text("{")
    assert runbook.run(_notebook(tmp_path / "93-ok.ipynb", "pass"), "mine", out) == 0
    assert sorted(p.name for p in out.parent.iterdir()) == ["93-ok.ipynb"]


def test_progress_goes_to_the_console_and_results_stay_on_the_page(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(runbook, "BUILD", tmp_path / "build")
    body = "from sfaloc.progress import note\nnote('halfway there')\nprint('the result is 42')"
    nb = _notebook(tmp_path / "97-progress.ipynb", body)
    out = tmp_path / "out" / "97-progress.ipynb"
    assert runbook.run(nb, "quick", out) == 0
    console = capsys.readouterr().out
    assert "  97 | halfway there" in console and "the result is 42" not in console
    page = "".join(o.get("text", "") for c in nbformat.read(out, as_version=4).cells for o in c.get("outputs", []))
    assert "the result is 42" in page and "halfway" not in page
    assert not list(out.parent.glob(".*progress"))  # the channel is removed


def test_a_profile_value_of_the_wrong_type_or_an_out_is_refused_by_name(tmp_path, monkeypatch):
    import shutil

    from sfaloc import paths

    params = tmp_path / "params"
    params.mkdir()
    quick = (paths.PARAMS / "quick.yaml").read_text()
    monkeypatch.setattr(paths, "PARAMS", params)
    nb = paths.NOTEBOOKS / "04-fourier.ipynb"  # declares `place: int` and `out: str`

    def profile_with(section: str):
        (params / "mine.yaml").write_text(quick + "\n04-fourier:\n" + section)

    profile_with("  place: abc\n")
    with pytest.raises(ValueError, match=r"place must be int .*got 'abc'"):
        runbook.notebook_parameters(nb, "mine")
    profile_with("  place: true\n")
    with pytest.raises(ValueError, match=r"place must be int"):
        runbook.notebook_parameters(nb, "mine")
    profile_with("  out: /etc\n")
    with pytest.raises(ValueError, match="sets out; a profile's files go to its own folder"):
        runbook.notebook_parameters(nb, "mine")
    profile_with("  place: 4\n")
    assert runbook.notebook_parameters(nb, "mine")["place"] == 4


def test_a_run_that_does_not_finish_leaves_the_last_complete_runs_provenance(tmp_path, monkeypatch):
    from sfaloc import paths

    monkeypatch.setattr(runbook, "BUILD", tmp_path / "build")
    figs = tmp_path / "figs"
    figs.mkdir()
    monkeypatch.setattr(runbook, "figures_dir", lambda profile, create=True: figs)
    prov = figs / "provenance-95-aborted.json"
    prov.write_text('{"run": "the last complete one"}')
    body = (f"import json\nopen({str(prov)!r}, 'w').write(json.dumps({{'run': 'this one, aborted'}}))\n"
            "raise RuntimeError('stopped halfway')")
    nb = _notebook(tmp_path / "95-aborted.ipynb", body)
    assert runbook.run(nb, "quick", tmp_path / "out" / "95-aborted.ipynb") == 1
    assert prov.read_text() == '{"run": "the last complete one"}'
    prov.unlink()
    assert runbook.run(nb, "quick", tmp_path / "out" / "95-aborted.ipynb") == 1
    assert not prov.exists()  # none before: none after


def test_a_chain_steps_record_goes_to_the_build_folder_it_ran_in(tmp_path, monkeypatch):
    from sfaloc import paths

    monkeypatch.setattr(runbook, "BUILD", tmp_path / "build")
    nb = _notebook(tmp_path / "94-recorded.ipynb", "x = 1")
    assert runbook.run(nb, "quick", tmp_path / "build" / "quick" / "94-recorded.ipynb") == 0
    assert (tmp_path / "build" / "quick" / "steps" / "94-recorded.json").is_file()
    assert not (paths.BUILD / "quick" / "steps" / "94-recorded.json").exists()  # nothing in the checkout


def test_every_notebook_checks_its_parameters_types_first():
    # papermill -p n_repeats abc, a reader's edit, a profile: each reaches the set-up cell, whose
    # first line names the parameter of the wrong type before anything uses it
    from sfaloc.paths import NOTEBOOKS

    for path in sorted(NOTEBOOKS.glob("[0-9][0-9]-*.ipynb")):
        nb = nbformat.read(path, as_version=4)
        at = next(i for i, c in enumerate(nb.cells) if "parameters" in c.metadata.get("tags", []))
        setup = next(c for c in nb.cells[at + 1:] if c.cell_type == "code").source
        first = [ln for ln in setup.splitlines()
                 if ln.strip() and not ln[0].isspace() and not ln.startswith(("from ", "import ", "#", ")"))][0]
        assert first.split("#")[0].strip() == f'check_parameters("{path.stem}", globals())', \
            f"{path.name}: set-up begins with {first!r}"


@pytest.mark.parametrize("value, ok", [(3, True), ("abc", False), (2.5, False), (True, False)])
def test_check_parameters_names_the_parameter(value, ok):
    ns = {"profile": "quick", "n_repeats": value}
    if ok:
        runbook.check_parameters("06-incremental", ns)
        return
    with pytest.raises(TypeError, match=r"parameter n_repeats must be int \(06-incremental declares `n_repeats: int`\), "
                                        rf"got {value!r}"):
        runbook.check_parameters("06-incremental", ns)
    runbook.check_parameters("06-incremental", {"profile": "quick"})  # not set: nothing to check
