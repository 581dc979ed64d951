"""The course's notebooks as a teacher relies on them: every exercise laid out as a solution cell
and its check, with nbgrader's metadata, hidden tests and at least one stated wrong answer; the
student copies keep every cell but the solutions and the hidden tests. (tests/executed/ checks
the executed copies; tests/artefact/test_exercise.py the checks themselves.)"""
import re

import nbformat
import pytest

from sfaloc.paths import NOTEBOOKS
from sfaloc.artefact.exercise import HIDDEN_BEGIN, HIDDEN_END
from sfaloc.artefact.student import (PROMPT, answer_names, checked_answers, exercise_cells, nbgrader_metadata,
                                     prompt, student_copy, write_student_copies)

NOTEBOOK_FILES = sorted(NOTEBOOKS.glob("[0-9][0-9]-*.ipynb"))


def _read(nb):
    return nbformat.read(nb, as_version=4)


@pytest.mark.parametrize("nb", NOTEBOOK_FILES, ids=lambda p: p.name)
def test_every_exercise_is_a_solution_and_its_own_check(nb):
    data = _read(nb)
    cells = exercise_cells(data)  # raises on a check cell with two exercises or none
    assert len(cells) >= 2, f"{nb.name} has {len(cells)} exercise(s); the course wants at least 2 per notebook"
    assert [k for k, _, _ in cells] == list(range(1, len(cells) + 1)), f"{nb.name}: exercises not numbered 1, 2, ..."
    for k, i, j in cells:
        sol, check = data.cells[i].source, data.cells[j].source
        assert "assert" not in sol and "Exercise(" not in sol, \
            f"{nb.name}: the check of exercise {k} is inside its solution cell, so the student copy loses it"
        names = checked_answers(check)
        assert names and set(names) <= set(answer_names(sol)), \
            f"{nb.name}: exercise {k} checks {names}, its solution sets {answer_names(sol)}"
        assert "check_exercise" not in check


@pytest.mark.parametrize("nb", NOTEBOOK_FILES, ids=lambda p: p.name)
def test_every_check_states_a_wrong_answer_in_hidden_tests(nb):
    data = _read(nb)
    for k, _, j in exercise_cells(data):
        src = data.cells[j].source
        assert src.count(HIDDEN_BEGIN) == 1 and src.count(HIDDEN_END) == 1, \
            f"{nb.name}: the check of exercise {k} has no hidden-tests block"
        hidden = src.split(HIDDEN_BEGIN)[1].split(HIDDEN_END)[0]
        assert ".rejects(" in hidden, f"{nb.name}: exercise {k} states no wrong answer it must reject"
        # what a check prints before the answer is its verdict only (tests/executed reads the student copies)
        for said in re.findall(r"\bprint\((f?[\"'].*)", src):
            assert said.lstrip("f").strip("\"'").startswith(f"Exercise {k}: not yet"), \
                f"{nb.name}: the check of exercise {k} prints more than its verdict (use reveal=): {said[:80]}"


@pytest.mark.parametrize("nb", NOTEBOOK_FILES, ids=lambda p: p.name)
def test_nbgrader_metadata_in_sync(nb):
    # python -m sfaloc.artefact.student --tag NB writes it; a new or moved exercise needs a re-run
    data = _read(nb)
    assert nbformat.writes(nbgrader_metadata(_read(nb))) == nbformat.writes(data), \
        f"{nb.name}: run python -m sfaloc.artefact.student --tag {nb.relative_to(NOTEBOOKS.parent)}"
    ids = [c.metadata["nbgrader"]["grade_id"] for c in data.cells if "nbgrader" in c.metadata]
    assert len(ids) == len(set(ids))


def test_half_of_the_exercises_are_predict_then_run():
    kinds = []
    for nb in NOTEBOOK_FILES:
        md = "\n".join(c.source for c in _read(nb).cells if c.cell_type == "markdown" and "## Exercises" in c.source)
        kinds += re.findall(r"^\d+\.\s+\*([^*]+?)\.?\*", md, re.MULTILINE)
    n = sum(len(exercise_cells(_read(nb))) for nb in NOTEBOOK_FILES)
    assert len(kinds) == n, f"{n} exercises, {len(kinds)} labelled (*Derive.*, *Predict, then run.*, ...)"
    assert sum(k.lower().startswith("predict") for k in kinds) * 2 >= n, kinds


def test_student_copies_in_sync(tmp_path):
    written = write_student_copies(tmp_path)
    assert [p.name for p in written] == [p.name for p in NOTEBOOK_FILES]
    for src, dst in zip(NOTEBOOK_FILES, written):
        a, b = _read(src), _read(dst)
        assert len(a.cells) == len(b.cells)
        checks = {j for _, _, j in exercise_cells(a)}
        for j, (ca, cb) in enumerate(zip(a.cells, b.cells)):
            if "solution" in ca.metadata.get("tags", []):
                assert cb.source.startswith(PROMPT) and "# set: " in cb.source, cb.source
                assert not answer_names(cb.source), "the student copy must not hold the answers"
            elif j in checks:
                assert HIDDEN_BEGIN not in cb.source and ".rejects(" not in cb.source
                assert [ln for ln in cb.source.splitlines() if ln.strip()] == \
                    [ln for ln in ca.source.split(HIDDEN_BEGIN)[0].splitlines() + ca.source.split(HIDDEN_END)[1].splitlines()
                     if ln.strip()]
            else:
                assert ca.source == cb.source and ca.cell_type == cb.cell_type


def test_student_copy_drops_exactly_the_hidden_block():
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell("x = 3"), nbformat.v4.new_code_cell(
        f'ex = Exercise(1, {{"x": 3}}, hints=("h",))\n{HIDDEN_BEGIN}\nex.rejects(x=2)\n{HIDDEN_END}\nex.check(globals())')]
    nb.cells[0].metadata["tags"] = ["solution"]
    out = student_copy(nb)
    assert out.cells[1].source == 'ex = Exercise(1, {"x": 3}, hints=("h",))\nex.check(globals())'
    assert out.cells[0].source == PROMPT + "# set: x\n"


def test_prompt_names_only_the_checked_answers():
    sol = "loop = 3.0\npredicted = loop / 2\n"
    check = 'ex = Exercise(1, {"predicted": 1.5}, rel=0.1, hints=("h",))\nex.check(globals())\n'
    assert prompt(sol, check) == PROMPT + "# set: predicted\n"
    assert prompt(sol) == PROMPT + "# set: loop, predicted\n"


def test_exercise_cells_refuses_two_exercises_in_one_check():
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell("a = 1"),
                nbformat.v4.new_code_cell("Exercise(1, {'a': 1}, hints=('h',))\nExercise(2, {'a': 1}, hints=('h',))")]
    nb.cells[0].metadata["tags"] = ["solution"]
    with pytest.raises(ValueError, match="checks 2 exercises"):
        exercise_cells(nb)


def test_student_copies_sweep_stale_temporaries_and_refuse_a_file(tmp_path):
    import subprocess
    import sys

    from sfaloc import atomic

    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True).stdout.strip()
    (tmp_path / f".02-sfa.abcd1234.{dead}.tmp.ipynb").write_text("{")  # a run killed mid-write
    written = write_student_copies(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in written)
    with pytest.raises(atomic.TargetError, match="is a file, not a folder"):
        write_student_copies(written[0])
    with pytest.raises(atomic.TargetError, match="is a file, not a folder"):
        write_student_copies(written[0] / "sub")


def test_report_pages_without_solutions_keep_other_outputs():
    from sfaloc.artefact.student import without_solutions

    nb = nbformat.v4.new_notebook()
    shown = nbformat.v4.new_code_cell("print(1)")
    shown.outputs = [nbformat.v4.new_output("stream", name="stdout", text="1\n")]
    sol = nbformat.v4.new_code_cell("x = 3")
    sol.metadata["tags"] = ["solution"]
    check = nbformat.v4.new_code_cell(f'ex = Exercise(1, {{"x": 3}}, hints=("h",))\n{HIDDEN_BEGIN}\nex.rejects(x=2)\n'
                                      f'{HIDDEN_END}\nex.check(globals())')
    check.outputs = [nbformat.v4.new_output("stream", name="stdout", text="Exercise 1: correct - x is 3\n")]
    nb.cells = [shown, sol, check]
    out = without_solutions(nb)
    assert out.cells[0].outputs == shown.outputs
    assert out.cells[1].source == PROMPT + "# set: x\n" and out.cells[2].outputs == []
    assert ".rejects(" not in out.cells[2].source and nb.cells[2].outputs  # the input is left as it was
