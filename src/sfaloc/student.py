"""Student copies of the notebooks: the text and code stay, the solution cells are blanked.

    python -m sfaloc.student --out build/student      (make student)

A teacher marks a cell as a solution with the cell tag ``solution``. In the student copy its
code is replaced by a short prompt; everything else (explanations, parameters, the cells that
compute the results the exercise refers to) is unchanged, so the copy runs up to the exercises.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import atomic
from .paths import NOTEBOOKS, ROOT

PROMPT = "# Exercise: write your solution here, then compare with the teacher's copy.\n"


def student_copy(nb):
    """A deep copy of notebook ``nb`` (nbformat node) with its solution cells blanked."""
    import copy

    out = copy.deepcopy(nb)
    for cell in out.cells:
        if "solution" in cell.metadata.get("tags", []):
            cell.source = PROMPT
            if cell.cell_type == "code":
                cell.outputs = []
                cell.execution_count = None
    return out


def write_student_copies(out_dir: Path) -> list[Path]:
    """Write a student copy of every numbered notebook into ``out_dir``; returns the paths."""
    import nbformat

    paths = []
    for src in sorted(NOTEBOOKS.glob("[0-9][0-9]-*.ipynb")):
        nb = nbformat.read(src, as_version=4)
        dest = Path(out_dir) / src.name
        atomic.write_text(dest, nbformat.writes(student_copy(nb)))
        paths.append(dest)
    return paths


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m sfaloc.student", description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "build" / "student", help="output folder")
    args = ap.parse_args(argv)
    for p in write_student_copies(args.out):
        print(p.relative_to(ROOT) if p.is_relative_to(ROOT) else p)
    return 0


if __name__ == "__main__":
    sys.exit(main())
