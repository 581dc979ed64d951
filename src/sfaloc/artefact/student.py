"""Student copies of the notebooks: the text and code stay, the solution cells are blanked.

    python -m sfaloc.artefact.student --out build/student      (make student)

A teacher marks a cell as a solution with the cell tag ``solution``. A solution cell only sets
named answers (``predicted_spacing = ...``); the untagged cell after it checks them with
:func:`check_exercise`. In the student copy the solution's code is replaced by a prompt that
names the answers to set; everything else (explanations, parameters, the cells that compute
the results the exercise refers to, the checks) is unchanged. So the student copy runs from top
to bottom: each check says "Exercise k: not yet" until its answers exist, and then whether they
are right.
"""
from __future__ import annotations

import inspect
import re
import sys
from pathlib import Path
from typing import Callable

from sfaloc import atomic
from sfaloc.paths import BUILD, NOTEBOOKS, shown

PROMPT = "# Exercise: write your solution here; the next cell checks it.\n"
_ANSWER = re.compile(r"^([A-Za-z_]\w*)\s*=(?!=)", re.MULTILINE)


def answer_names(source: str) -> list[str]:
    """The names a solution cell's code assigns at the top level (``name = ...``), in order."""
    seen = []
    for name in _ANSWER.findall(source):
        if name not in seen:
            seen.append(name)
    return seen


_CHECK_ARGS = re.compile(r"^def\s+\w+\(([^)]*)\)", re.MULTILINE)


def checked_answers(check_source: str) -> set[str]:
    """The answer names a check cell's functions take (``def check(predicted_spacing): ...``)."""
    return {a.strip().split(":")[0].split("=")[0].strip() for args in _CHECK_ARGS.findall(check_source)
            for a in args.split(",") if a.strip()}


def prompt(source: str, check_source: str = "") -> str:
    """The student copy's text for a solution cell whose code is ``source``: :data:`PROMPT` and
    the answers to set, e.g. ``# set: predicted_spacing`` — the names the solution assigns that
    the check cell's functions (``check_source``) take; all it assigns when no check is given."""
    names = answer_names(source)
    if check_source:
        wanted = checked_answers(check_source)
        names = [n for n in names if n in wanted]
    return PROMPT + (f"# set: {', '.join(names)}\n" if names else "")


def check_exercise(k: int, namespace: dict, check: Callable[..., None]) -> None:
    """Check exercise ``k``: call ``check`` with the answers its parameters name.

    ``namespace``: the notebook's ``globals()``. ``check(answer, ...)`` asserts that the answers
    are right. While an answer is missing (the student copy before it is solved) this prints
    "Exercise k: not yet" with the names to set; a wrong answer raises
    ``AssertionError("Exercise k: not yet - <why>")``, so that a teacher's copy with a wrong
    solution fails its run; a right one prints "Exercise k: correct".
    """
    names = list(inspect.signature(check).parameters)
    missing = [n for n in names if n not in namespace]
    if missing:
        print(f"Exercise {k}: not yet - set {', '.join(missing)} in the cell above, then run this cell again")
        return
    try:
        check(*(namespace[n] for n in names))
    except AssertionError as err:
        raise AssertionError(f"Exercise {k}: not yet - {err}") from None
    print(f"Exercise {k}: correct")


def student_copy(nb):
    """A deep copy of notebook ``nb`` (nbformat node) with its solution cells blanked."""
    import copy

    out = copy.deepcopy(nb)
    for i, cell in enumerate(out.cells):
        if "solution" in cell.metadata.get("tags", []):
            check = next((c.source for c in out.cells[i + 1:] if c.cell_type == "code"
                          and "solution" not in c.metadata.get("tags", [])), "")
            cell.source = prompt(cell.source, check) if cell.cell_type == "code" else PROMPT
            if cell.cell_type == "code":
                cell.outputs = []
                cell.execution_count = None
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
              for src in sorted(NOTEBOOKS.glob("[0-9][0-9]-*.ipynb"))]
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
    args = ap.parse_args(argv)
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
