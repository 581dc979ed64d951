"""Grade students' notebooks: every submitted solution run in the grader's copy, one CSV of scores.

    python -m sfaloc.artefact.grade SUBMISSIONS [--out build/grades.csv] [--timeout 900]
    make grade SUBMISSIONS=dir

``SUBMISSIONS/<student>/<NN-name>.ipynb``: one folder per student (nbgrader's layout, without the
assignment level), holding that student's copies of any of the numbered notebooks. Only the
student's **solution cells** are taken (matched by their nbgrader ``grade_id``, else by order):
they go into the grader's copy (``notebooks/``, with the checks and their hidden tests), so a
check a student edited or deleted still runs as the teacher wrote it. Each notebook runs on its
own in a fresh temporary folder, its figures and tables written there (the notebook's ``out``),
time-limited (``--timeout`` seconds for the whole notebook) and without network where Linux
allows it (a network namespace, ``unshare -n``). A cell that fails does not stop the run: every
check runs, and a missing or wrong answer scores 0. The verdicts are read from the check cells'
own outputs ("Exercise k: correct" / "not yet"). The grader guards against a check that was
edited or deleted, not against code written to fool the kernel it shares.

The CSV (``--out``) has one row per student, notebook and exercise: ``student, notebook,
exercise, status, score, points``, status one of ``correct``, ``wrong``, ``not answered``,
``not run`` (its check never ran), and one row with exercise ``-`` for a notebook that could not
be graded (unreadable, unknown, timed out, its kernel died), which says why. Exit 0 when every
notebook was graded (whatever the scores), 1 when one could not be, 2 for bad input.

Why our own grader and not nbgrader or otter-grader: both bring a server, a database or a
container runtime that a `make`-driven course on one machine does not need. We follow nbgrader's
conventions, so that a teacher who uses it on a JupyterHub can take the notebooks as they are:
its cell metadata (``nbgrader.solution`` / ``grade`` / ``grade_id`` / ``points``) and its
``### BEGIN HIDDEN TESTS`` markers (:mod:`sfaloc.artefact.exercise`).
"""
from __future__ import annotations

import copy
import csv
import io
import os
import shutil
import signal
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

from sfaloc import atomic
from sfaloc.artefact.student import exercise_cells, is_solution
from sfaloc.paths import BUILD, NOTEBOOKS, shown

COLUMNS = ("student", "notebook", "exercise", "status", "score", "points")


@dataclass
class Row:
    student: str
    notebook: str
    exercise: str
    status: str
    score: float
    points: float


def graded_exercises(nb) -> dict[int, float]:
    """``{k: points}`` of every exercise of notebook ``nb``: its check cell's nbgrader ``points``
    (1 by default)."""
    return {k: float(nb.cells[j].metadata.get("nbgrader", {}).get("points", 1)) for k, _, j in exercise_cells(nb)}


def graded_copy(source_nb, submitted_nb, out_dir: Path):
    """The grader's copy ``source_nb`` with the submission's solution cells in place of its own,
    and ``out`` set to ``out_dir`` after the parameters cell (papermill's convention: a cell tagged
    ``injected-parameters``). A solution cell the submission lacks becomes the student prompt, so
    its answers count as not answered."""
    from nbformat import v4

    from sfaloc.artefact.student import prompt

    nb = copy.deepcopy(source_nb)
    theirs = [c for c in submitted_nb.cells if c.cell_type == "code" and is_solution(c)]
    by_id = {c.metadata.get("nbgrader", {}).get("grade_id"): c for c in theirs}
    by_id.pop(None, None)
    solutions = [c for c in nb.cells if c.cell_type == "code" and is_solution(c)]
    for i, cell in enumerate(solutions):
        gid = cell.metadata.get("nbgrader", {}).get("grade_id")
        mine = by_id.get(gid) if gid else None
        if mine is None and not by_id and i < len(theirs):
            mine = theirs[i]  # a submission without nbgrader metadata: solutions in order
        cell.source = mine.source if mine is not None else prompt(cell.source)
    at = next((i for i, c in enumerate(nb.cells) if "parameters" in c.metadata.get("tags", [])), -1)
    injected = v4.new_code_cell(f"out = {str(out_dir)!r}  # grading: figures and tables go to a temporary folder")
    injected.metadata["tags"] = ["injected-parameters"]
    nb.cells.insert(at + 1, injected)
    return nb


def _isolation() -> list[str]:
    """The command prefix that runs a process without network: ``unshare -n`` (as root) or
    ``unshare -rn`` (a user namespace), whichever works here; [] if neither does."""
    exe = shutil.which("unshare")
    if not exe:
        return []
    for flags in (["-n"], ["-rn"]):
        try:
            if subprocess.run([exe, *flags, "true"], capture_output=True, timeout=10).returncode == 0:
                return [exe, *flags]
        except (OSError, subprocess.TimeoutExpired):
            pass
    return []


def execute(path: Path, cell_timeout: int) -> None:
    """Run notebook ``path`` in its folder, every cell even after a failing one; the executed
    notebook replaces it."""
    import nbformat
    from jupyter_client import KernelManager
    from nbclient import NotebookClient

    nb = nbformat.read(path, as_version=4)
    # the kernel talks over Unix sockets in the notebook's folder: a network namespace has no
    # loopback interface up, so TCP on localhost would not connect
    km = KernelManager(kernel_name="python3", transport="ipc", ip=str(path.parent / "kernel"))
    client = NotebookClient(nb, km=km, timeout=cell_timeout, allow_errors=True,
                            resources={"metadata": {"path": str(path.parent)}})
    client.execute()
    atomic.write_text(path, nbformat.writes(nb))


def verdicts(executed_nb) -> dict[int, str]:
    """``{k: status}`` read from the outputs of the executed notebook's check cells: ``correct``,
    ``wrong`` (its AssertionError), ``not answered`` ("not yet - set ..."); an exercise whose check
    cell printed none of them (it did not run, or failed otherwise) is left out."""
    out = {}
    for k, _, j in exercise_cells(executed_nb):
        text = "".join(o.get("text", "") if o.get("output_type") == "stream"
                       else f"{o.get('ename', '')}: {o.get('evalue', '')}" if o.get("output_type") == "error"
                       else "" for o in executed_nb.cells[j].get("outputs", []))
        if f"Exercise {k}: correct" in text:
            out[k] = "correct"
        elif f"AssertionError: Exercise {k}: not yet" in text:
            out[k] = "wrong"
        elif f"Exercise {k}: not yet - set " in text:
            out[k] = "not answered"
    return out


def grade_notebook(student: str, source: Path, submitted: Path, timeout: int, isolation: list[str]) -> list[Row]:
    """The rows of one submitted notebook: one per exercise of the grader's copy ``source``, or
    one row (exercise ``-``) saying why the notebook could not be graded."""
    import nbformat

    from sfaloc.artefact.runbook import read_notebook

    name = submitted.name
    src_nb = read_notebook(source)
    exercises = graded_exercises(src_nb)
    total = sum(exercises.values())

    def failed(why: str) -> list[Row]:
        return [Row(student, name, "-", why, 0.0, total)]

    try:
        sub_nb = read_notebook(submitted, remedy="ask the student for the notebook again")
    except ValueError as err:
        return failed(f"could not be read: {atomic.one_line(err)}")
    with tempfile.TemporaryDirectory(prefix=f"grade-{student}-") as tmp:
        work = Path(tmp)
        nb_path = work / name
        atomic.write_text(nb_path, nbformat.writes(graded_copy(src_nb, sub_nb, work / "out")))
        cmd = [*isolation, sys.executable, "-m", "sfaloc.artefact.grade", "--execute", str(nb_path),
               "--timeout", str(timeout)]
        try:
            proc = subprocess.Popen(cmd, cwd=work, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                    text=True, start_new_session=True)
            try:
                out, _ = proc.communicate(timeout=timeout)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.communicate()
                return failed(f"did not finish in {timeout} s (time limit; --timeout)")
        except OSError as err:
            return failed(f"could not be run: {err}")
        if proc.returncode != 0:
            last = (out or "").strip().splitlines()[-1:] or ["no output"]
            return failed(f"the notebook could not be run (exit {proc.returncode}: {last[0][:200]})")
        found = verdicts(nbformat.read(nb_path, as_version=4))
    rows = []
    for k, points in sorted(exercises.items()):
        status = found.get(k, "not run")
        rows.append(Row(student, name, str(k), status, points if status == "correct" else 0.0, points))
    return rows


def grade(submissions: Path, source: Path = NOTEBOOKS, timeout: int = 900) -> list[Row]:
    """Grade every ``submissions/<student>/*.ipynb`` against the grader's copies in ``source``.
    ValueError if ``submissions`` holds no student folder with a notebook."""
    if not submissions.is_dir():
        raise ValueError(f"the submissions folder {shown(submissions)} is not a folder; give the folder of one "
                         "folder per student (SUBMISSIONS/<student>/<NN-name>.ipynb)")
    students = sorted(p for p in submissions.iterdir() if p.is_dir() and not p.name.startswith("."))
    if not any(any(s.glob("*.ipynb")) for s in students):
        raise ValueError(f"{shown(submissions)} has no <student>/<notebook>.ipynb; put each student's "
                         "notebooks in a folder named after the student")
    isolation = _isolation()
    if not isolation:
        print("note: no network namespace here (unshare -n fails): the notebooks run with the network",
              file=sys.stderr)
    rows = []
    for student in students:
        for sub in sorted(student.glob("*.ipynb")):
            src = source / sub.name
            if not src.exists():
                rows.append(Row(student.name, sub.name, "-", f"unknown notebook (not one of {shown(source)})", 0.0, 0.0))
                continue
            print(f"grading {student.name}/{sub.name}", file=sys.stderr, flush=True)
            rows.extend(grade_notebook(student.name, src, sub, timeout, isolation))
    return rows


def write_csv(rows: list[Row], path: Path) -> Path:
    """The scores as CSV at ``path`` (written whole, or not at all)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    for r in rows:
        w.writerow([r.student, r.notebook, r.exercise, r.status, f"{r.score:g}", f"{r.points:g}"])
    return atomic.write_text(path, buf.getvalue())


def main(argv=None) -> int:
    import argparse

    from sfaloc.process import ArgumentParser, exit_on_sigterm

    ap = ArgumentParser(prog="python -m sfaloc.artefact.grade", description=__doc__.split("\n\n")[0])
    ap.add_argument("submissions", type=Path, nargs="?", help="folder of <student>/<NN-name>.ipynb")
    ap.add_argument("--out", type=Path, default=BUILD / "grades.csv", help="the CSV of scores")
    ap.add_argument("--source", type=Path, default=NOTEBOOKS, help="the grader's copies (default: notebooks/)")
    ap.add_argument("--timeout", type=int, default=900, help="seconds one notebook may run (default 900)")
    ap.add_argument("--execute", type=Path, help=argparse.SUPPRESS)  # the child process of grade_notebook
    args = ap.parse_args(argv)
    if args.execute:  # the child process of grade_notebook
        execute(args.execute, args.timeout)
        return 0
    exit_on_sigterm()
    if args.submissions is None:
        ap.error("give the submissions folder (make grade SUBMISSIONS=dir)")
    if args.timeout < 1:
        ap.error(f"--timeout must be at least 1 second, got {args.timeout}")
    try:
        args.out = atomic.check_target(args.out, "--out")
        rows = grade(args.submissions, args.source, args.timeout)
    except ValueError as err:
        print(f"error: {atomic.one_line(err)}", file=sys.stderr)
        return 2
    write_csv(rows, args.out)
    for student in dict.fromkeys(r.student for r in rows):
        mine = [r for r in rows if r.student == student]
        print(f"{student}: {sum(r.score for r in mine):g} of {sum(r.points for r in mine):g} points")
    print(shown(args.out))
    return 1 if any(r.exercise == "-" for r in rows) else 0


if __name__ == "__main__":
    sys.exit(main())
