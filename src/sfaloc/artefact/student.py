"""Student copies of the notebooks: the text and code stay, the solutions and hidden tests go.

    python -m sfaloc.artefact.student --out build/student      (make student)

A teacher marks a cell as a solution with the cell tag ``solution``. A solution cell only sets
named answers (``predicted_spacing = ...``); the code cell after it checks them with an
:class:`sfaloc.artefact.exercise.Exercise`. In the student copy the solution's code is replaced by a
prompt that names the answers to set, and the check cells lose their hidden tests (the lines
between ``### BEGIN HIDDEN TESTS`` and ``### END HIDDEN TESTS``, nbgrader's markers); everything
else (explanations, parameters, the cells that compute the results the exercise refers to) is
unchanged. So the student copy runs from top to bottom: each check says "Exercise k: not yet"
until its answers exist, and then whether they are right. The committed notebooks are the
teacher's and grader's copy (:mod:`sfaloc.artefact.grade`).
"""
from __future__ import annotations

import re
import sys
from pathlib import Path

from sfaloc import atomic
from sfaloc.artefact.exercise import HIDDEN_BEGIN, strip_hidden
from sfaloc.paths import BUILD, notebook_files, shown

PROMPT = "# Exercise: write your solution here; the next cell checks it.\n"
_ANSWER = re.compile(r"^([A-Za-z_]\w*)\s*=(?!=)", re.MULTILINE)


def answer_names(source: str) -> list[str]:
    """The names a solution cell's code assigns at the top level (``name = ...``), in order."""
    seen = []
    for name in _ANSWER.findall(source):
        if name not in seen:
            seen.append(name)
    return seen


def checked_answers(check_source: str) -> list[str]:
    """The answer names a check cell's exercises take, in order: the keys of the ``expected``
    dict of every ``Exercise(k, {"name": ...}, ...)`` call (empty if the cell is not Python)."""
    import ast

    try:
        tree = ast.parse(check_source)
    except SyntaxError:
        return []
    names = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and getattr(node.func, "id", getattr(node.func, "attr", None)) == "Exercise" \
                and len(node.args) >= 2 and isinstance(node.args[1], ast.Dict):
            names += [k.value for k in node.args[1].keys if isinstance(k, ast.Constant) and isinstance(k.value, str)]
    return list(dict.fromkeys(names))


def exercise_numbers(check_source: str) -> list[int]:
    """The numbers k of the ``Exercise(k, ...)`` calls in a check cell's code."""
    return [int(k) for k in re.findall(r"\bExercise\(\s*(\d+)\s*,", check_source)]


def prompt(source: str, check_source: str = "") -> str:
    """The student copy's text for a solution cell whose code is ``source``: :data:`PROMPT` and
    the answers to set, e.g. ``# set: predicted_spacing`` — the answers the check cell
    (``check_source``) takes, else all the solution assigns."""
    names = checked_answers(check_source) if check_source else []
    names = names or answer_names(source)
    return PROMPT + (f"# set: {', '.join(names)}\n" if names else "")


def is_solution(cell) -> bool:
    """Whether ``cell`` is a solution cell: tagged ``solution``, or nbgrader's ``solution`` metadata."""
    return "solution" in cell.metadata.get("tags", []) or bool(cell.metadata.get("nbgrader", {}).get("solution"))


def exercise_cells(nb) -> list[tuple[int, int, int]]:
    """``(k, solution cell index, check cell index)`` of every exercise of notebook ``nb``: a
    solution cell (tag ``solution``) and the next code cell, which checks exactly one exercise k.
    ValueError naming the cell when a notebook breaks that layout."""
    out = []
    for i, c in enumerate(nb.cells):
        if not is_solution(c):
            continue
        j = next((j for j in range(i + 1, len(nb.cells)) if nb.cells[j].cell_type == "code"), None)
        if j is None or is_solution(nb.cells[j]):
            raise ValueError(f"solution cell {i} is not followed by a check cell")
        ks = exercise_numbers(nb.cells[j].source)
        if len(ks) != 1:
            raise ValueError(f"check cell {j} checks {len(ks)} exercises (Exercise(k, ...) calls); give each its own cell")
        out.append((ks[0], i, j))
    return out


def nbgrader_metadata(nb, points: float = 1.0):
    """Notebook ``nb`` with nbgrader's cell metadata on every exercise's cells (in place; returned):
    the solution cell ``{"solution": true, "grade_id": "ex<k>-answer"}``, the check cell
    ``{"grade": true, "locked": true, "grade_id": "ex<k>-check", "points": ...}`` (points kept
    where a teacher set them). ``python -m sfaloc.artefact.student --tag NB`` writes it."""
    for k, i, j in exercise_cells(nb):
        nb.cells[i].metadata["nbgrader"] = {"grade": False, "grade_id": f"ex{k}-answer", "locked": False,
                                            "schema_version": 3, "solution": True}
        old = nb.cells[j].metadata.get("nbgrader", {})
        nb.cells[j].metadata["nbgrader"] = {"grade": True, "grade_id": f"ex{k}-check", "locked": True,
                                            "points": old.get("points", points), "schema_version": 3,
                                            "solution": False}
    return nb


def student_copy(nb):
    """A deep copy of notebook ``nb`` (nbformat node) with its solution cells blanked."""
    import copy

    out = copy.deepcopy(nb)
    for i, cell in enumerate(out.cells):
        if is_solution(cell):
            check = next((c.source for c in out.cells[i + 1:] if c.cell_type == "code" and not is_solution(c)), "")
            cell.source = prompt(cell.source, check) if cell.cell_type == "code" else PROMPT
            if cell.cell_type == "code":
                cell.outputs = []
                cell.execution_count = None
        elif cell.cell_type == "code" and HIDDEN_BEGIN in cell.source:
            cell.source = strip_hidden(cell.source)
            cell.outputs = []  # a teacher's run of it shows the verdict of the solution
            cell.execution_count = None
    return out


def without_solutions(nb):
    """A deep copy of executed notebook ``nb`` as a reader without the solutions sees it (the
    report's default): the solution cells are the student prompt, the checks lose their hidden
    tests and their verdicts (which would say the answer); every other cell keeps its outputs."""
    import copy

    out = copy.deepcopy(nb)
    for k, i, j in exercise_cells(out):
        sol, check = out.cells[i], out.cells[j]
        sol.source = prompt(sol.source, check.source)
        check.source = strip_hidden(check.source)
        sol.outputs, check.outputs = [], []
        sol.execution_count = check.execution_count = None
    return out


def write_student_copies(out_dir: Path) -> list[Path]:
    """Write a student copy of every numbered notebook into ``out_dir``; returns the paths.

    Every copy is made before the first is written, and ``out_dir`` is checked first
    (:func:`sfaloc.atomic.check_target`), so that a damaged notebook or an unwritable folder
    writes nothing (ValueError naming it); a folder this call made is removed if writing fails.
    Leftover temporary files of a killed earlier run are swept from ``out_dir``."""
    import nbformat

    from sfaloc.artefact.runbook import read_notebook

    out_dir = atomic.check_target(out_dir, "--out", folder=True)
    copies = [(out_dir / src.name, nbformat.writes(student_copy(read_notebook(src))))
              for src in notebook_files()]
    made = atomic.make_dirs(out_dir)
    try:
        atomic.sweep_stale(out_dir)
        for dest, text in copies:
            atomic.write_text(dest, text)
    except BaseException:
        atomic.remove_empty(made)
        raise
    return [dest for dest, _ in copies]


def main(argv=None) -> int:
    from sfaloc.process import ArgumentParser

    ap = ArgumentParser(prog="python -m sfaloc.artefact.student", description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=BUILD / "student", help="output folder")
    ap.add_argument("--tag", type=Path, nargs="+", metavar="NB",
                    help="instead: write nbgrader's metadata onto the exercise cells of these notebooks")
    args = ap.parse_args(argv)
    if args.tag:
        import nbformat

        from sfaloc.artefact.runbook import read_notebook
        try:
            tagged = [(nb, nbformat.writes(nbgrader_metadata(read_notebook(nb))) + "\n") for nb in args.tag]
        except ValueError as err:
            print(f"error: {atomic.one_line(err)}", file=sys.stderr)
            return 2
        for nb, text in tagged:
            atomic.write_text(nb, text)
            print(shown(nb))
        return 0
    try:
        written = write_student_copies(args.out)
    except ValueError as err:
        print(f"error: {atomic.one_line(err)}", file=sys.stderr)
        return 2
    except OSError as err:  # a write that failed after the checks (disk full, ...)
        print(f"error: {atomic.one_line(err)}; the student copies in {shown(args.out)} are incomplete, "
              "run again", file=sys.stderr)
        return 1
    for p in written:
        print(shown(p))
    return 0


if __name__ == "__main__":
    sys.exit(main())
