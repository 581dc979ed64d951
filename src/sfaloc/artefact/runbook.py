"""Run one numbered notebook with a parameter profile, the way ``make`` does.

    python -m sfaloc.artefact.runbook notebooks/06-incremental.ipynb --profile paper --out build/paper/06-incremental.ipynb

Every notebook that declares them gets ``profile`` (the profile file's name) and ``dataset``
(the name of the profile's dataset, :mod:`sfaloc.profiles`). The profile's section named after
the notebook's stem (``06-incremental``) gives the rest; the notebook must declare each of its
keys in its ``parameters`` cell: papermill itself only warns about unknown names, and a silently
ignored parameter is how a run ends up reproducing the wrong thing.

The executed notebook is written to a temporary file and renamed onto ``--out`` only when
every cell succeeded. On failure the partly executed notebook is kept under
``build/<profile>/failed/`` for inspection, the failing cell is named, and the exit is 1.

Bad input (a missing or damaged notebook, one without a ``parameters`` cell, an unknown or
malformed profile, an ``--out`` that cannot be written) is refused before anything runs, with
one line ``error: ...`` that names the culprit, and exit 2. SIGTERM (a cancelled CI job, ``make``
stopped) ends the run like an error: the temporary notebook and the folders the run made are
removed, and the exit is 143. Temporary files of runs killed outright are swept from the
``--out`` folder by the next run (:func:`sfaloc.atomic.sweep_stale`).
"""
from __future__ import annotations

import contextlib
import json
import logging
import os
import sys
import time
from pathlib import Path

from sfaloc import atomic
from sfaloc.artefact.steps import done_line, peak_memory_mb, write_record
from sfaloc.process import ArgumentParser, Terminated, exit_on_sigterm, restore_signals
from sfaloc.paths import BUILD, NOTEBOOKS, figures_dir, shown
from sfaloc.profiles import dataset_names, model_section, notebook_section


def read_notebook(path: Path, remedy: str = "restore it (git checkout) or give another notebook"):
    """The notebook at ``path`` (nbformat 4 node); raises ValueError naming the file, what is
    wrong with it (missing, a folder, not UTF-8, not JSON, not a Jupyter notebook) and ``remedy``."""
    where = f"notebook {shown(path)}"
    if not path.exists():
        raise ValueError(f"{where} does not exist; give the path of a .ipynb file, e.g. notebooks/01-dataset.ipynb")
    if path.is_dir():
        raise ValueError(f"{where} is a folder; give the path of a .ipynb file in it")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ValueError(f"{where} is not a text file (not UTF-8): damaged; {remedy}") from None
    except OSError as err:
        raise ValueError(f"{where} cannot be read ({err.strerror}); {remedy}") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as err:
        raise ValueError(f"{where} is not valid JSON ({err.msg}, line {err.lineno} column {err.colno}): "
                         f"damaged or truncated; {remedy}") from None
    if not isinstance(data, dict) or "nbformat" not in data:
        raise ValueError(f"{where} is JSON but not a Jupyter notebook (no 'nbformat' version); {remedy}")
    import nbformat  # here, not above: the checks before need none of its ~0.2 s import

    try:
        return nbformat.reads(text, as_version=4)
    except Exception as err:  # nbformat raises several kinds (ValidationError, NBFormatError, KeyError...)
        raise ValueError(f"{where} is not a valid Jupyter notebook ({atomic.one_line(err)}); {remedy}") from None


_TYPES = {"int": (int,), "float": (int, float), "str": (str,), "bool": (bool,), "list": (list,), "dict": (dict,)}


def _wrong_type(spec: dict, value) -> str | None:
    """The declared type (``"int"``, ...) that ``value`` lacks, for a parameter papermill inspected
    as ``spec``; None when it has it, or when the annotation is one we do not check (none, unions)."""
    want = str(spec.get("inferred_type_name", "")).strip()
    ok = _TYPES.get(want)
    if ok is None or (isinstance(value, ok) and not (isinstance(value, bool) and bool not in ok)):
        return None
    return want


def _check_types(notebook: Path, declared: dict, section: dict, profile: str) -> None:
    """Each value of a profile's section has its parameter's declared type (``name: int = 3``), or
    a ValueError names the parameter, what it got and what it needs."""
    for name, value in section.items():
        want = _wrong_type(declared[name], value)
        if want:
            raise ValueError(f"params/{profile}.yaml section {notebook.stem!r}: {name} must be {want} "
                             f"({notebook.name} declares `{name}: {want}`), got {value!r}")


def check_parameters(notebook: str, namespace: dict) -> None:
    """The first line of a notebook's set-up: each parameter its ``parameters`` cell declares
    (``name: int = 3``) has that type in ``namespace`` (the notebook's ``globals()``), whoever set
    it (a profile, ``papermill -p``, a reader editing the cell); else a TypeError names the
    parameter, what it got and how to give it. ``notebook``: its stem, e.g. ``"06-incremental"``."""
    import papermill

    declared = papermill.inspect_notebook(str(NOTEBOOKS / f"{notebook}.ipynb"))
    for name, spec in declared.items():
        want = _wrong_type(spec, namespace[name]) if name in namespace else None
        if want:
            value = namespace[name]
            raise TypeError(f"parameter {name} must be {want} ({notebook} declares `{name}: {want}`), got {value!r} "
                            f"({type(value).__name__}); give it as e.g. papermill -p {name} {spec.get('default')} "
                            "or in the profile's section for the notebook")


def notebook_parameters(notebook: Path, profile: str) -> dict:
    """The parameters ``profile`` passes to ``notebook``: ``profile`` and ``dataset`` where declared,
    the profile's ``model:`` sizes the notebook declares, and the profile's section for the notebook
    (which may set a model size again, for that notebook only)."""
    import papermill

    declared = papermill.inspect_notebook(str(notebook))
    if not declared:
        raise ValueError(f"notebook {shown(notebook)} has no cell tagged 'parameters' (or declares nothing in "
                         "it); tag the cell of its parameters 'parameters', one `name: type = default` per line")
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
    if "out" in section:  # where files go is the user's to say, on the command line, not a profile's
        raise ValueError(f"params/{profile}.yaml section {notebook.stem!r} sets out; a profile's files go to its own "
                         "folder (figures/ or build/<profile>/figures/); pass another folder on the command line "
                         "(papermill -p out DIR) and remove that line")
    unknown = sorted(set(section) - set(declared))
    if unknown:
        raise ValueError(
            f"params/{profile}.yaml section {notebook.stem!r} sets {', '.join(unknown)}, which "
            f"{notebook.name} does not declare; declared: {', '.join(sorted(declared))}"
        )
    _check_types(notebook, declared, section, profile)
    params.update({k: v for k, v in model_section(profile).items() if k in declared})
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


def check_run(notebook: Path, profile: str, out: Path) -> dict:
    """Everything :func:`run` checks before it runs: the profile (known, valid), ``out`` (an
    ``.ipynb`` path that can be written, not the notebook itself), the notebook (readable, a
    notebook, with a ``parameters`` cell) and the profile's section for it (declared by the
    notebook). Returns the parameters; raises ValueError naming the culprit."""
    # The cheap checks first: the notebook's validation takes nbformat and its parameters papermill,
    # whose imports (~0.2 and ~0.4 s here) would otherwise be most of what a refused command takes.
    notebook_section(profile, notebook.stem)
    atomic.check_target(out, "--out")
    if out.suffix != ".ipynb":
        raise ValueError(f"--out {shown(out)} does not end in .ipynb; the executed notebook is a notebook "
                         f"(e.g. build/{profile}/{notebook.name})")
    if out == notebook:
        raise ValueError(f"--out {shown(out)} is the notebook itself; notebooks stay without outputs, "
                         f"write the executed copy elsewhere (e.g. build/{profile}/{notebook.name})")
    read_notebook(notebook)
    return notebook_parameters(notebook, profile)


@contextlib.contextmanager
def progress_console(path: Path, prefix: str, poll_s: float = 0.5):
    """While the block runs, every line appended to ``path`` (the kernel's progress,
    :func:`sfaloc.progress.note`) is printed here as ``  <prefix> | line``; the file is removed
    at the end. The kernel finds the file through :data:`sfaloc.progress.CHANNEL`."""
    import threading

    from sfaloc.progress import CHANNEL

    path.write_text("")
    before = os.environ.get(CHANNEL)
    os.environ[CHANNEL] = str(path)  # inherited by the kernel papermill starts
    stop = threading.Event()

    def pump():
        buf = b""
        with path.open("rb") as fh:
            while True:
                chunk = fh.read()
                if chunk:
                    *lines, buf = (buf + chunk).split(b"\n")  # a part-written line waits in buf
                    for line in lines:
                        print(f"  {prefix} | {line.decode('utf-8', 'replace')}", flush=True)
                    continue
                if stop.is_set():
                    break
                stop.wait(poll_s)
        if buf:
            print(f"  {prefix} | {buf.decode('utf-8', 'replace')}", flush=True)

    thread = threading.Thread(target=pump, daemon=True)
    thread.start()
    try:
        yield path
    finally:
        stop.set()
        thread.join(timeout=5)
        if before is None:
            os.environ.pop(CHANNEL, None)
        else:
            os.environ[CHANNEL] = before
        path.unlink(missing_ok=True)


def _put_back(path: Path, kept: bytes | None) -> None:
    """``path`` as it was before the run: its old bytes, or no file if there was none."""
    try:
        if kept is None:
            path.unlink(missing_ok=True)
        elif not path.is_file() or path.read_bytes() != kept:
            with atomic.atomic_path(path) as tmp:
                tmp.write_bytes(kept)
    except OSError:
        pass  # the folder is gone or read-only: nothing of the aborted run to take back


class _CellFailed(Exception):
    """A cell raised; the partly executed notebook has been moved to ``failed``."""


def run(notebook: Path, profile: str, out: Path) -> int:
    """Execute ``notebook`` with ``profile`` into ``out``; returns a process exit code.

    Raises ValueError (before anything is written) for bad input, see :func:`check_run`."""
    notebook = Path(notebook).resolve()
    out = Path(out).resolve()
    params = check_run(notebook, profile, out)
    import papermill  # loaded already by check_run's last check (the notebook's parameters)
    from papermill.exceptions import PapermillExecutionError

    from sfaloc.artefact import kernels

    kernels.install()  # a kernel that dies as it starts (a port taken meanwhile) is started again

    made = atomic.make_dirs(out.parent)
    atomic.sweep_stale(out.parent)  # temporaries of runs killed outright
    # The page keeps what the notebook prints; the console gets its progress (sfaloc.progress.note),
    # each line prefixed by the notebook's number, as make runs several notebooks at once (JOBS).
    logging.basicConfig(level=logging.WARNING, format="%(message)s")
    os.environ["SFALOC_BATCH"] = "1"  # notebooks print coarse progress lines instead of bars
    os.environ.setdefault("TQDM_DISABLE", "1")
    rel = shown(notebook)
    print(f"[run] {rel} ({profile}) ...", flush=True)
    t0 = time.perf_counter()
    # The notebook records its provenance as it runs (plotting.set_context); a run that does not
    # finish must not leave its record in place of the last complete run's.
    provenance = figures_dir(profile, create=False) / f"provenance-{notebook.stem}.json"
    kept = provenance.read_bytes() if provenance.is_file() else None
    try:
        with atomic.atomic_path(out) as tmp:  # renamed onto `out` only if every cell succeeded
            try:
                with progress_console(out.parent / f".{notebook.stem}.progress", notebook.name[:2]):
                    papermill.execute_notebook(
                        str(notebook), str(tmp), parameters=params, kernel_name="python3",
                        cwd=str(NOTEBOOKS), progress_bar=False, log_output=False,
                        # Stop the kernel at once when done or stopped (SIGTERM): a graceful shutdown of a
                        # kernel busy in a cell makes it print a traceback, and there is nothing to wait for.
                        shutdown_kernel="immediate",
                    )
            except PapermillExecutionError as err:
                failed = BUILD / profile / "failed" / notebook.name
                failed.parent.mkdir(parents=True, exist_ok=True)
                if tmp.exists():
                    os.replace(tmp, failed)
                raise _CellFailed(
                    f"[FAILED] {rel} ({profile}): cell {err.exec_count} raised {err.ename}: {err.evalue}\n"
                    f"         the partly executed notebook is kept at {shown(failed)}") from None
    except _CellFailed as err:
        _put_back(provenance, kept)
        atomic.remove_empty(made)
        print(err, file=sys.stderr, flush=True)
        return 1
    except BaseException:
        _put_back(provenance, kept)
        atomic.remove_empty(made)
        raise
    wall, peak = time.perf_counter() - t0, peak_memory_mb()
    if out.parent == (BUILD / profile).resolve():  # a step of the profile's chain (not an ad-hoc --out)
        write_record(profile, notebook.stem, wall, peak, build=BUILD)
    print(f"{done_line(rel, profile, wall, peak)} -> {shown(out)}", flush=True)
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = ArgumentParser(prog="python -m sfaloc.artefact.runbook", description=__doc__.split("\n\n")[0])
    ap.add_argument("notebook", type=Path, help="notebook to execute, e.g. notebooks/01-dataset.ipynb")
    ap.add_argument("--profile", required=True, help="parameter profile: quick or paper (params/<profile>.yaml)")
    ap.add_argument("--out", type=Path, required=True, help="where the executed notebook goes (under build/)")
    args = ap.parse_args(argv)
    previous = exit_on_sigterm()
    try:
        return run(args.notebook, args.profile, args.out)
    except ValueError as err:
        print(f"error: {atomic.one_line(err)}", file=sys.stderr)
        return 2
    except OSError as err:  # a write that failed after the checks (disk full, a folder removed)
        print(f"error: {atomic.one_line(err)}; nothing was written to {shown(args.out)}", file=sys.stderr)
        return 1
    except Terminated as stop:
        print(f"error: {shown(args.notebook)} {stop.how}; nothing was written to {shown(args.out)}", file=sys.stderr)
        return stop.code
    except KeyboardInterrupt:
        print(f"error: {shown(args.notebook)} interrupted; nothing was written to {shown(args.out)}", file=sys.stderr)
        return 130
    finally:
        restore_signals(previous)


if __name__ == "__main__":
    sys.exit(main())
