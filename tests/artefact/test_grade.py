"""`make grade`: each submission's solutions run in the grader's copy (its checks and hidden tests,
whatever the student did to them), each notebook on its own and time-limited; one CSV row per
student, notebook and exercise, and a clear row for a notebook that could not be graded."""
import csv
import subprocess
import sys

import nbformat
import pytest
from nbformat import v4

from sfaloc.artefact.grade import graded_copy, verdicts
from sfaloc.artefact.student import nbgrader_metadata, write_student_copies

CHECK = '''from sfaloc.artefact.exercise import Exercise
side = 2.0
ex = Exercise({k}, {{"{name}": {expected}}}, rel=0.01, hints=("Think of the square's {what}.",))
### BEGIN HIDDEN TESTS
ex.rejects({name}={wrong}, why="a plausible slip")
### END HIDDEN TESTS
ex.check(globals())'''


def _source_notebook():
    nb = v4.new_notebook()
    params = v4.new_code_cell('profile: str = "quick"\nout: str = ""')
    params.metadata["tags"] = ["parameters"]
    nb.cells = [v4.new_markdown_cell("# 99 - a tiny course"), params,
                v4.new_markdown_cell("## Exercises\n\n1. *Derive.* `area`\n2. *Derive.* `perimeter`")]
    for k, name, value, expected, what, wrong in ((1, "area", "side ** 2", "side ** 2", "area", 2.0),
                                                  (2, "perimeter", "4 * side", "4 * side", "boundary", 2.0)):
        sol = v4.new_code_cell(f"{name} = {value}")
        sol.metadata["tags"] = ["solution"]
        nb.cells += [sol, v4.new_code_cell(CHECK.format(k=k, name=name, expected=expected, what=what, wrong=wrong))]
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    return nbgrader_metadata(nb)


def _submission(source, answers: dict):
    """A student's copy of ``source`` with ``answers`` ({k: code}) in its solution cells."""
    from sfaloc.artefact.student import student_copy, exercise_cells

    nb = student_copy(source)
    for k, i, _ in exercise_cells(source):
        if k in answers:
            nb.cells[i].source = answers[k]
    return nb


@pytest.fixture()
def course(tmp_path):
    src = tmp_path / "source"
    src.mkdir()
    source = _source_notebook()
    nbformat.write(source, src / "99-tiny.ipynb")
    subs = tmp_path / "submitted"
    for student, answers in {"ada": {1: "area = 4.0", 2: "perimeter = 8"},
                             "bob": {1: "area = 4.0", 2: "perimeter = 4.0"},
                             "cyd": {}}.items():
        (subs / student).mkdir(parents=True)
        nbformat.write(_submission(source, answers), subs / student / "99-tiny.ipynb")
    (subs / "cyd" / "99-tiny.ipynb").write_text('{"cells": [')  # broken: truncated
    # a student who edits the check to accept anything still meets the teacher's check
    eve = _submission(source, {1: "area = 1.0"})
    eve.cells[4].source = 'print("Exercise 1: correct")'
    (subs / "eve").mkdir()
    nbformat.write(eve, subs / "eve" / "99-tiny.ipynb")
    return tmp_path, src, subs


def _grade(tmp_path, src, subs, *extra):
    out = tmp_path / "grades.csv"
    proc = subprocess.run([sys.executable, "-m", "sfaloc.artefact.grade", str(subs), "--source", str(src),
                           "--out", str(out), "--timeout", "120", *extra], capture_output=True, text=True)
    rows = list(csv.DictReader(out.open())) if out.exists() else []
    return proc, rows


def test_grade_scores_right_partly_right_broken_and_tampered(course):
    tmp_path, src, subs = course
    proc, rows = _grade(tmp_path, src, subs)
    assert proc.returncode == 1, proc.stderr  # one notebook could not be graded
    got = {(r["student"], r["exercise"]): (r["status"], float(r["score"])) for r in rows}
    assert got[("ada", "1")] == ("correct", 1.0) and got[("ada", "2")] == ("correct", 1.0)
    assert got[("bob", "1")] == ("correct", 1.0) and got[("bob", "2")] == ("wrong", 0.0)
    status, score = got[("cyd", "-")]
    assert status.startswith("could not be read: notebook") and "not valid JSON" in status and score == 0
    assert got[("eve", "1")] == ("wrong", 0.0) and got[("eve", "2")] == ("not answered", 0.0)
    assert "ada: 2 of 2 points" in proc.stdout and "bob: 1 of 2 points" in proc.stdout
    assert list(rows[0]) == ["student", "notebook", "exercise", "status", "score", "points"]
    assert not any(p.suffix == ".csv" for p in subs.rglob("*")), "grading wrote into the submissions"


def test_a_notebook_past_its_time_limit_gets_one_row(course):
    tmp_path, src, subs = course
    source = nbformat.read(src / "99-tiny.ipynb", as_version=4)
    slow = tmp_path / "slow"
    (slow / "dan").mkdir(parents=True)
    nbformat.write(_submission(source, {1: "import time\ntime.sleep(600)\narea = 4.0"}), slow / "dan" / "99-tiny.ipynb")
    out = tmp_path / "slow.csv"
    # 3 s: the cell sleeps 600 s, so any limit is past; 3 s still lets the kernel start and reach the
    # sleeping cell on an idle machine, so that it is a running kernel the limit stops (8 s took 9 s
    # of the test-fast loop for the same verdict)
    proc = subprocess.run([sys.executable, "-m", "sfaloc.artefact.grade", str(slow), "--source", str(src),
                           "--out", str(out), "--timeout", "3"], capture_output=True, text=True, timeout=120)
    rows = list(csv.DictReader(out.open()))
    assert proc.returncode == 1
    assert [(r["exercise"], r["status"]) for r in rows] == [("-", "did not finish in 3 s (time limit; --timeout)")]


def test_grade_refuses_a_folder_without_submissions(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "sfaloc.artefact.grade", str(tmp_path), "--out",
                           str(tmp_path / "g.csv")], capture_output=True, text=True)
    assert proc.returncode == 2 and proc.stderr.startswith("error: ") and "<student>/<notebook>.ipynb" in proc.stderr
    assert not (tmp_path / "g.csv").exists()


def test_graded_copy_takes_only_the_solutions(tmp_path):
    source = _source_notebook()
    sub = _submission(source, {1: "area = 4.0"})
    sub.cells[4].source = "tampered"
    graded = graded_copy(source, sub, tmp_path)
    assert graded.cells[2].metadata["tags"] == ["injected-parameters"] and str(tmp_path) in graded.cells[2].source
    assert graded.cells[4].source == "area = 4.0" and graded.cells[5].source == source.cells[4].source
    assert graded.cells[6].source.startswith("# Exercise:")  # not answered: the prompt


def test_verdicts_read_from_the_check_cells():
    nb = _source_notebook()
    nb.cells[4].outputs = [v4.new_output("stream", name="stdout", text="Exercise 1: correct - 4\n")]
    nb.cells[6].outputs = [v4.new_output("error", ename="AssertionError", evalue="Exercise 2: not yet - Think", traceback=[])]
    assert verdicts(nb) == {1: "correct", 2: "wrong"}
