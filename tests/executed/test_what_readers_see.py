"""What a reader meets in an executed notebook: a figure under every cell that saves one, tables
rendered, no warning box, and exercises whose checks answer - "correct" in the teacher's copy,
"not yet" in the student's copy, which runs from top to bottom."""
import re

import nbformat
import pytest

from sfaloc.paths import NOTEBOOKS

NAMES = [p.name for p in sorted(NOTEBOOKS.glob("[0-9][0-9]-*.ipynb"))]


def _outputs(cell, kind):
    return [o for o in cell.get("outputs", []) if kind in o.get("data", {})]


def _text(cell) -> str:
    parts = []
    for o in cell.get("outputs", []):
        if o.get("output_type") == "stream":
            parts.append(o.get("text", ""))
        parts.append(o.get("data", {}).get("text/plain", ""))
    return "".join(parts)


def _exercises(nb) -> list[int]:
    from sfaloc.artefact.student import exercise_numbers

    return sorted({k for c in nb.cells if c.cell_type == "code" for k in exercise_numbers(c.source)})


@pytest.mark.parametrize("name", NAMES)
def test_every_saved_figure_is_shown(executed, name):
    nb = nbformat.read(executed / name, as_version=4)
    saving = [c for c in nb.cells if c.cell_type == "code" and "save_figure(" in c.source]
    for c in saving:
        n_saved = c.source.count("save_figure(")
        assert len(_outputs(c, "image/png")) >= n_saved, \
            f"{name}: a cell saves {n_saved} figure(s) but shows {len(_outputs(c, 'image/png'))}:\n{c.source[:200]}"


def _profile(nb) -> str:
    """The profile an executed copy ran with: papermill's injected parameters, else the defaults."""
    for tag in ("injected-parameters", "parameters"):
        for c in nb.cells:
            if tag in c.get("metadata", {}).get("tags", []):
                m = re.search(r"^profile\s*(?::\s*str)?\s*=\s*[\"'](\w+)[\"']", c.source, re.M)
                if m:
                    return m.group(1)
    raise AssertionError("no profile in the executed notebook's parameters")


@pytest.mark.parametrize("name", NAMES)
def test_every_saved_figure_has_a_title_labelled_axes_and_a_key(executed, name):
    """What sfaloc.artefact.plotting.figure_problems found in each figure the notebook saved
    (kept in its provenance file when it saved them): nothing."""
    import json

    from sfaloc.paths import figures_dir

    nb = nbformat.read(executed / name, as_version=4)
    if not any(c.cell_type == "code" and "save_figure(" in c.source for c in nb.cells):
        return
    prov = figures_dir(_profile(nb)) / f"provenance-{name[:-len('.ipynb')]}.json"
    assert prov.is_file(), f"{name}: saves figures but {prov} is missing"
    problems = json.loads(prov.read_text()).get("figure_problems")
    assert problems is not None, f"{prov} does not say what its figures lack (written by older code: run it again)"
    assert not problems, f"{name}: figures a reader cannot read: {problems}"


@pytest.mark.parametrize("name", NAMES)
def test_tables_are_rendered_and_no_warning_box(executed, name):
    nb = nbformat.read(executed / name, as_version=4)
    for c in nb.cells:
        if c.cell_type != "code":
            continue
        if "save_table(" in c.source and "show=False" not in c.source:
            assert _outputs(c, "text/markdown"), f"{name}: a saved table is not shown:\n{c.source[:200]}"
        for o in c.get("outputs", []):
            assert "TqdmWarning" not in o.get("text", ""), f"{name}: tqdm could not draw its bar"


@pytest.mark.parametrize("name", NAMES)
def test_no_warning_box_no_machine_path_no_progress_log(executed, name):
    # what the page shows is the notebook's story: a warning a reader must see is a sentence of the
    # notebook (e.g. experiment.underdetermined_summary), progress goes to the console
    # (sfaloc.progress.note), and no path of the machine that ran it appears
    from sfaloc.paths import ROOT

    nb = nbformat.read(executed / name, as_version=4)
    for i, c in enumerate(nb.cells):
        if c.cell_type != "code":
            continue
        boxes = [o for o in c.get("outputs", []) if o.get("output_type") == "stream" and o.get("name") == "stderr"]
        assert not boxes, f"{name}, cell {i}: a warning box: {boxes[0].get('text', '')[:300]}"
        text = _text(c)
        assert str(ROOT) not in text, f"{name}, cell {i}: the path of this checkout ({ROOT}) is on the page"
        assert not re.search(r"ETA \d+ s", text), f"{name}, cell {i}: a progress log on the page"


@pytest.mark.parametrize("name", NAMES)
def test_teacher_copy_exercises_are_correct(executed, name):
    nb = nbformat.read(executed / name, as_version=4)
    ks = _exercises(nb)
    assert ks, f"{name} has no checked exercise"
    text = "".join(_text(c) for c in nb.cells if c.cell_type == "code")
    for k in ks:
        assert f"Exercise {k}: correct" in text, f"{name}: exercise {k} did not report 'correct'"


@pytest.mark.parametrize("name", NAMES)
def test_student_copy_runs_and_says_not_yet(executed, name):
    path = executed / "student" / name
    assert path.exists(), f"{path} missing: make test-notebooks writes and executes the student copies"
    nb = nbformat.read(path, as_version=4)
    text = "".join(_text(c) for c in nb.cells if c.cell_type == "code")
    for k in _exercises(nb):
        assert f"Exercise {k}: not yet" in text, f"student copy of {name}: exercise {k} did not say 'not yet'"
    assert not any(o.get("output_type") == "error" for c in nb.cells for o in c.get("outputs", []))
    # before the student answers, a check cell says only which answers to set: nothing it measured
    from sfaloc.artefact.student import exercise_cells

    for k, _, j in exercise_cells(nb):
        said = _text(nb.cells[j]).strip()
        assert said.startswith(f"Exercise {k}: not yet - ") and "\n" not in said, \
            f"student copy of {name}: the check of exercise {k} shows more than 'not yet': {said[:300]}"
