"""Run one numbered notebook with a parameter profile, the way ``make`` does.

    python -m sfaloc.artefact.runbook notebooks/06-incremental.ipynb --profile paper --out build/paper/06-incremental.ipynb

Every notebook that declares them gets ``profile`` (the profile file's name) and ``dataset``
(the name of the profile's dataset, :mod:`sfaloc.profiles`). The profile's section named after
the notebook's stem (``06-incremental``) gives the rest; the notebook must declare each of its
keys in its ``parameters`` cell: papermill itself only warns about unknown names, and a silently
ignored parameter is how a run ends up reproducing the wrong thing.

The executed notebook is written to a temporary file and renamed onto ``--out`` only when
every cell succeeded. On failure the partly executed notebook is kept under
``build/<profile>/failed/`` for inspection, the failing cell is named, and the exit is non-zero.
"""
from __future__ import annotations

import argparse
import logging
import os
import sys
import time
from pathlib import Path

from sfaloc.paths import BUILD, NOTEBOOKS, shown
from sfaloc.profiles import dataset_names, notebook_section


def notebook_parameters(notebook: Path, profile: str) -> dict:
    """The parameters ``profile`` passes to ``notebook``: ``profile`` and ``dataset`` where declared,
    and the profile's section for the notebook."""
    import papermill

    declared = papermill.inspect_notebook(str(notebook))
    if not declared:
        raise ValueError(f"{notebook} has no cell tagged 'parameters'")
    section = notebook_section(profile, notebook.stem)
    params = {}
    if "profile" in declared:  # every notebook learns which profile runs it (where its files go)
        params["profile"] = profile
    if "dataset" in declared:  # ...and the world it works on (declared once, in the profile)
        params["dataset"] = dataset_names(profile)[0]
    for given in ("profile", "dataset"):
        if given in section:
            raise ValueError(f"params/{profile}.yaml section {notebook.stem!r} sets {given}; a profile's name is "
                             "its file name and its dataset is `dataset: name:`; remove that line")
    unknown = sorted(set(section) - set(declared))
    if unknown:
        raise ValueError(
            f"params/{profile}.yaml section {notebook.stem!r} sets {', '.join(unknown)}, which "
            f"{notebook.name} does not declare; declared: {', '.join(sorted(declared))}"
        )
    params.update(section)
    return params


def profile_parameters(notebook: str, profile: str) -> dict:
    """Every parameter of ``notebook`` (a stem, e.g. ``"06-incremental"``) as ``profile`` runs it:
    the defaults of its ``parameters`` cell updated with what ``params/<profile>.yaml`` passes."""
    import ast

    import papermill

    path = NOTEBOOKS / f"{notebook}.ipynb"
    declared = papermill.inspect_notebook(str(path))
    values = {k: ast.literal_eval(v["default"]) for k, v in declared.items()}
    values.update(notebook_parameters(path, profile))
    return values


def run(notebook: Path, profile: str, out: Path) -> int:
    """Execute ``notebook`` with ``profile`` into ``out``; returns a process exit code."""
    import papermill
    from papermill.exceptions import PapermillExecutionError

    notebook = Path(notebook).resolve()
    out = Path(out).resolve()
    params = notebook_parameters(notebook, profile)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.stem}.running.ipynb")
    # papermill forwards the notebook's printed output through the `papermill` logger.
    logging.basicConfig(level=logging.WARNING, format="%(message)s")
    pm_log = logging.getLogger("papermill")
    pm_log.setLevel(logging.INFO)
    # Keep the notebook's own output, drop papermill's per-cell "Executing Cell n" banners.
    pm_log.addFilter(lambda rec: not str(rec.getMessage()).startswith(("Executing Cell", "Ending Cell", "Executing notebook", "Input Notebook", "Output Notebook", "Black is not installed", "Executing:")))
    os.environ["SFALOC_BATCH"] = "1"  # notebooks print coarse progress lines instead of bars
    os.environ.setdefault("TQDM_DISABLE", "1")
    rel = shown(notebook)
    print(f"[run] {rel} ({profile}) ...", flush=True)
    t0 = time.perf_counter()
    try:
        papermill.execute_notebook(
            str(notebook), str(tmp), parameters=params, kernel_name="python3",
            cwd=str(NOTEBOOKS), progress_bar=False, log_output=True,
        )
    except PapermillExecutionError as err:
        failed = BUILD / profile / "failed" / notebook.name
        failed.parent.mkdir(parents=True, exist_ok=True)
        if tmp.exists():
            os.replace(tmp, failed)
        print(
            f"[FAILED] {rel} ({profile}): cell {err.exec_count} raised {err.ename}: {err.evalue}\n"
            f"         the partly executed notebook is kept at {shown(failed)}",
            file=sys.stderr, flush=True,
        )
        return 1
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    os.replace(tmp, out)
    print(f"[done] {rel} ({profile}) in {time.perf_counter() - t0:.0f} s -> {shown(out)}", flush=True)
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m sfaloc.artefact.runbook", description=__doc__.split("\n\n")[0])
    ap.add_argument("notebook", type=Path, help="notebook to execute, e.g. notebooks/01-dataset.ipynb")
    ap.add_argument("--profile", required=True, help="parameter profile: quick or paper (params/<profile>.yaml)")
    ap.add_argument("--out", type=Path, required=True, help="where the executed notebook goes (under build/)")
    args = ap.parse_args(argv)
    try:
        return run(args.notebook, args.profile, args.out)
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
