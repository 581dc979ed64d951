"""The course as a teacher plans it: every notebook's exercises and what running it takes, drawn
from the notebooks and from measured runs, for the teacher's guide (``docs/teachers.md``).

:func:`exercise_rows` reads the numbered list of each notebook's ``## Exercises`` section (each
item starts with its kind in italics: *Derive.*, *Predict, then run.*, *Read the results.*) and
the answers its check cell takes; :func:`time_rows` the wall time of each notebook's last run on a
profile (:mod:`sfaloc.artefact.steps` records, written by ``make quick``). :func:`fill_guide` puts
both tables into the guide between their markers (``make readme``, or ``python -m
sfaloc.artefact.course`` after editing an exercise); a test keeps the exercise table in step with
the notebooks.
"""
from __future__ import annotations

import re
from pathlib import Path

from sfaloc.paths import notebook_files

#: where an exercise of each kind fits in a course (the guide states this rule once)
SETTING = {"derive": "lecture", "predict, then run": "lab", "read the results": "homework"}
EXERCISES_START, EXERCISES_END = "<!-- course-exercises:start -->", "<!-- course-exercises:end -->"
TIMES_START, TIMES_END = "<!-- course-times:start -->", "<!-- course-times:end -->"
_ITEM = re.compile(r"^(\d+)\.\s+\*([^*]+?)\.?\*\s*(.*?)(?=^\d+\.\s|\Z)", re.MULTILINE | re.DOTALL)


def exercises(nb) -> list[dict]:
    """``{"k", "kind", "question", "answers"}`` for each exercise of notebook ``nb`` (nbformat node),
    in order: the kind and the question's first sentence from the Exercises list, the answers
    from its check cell. ValueError if the list and the checks disagree."""
    from sfaloc.artefact.student import checked_answers, exercise_cells

    md = "\n".join(c.source for c in nb.cells if c.cell_type == "markdown" and "## Exercises" in c.source)
    items = {int(k): (kind.strip(), " ".join(text.split())) for k, kind, text in _ITEM.findall(md)}
    out = []
    for k, _, j in exercise_cells(nb):
        if k not in items:
            raise ValueError(f"exercise {k} is checked but not in the Exercises list (`{k}. *Kind.* question`)")
        kind, text = items[k]
        first = re.split(r"(?<=[.?])\s", text, maxsplit=1)[0]
        out.append({"k": k, "kind": kind.lower(), "question": first, "answers": checked_answers(nb.cells[j].source)})
    return out


def exercise_rows(notebooks: list[Path] | None = None) -> list[str]:
    """The guide's exercise table (Markdown lines): notebook, exercise, kind, setting, answers, question."""
    from sfaloc.artefact.runbook import read_notebook

    rows = ["| notebook | # | kind | fits | answers | the question begins |", "|---|---|---|---|---|---|"]
    for path in notebooks or notebook_files():
        for e in exercises(read_notebook(path)):
            q = e["question"].replace("|", "\\|")
            rows.append(f"| {path.stem} | {e['k']} | {e['kind']} | {SETTING.get(e['kind'], '-')} | "
                        f"{', '.join(f'`{a}`' for a in e['answers'])} | {q} |")
    return rows


def time_rows(profile: str = "quick", build: Path | None = None) -> list[str] | None:
    """The guide's run-time table from the step records of ``profile`` (notebook, wall time,
    peak memory, the CPU); None while a notebook of ``notebooks/`` has no record yet (a chain
    such as ``make quick`` records them all; one notebook run alone would leave a table of one row)."""
    from sfaloc.artefact.steps import read_records

    records = {k: v for k, v in read_records(profile, build).items() if re.match(r"\d\d-", k)}
    if not records or {p.stem for p in notebook_files()} - set(records):
        return None
    rows = [f"| notebook | run time on the {profile} profile | peak memory |", "|---|---|---|"]
    for name, r in sorted(records.items()):
        took = f"{r['wall_s']:.0f} s" if r["wall_s"] < 120 else f"{r['wall_s'] / 60:.1f} min"
        rows.append(f"| {name} | {took} | {r['peak_memory_mb']:.0f} MB |")
    cpus = sorted({r.get("cpu", "") for r in records.values()} - {""})
    if cpus:
        rows.append("")
        rows.append(f"Measured by `make {profile}` on {', '.join(cpus)}; the datasets were rendered beforehand.")
    return rows


def fill_guide(text: str, build: Path | None = None) -> str:
    """The guide ``text`` with its exercise table refreshed and, when the quick profile's step
    records exist under ``build`` (default build/), its run-time table."""
    from sfaloc.artefact.prose import replace_block

    try:
        text = replace_block(text, EXERCISES_START, EXERCISES_END, exercise_rows())
        times = time_rows("quick", build)
        return replace_block(text, TIMES_START, TIMES_END, times) if times else text
    except ValueError as err:
        raise ValueError(f"the guide {err}; restore docs/teachers.md (git checkout)") from None


def main(argv=None) -> int:
    import sys

    from sfaloc import atomic
    from sfaloc.paths import ROOT, shown
    from sfaloc.process import ArgumentParser

    ap = ArgumentParser(prog="python -m sfaloc.artefact.course", description=__doc__.split("\n\n")[0])
    ap.add_argument("--guide", type=Path, default=ROOT / "docs" / "teachers.md", help="the guide to fill")
    ap.add_argument("--build", type=Path, default=None, help="the build folder of the step records (default build/)")
    args = ap.parse_args(argv)
    try:
        text = fill_guide(atomic.read_text(args.guide, "restore it (git checkout docs/teachers.md)"), args.build)
    except ValueError as err:
        print(f"error: {atomic.one_line(err)}", file=sys.stderr)
        return 2
    atomic.write_text(args.guide, text)
    print(shown(args.guide))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
