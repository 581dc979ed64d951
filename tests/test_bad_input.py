"""Every door of the artefact layer refuses bad input the same way: one line ``error: ...`` on
stderr that names the culprit, exit 2, no traceback, and nothing written.

Each case runs the real command in a subprocess with exactly one bad input in a temporary folder
(a control per command checks that the same set-up without the bad input succeeds) and compares
the folder's contents before and after. ``SFALOC_PARAMS`` points the commands at the test's
profiles; the report, the student copies and the tools get their folders as options, so that
nothing touches the checkout's data/, params/, build/ or figures/.

Read-only folders: as root, permission bits do not stop a write, so the command runs without
the capabilities that override them (CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH).
"""
from __future__ import annotations

import base64
import ctypes
import hashlib
import json
import os
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import nbformat
from bench_inputs import write_bench  # tests/bench_inputs.py
import pytest
from tools_loader import load_tool  # tests/tools_loader.py
from nbformat import v4

ROOT = Path(__file__).resolve().parents[1]
PROFILE = "badinput"  # a name no checkout uses: its build/<profile>/ must never appear
COMMANDS = {
    "runbook": ["-m", "sfaloc.artefact.runbook"],
    "report": ["-m", "sfaloc.artefact.report"],
    "student": ["-m", "sfaloc.artefact.student"],
    "compare": [str(ROOT / "tools" / "compare_results.py")],
    "readme": [str(ROOT / "tools" / "update_readme.py")],
    "dataset": ["-m", "sfaloc.world.dataset"],
}
PNG = base64.b64decode("iVBORw0KGgoAAAANSUhEUgAAAAIAAAACCAIAAAD91JpzAAAAFklEQVR4nGP8z8DAwMDAxMDAwMDAAAANHQEDasKb6QAAAABJRU5ErkJggg==")  # 2 x 2, valid


def _without_root_override():
    """preexec_fn: drop the capabilities that let root write into read-only folders, so that a
    read-only folder is read-only for the command (the bounding set shapes root's capabilities
    after exec)."""
    libc = ctypes.CDLL(None, use_errno=True)
    for cap in (1, 2):  # CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH
        if libc.prctl(24, cap, 0, 0, 0) != 0:  # PR_CAPBSET_DROP
            raise OSError(ctypes.get_errno(), "prctl(PR_CAPBSET_DROP)")


class Box:
    """A temporary folder with a profile, notebooks, builds and tables to break one at a time."""

    def __init__(self, root: Path):
        self.root = root
        self.params = root / "params"
        self.params.mkdir()
        (self.params / f"{PROFILE}.yaml").write_text("dataset:\n  name: tiny\n")
        (self.params / "paper.yaml").write_text("dataset:\n  name: paper\n  spp: 4\n")
        self.readonly: list[Path] = []

    # -- files --
    def path(self, name: str) -> Path:
        return self.root / name

    def text(self, name: str, text: str) -> Path:
        p = self.path(name)
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)
        return p

    def bytes(self, name: str, data: bytes) -> Path:
        p = self.path(name)
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(data)
        return p

    def folder(self, name: str) -> Path:
        p = self.path(name)
        p.mkdir(parents=True, exist_ok=True)
        return p

    def read_only(self, name: str) -> Path:
        p = self.folder(name)
        p.chmod(0o555)
        self.readonly.append(p)
        return p

    def notebook(self, name: str, *cells: str, parameters: bool = True) -> Path:
        nb = v4.new_notebook()
        nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
        if parameters:
            p = v4.new_code_cell('profile: str = "quick"  # profile')
            p.metadata["tags"] = ["parameters"]
            nb.cells.append(p)
        nb.cells += [v4.new_code_cell(c) for c in cells]
        path = self.path(name)
        path.parent.mkdir(parents=True, exist_ok=True)
        nbformat.write(nb, path)
        return path

    # -- the report's build: two executed notebooks and a figures folder --
    def build(self) -> tuple[Path, Path]:
        build, figures = self.folder("build"), self.folder("figures")
        for i, title in enumerate(("First", "Data")):
            nb = v4.new_notebook(cells=[v4.new_markdown_cell(f"# 0{i} — {title}\n\n## A section"),
                                        v4.new_code_cell("1 + 1", execution_count=1, outputs=[
                                            v4.new_output("execute_result", data={"text/plain": "2"},
                                                          execution_count=1)])])
            nbformat.write(nb, build / f"0{i}-{title.lower()}.ipynb")
        self.bytes("figures/fig-01-dataset-overview.png", PNG)
        return build, figures

    def report_args(self, build: Path | None = None, figures: Path | None = None) -> list[str]:
        b, f = self.build()
        return ["--profile", PROFILE, "--build", str(build or b), "--figures", str(figures or f)]

    # -- the README tools' inputs: a README with both sections, tables, figures, benchmarks --
    def readme_inputs(self) -> dict[str, Path]:
        tool = load_tool("update_readme", alias="update_readme_for_tests")
        figures, bench, docs = self.folder("rfigures"), self.folder("bench"), self.folder("docs")
        table = "| n | mean_m |\n|---|---|\n| 1 | 2.00 |\n"
        parts = ["# Results", "", tool.START, ""]
        for name, caption in tool.TABLES + tool.YEAR_TABLES + tool.BEYOND_TABLES:
            (figures / name).write_text(table)
            parts += [f"**{caption}** (`figures/{name}`)", "", table.strip(), ""]
        claims = "| claim | verdict | evidence |\n|---|---|---|\n| C1: x. | **supported** | e |\n"
        (figures / "claims.md").write_text("# Claims\n\n" + claims)
        parts += ["**The paper's claims and our verdicts** (`figures/claims.md`)", "", claims.strip(), "", tool.END, ""]
        self.text("docs/" + tool.RESULTS_DOC, "\n".join(parts))
        self.text("docs/" + tool.PERF_DOC, "\n".join(["# Performance", "", tool.PERF_START, "", tool.PERF_END, ""]))
        for f in tool.FIGURES:
            (figures / f).write_bytes(PNG)
        stages = {"unwrap": 1e-4, "features": 4e-5, "sfa": 3e-5, "regression": 6e-6, "total": 1.9e-4}
        (figures / "results-07-timing.json").write_text(json.dumps(
            {"threads": 1, "runs": {"1": {"fourier": {"stages": stages}}}}))
        write_bench(bench, spp=4)
        readme = self.text("README.md", "\n".join(["# Project", "", tool.START, "", claims.strip(), "", tool.END, ""]))
        return {"figures": figures, "bench": bench, "docs": docs, "readme": readme}

    def readme_args(self, **override: Path) -> list[str]:
        paths = {**self.readme_inputs(), **override}
        return [arg for k in ("figures", "bench", "docs", "readme") for arg in (f"--{k}", str(paths[k]))]

    def compare_args(self, **override: Path) -> list[str]:
        """A figures folder and the reference published from it (tables and reference.json)."""
        figures = self.readme_inputs()["figures"]
        reference = self.folder("reference")
        files = {}
        for f in sorted(figures.glob("*.md")):
            (reference / f.name).write_bytes(f.read_bytes())
            files[f.name] = hashlib.sha256(f.read_bytes()).hexdigest()
        (reference / "reference.json").write_text(json.dumps({"files": files, "machine": None}))
        paths = {"reference": reference, "figures": figures, "out": self.path("cmp/comparison.md"), **override}
        return [arg for k in ("reference", "figures", "out") for arg in (f"--{k}", str(paths[k]))]


def snapshot(folder: Path) -> dict[str, bytes | None]:
    """Every path under ``folder`` with its bytes (None for a folder)."""
    return {str(p.relative_to(folder)): (None if p.is_dir() else p.read_bytes()) for p in sorted(folder.rglob("*"))}


def run(box: Box, command: str, args: list[str], readonly: bool = False, timeout: float = 120):
    env = {**os.environ, "SFALOC_PARAMS": str(box.params), "SFALOC_DATA": str(box.path("data")),
           "TQDM_DISABLE": "1", "PYTHONDONTWRITEBYTECODE": "1"}
    as_root = readonly and os.geteuid() == 0
    return subprocess.run([sys.executable, *COMMANDS[command], *args], cwd=box.root, env=env, text=True,
                          capture_output=True, timeout=timeout, preexec_fn=_without_root_override if as_root else None)


@dataclass
class Case:
    id: str
    command: str
    setup: Callable[[Box], list[str]]  # makes the one bad input, returns the command's arguments
    culprits: tuple[str, ...]  # each must appear in the error line
    readonly: bool = False
    code: int = 2
    marks: list = field(default_factory=list)


def _dataset_profile(w: Box, fields: str) -> list[str]:
    """A profile whose dataset has ``fields`` (YAML flow items), and the dataset command's arguments."""
    w.text("params/huge.yaml", f"dataset: {{name: huge, {fields}}}\n")
    return ["--profile", "huge"]


def _nb_args(nb: Path, w: Box, out: str = "out/x.ipynb", profile: str = PROFILE) -> list[str]:
    return [str(nb), "--profile", profile, "--out", str(w.path(out))]


def _ok(w: Box) -> Path:
    return w.notebook("ok.ipynb", "pass")


def _results(name: str, text: str):
    def setup(w: Box) -> list[str]:
        args = w.report_args()
        w.text(f"figures/{name}", text)
        return args
    return setup


def _break_readme_input(rel: str, data: bytes | str | None):
    """update_readme with one input replaced (``data``) or removed (None)."""
    def setup(w: Box) -> list[str]:
        args = w.readme_args()
        p = w.path(rel)
        if data is None:
            p.unlink()
        elif isinstance(data, bytes):
            p.write_bytes(data)
        else:
            p.write_text(data)
        return args
    return setup


CASES = [
    # --- python -m sfaloc.artefact.runbook NOTEBOOK --profile P --out FILE -------------------------
    Case("runbook-missing-notebook", "runbook", lambda w: _nb_args(w.path("missing.ipynb"), w),
         ("missing.ipynb", "does not exist")),
    Case("runbook-notebook-is-a-folder", "runbook", lambda w: _nb_args(w.folder("nbdir.ipynb"), w),
         ("nbdir.ipynb", "is a folder")),
    Case("runbook-truncated-json", "runbook", lambda w: _nb_args(w.text("trunc.ipynb", '{"cells": [{"cell_ty'), w),
         ("trunc.ipynb", "not valid JSON")),
    Case("runbook-json-not-a-notebook", "runbook", lambda w: _nb_args(w.text("plain.ipynb", '{"a": 1}'), w),
         ("plain.ipynb", "not a Jupyter notebook")),
    Case("runbook-invalid-notebook", "runbook",
         lambda w: _nb_args(w.text("cells3.ipynb", '{"cells": 3, "nbformat": 4, "nbformat_minor": 5}'), w),
         ("cells3.ipynb", "not a valid Jupyter notebook")),
    Case("runbook-binary-notebook", "runbook", lambda w: _nb_args(w.bytes("bin.ipynb", b"\x89PNG\xff\xfe\x00"), w),
         ("bin.ipynb", "not UTF-8")),
    Case("runbook-no-parameters-cell", "runbook",
         lambda w: _nb_args(w.notebook("noparams.ipynb", "x = 1", parameters=False), w),
         ("noparams.ipynb", "'parameters'")),
    Case("runbook-unknown-profile", "runbook", lambda w: _nb_args(_ok(w), w, profile="nope"),
         ("'nope'", "unknown profile")),
    Case("runbook-malformed-yaml", "runbook",
         lambda w: (w.text("params/broken.yaml", "dataset:\n  name: [tiny\n"), _nb_args(_ok(w), w, profile="broken"))[1],
         ("broken.yaml", "not valid YAML", "line")),
    Case("runbook-profile-not-a-mapping", "runbook",
         lambda w: (w.text("params/alist.yaml", "- 1\n- 2\n"), _nb_args(_ok(w), w, profile="alist"))[1],
         ("alist.yaml", "mapping")),
    Case("runbook-undeclared-parameter", "runbook",
         lambda w: (w.text("params/extra.yaml", "dataset: {name: tiny}\n06-incremental: {nonsense: 1}\n"),
                    _nb_args(w.notebook("06-incremental.ipynb", "pass"), w, profile="extra"))[1],
         ("extra.yaml", "nonsense", "does not declare")),
    Case("runbook-out-parent-is-a-file", "runbook",
         lambda w: (w.text("afile", ""), _nb_args(_ok(w), w, out="afile/x.ipynb"))[1],
         ("afile", "is a file, not a folder")),
    Case("runbook-out-read-only", "runbook",
         lambda w: (w.read_only("ro"), _nb_args(_ok(w), w, out="ro/x.ipynb"))[1],
         ("ro", "not writable"), readonly=True),
    Case("runbook-out-is-a-folder", "runbook",
         lambda w: (w.folder("outdir"), _nb_args(_ok(w), w, out="outdir"))[1],
         ("outdir", "is a folder")),
    Case("runbook-out-not-ipynb", "runbook", lambda w: _nb_args(_ok(w), w, out="out/x.txt"),
         ("x.txt", ".ipynb")),
    Case("runbook-out-is-the-notebook", "runbook", lambda w: _nb_args(_ok(w), w, out="ok.ipynb"),
         ("ok.ipynb", "the notebook itself")),
    Case("runbook-out-missing", "runbook", lambda w: [str(_ok(w)), "--profile", PROFILE], ("--out",)),
    Case("runbook-unknown-option", "runbook", lambda w: _nb_args(_ok(w), w) + ["--fast"], ("--fast",)),

    # --- python -m sfaloc.artefact.report --profile P [--build DIR --figures DIR] -------------------
    Case("report-missing-build", "report", lambda w: w.report_args(build=w.path("nobuild")),
         ("nobuild", "does not exist")),
    Case("report-build-is-a-file", "report", lambda w: w.report_args(build=w.text("bfile", "")),
         ("bfile", "is a file")),
    Case("report-empty-build", "report", lambda w: w.report_args(build=w.folder("empty")),
         ("empty", "no executed notebooks")),
    Case("report-truncated-notebook", "report",
         lambda w: (w.report_args(), w.text("build/01-data.ipynb", '{"cells": [{"cell'))[0],
         ("01-data.ipynb", "not valid JSON", "make quick")),
    Case("report-notebook-not-a-notebook", "report",
         lambda w: (w.report_args(), w.text("build/00-first.ipynb", "[1, 2, 3]"))[0],
         ("00-first.ipynb", "not a Jupyter notebook")),
    Case("report-truncated-results-06", "report", _results("results-06-incremental.json", '{"ns": [1, 2'),
         ("results-06-incremental.json", "damaged", "06-incremental")),
    Case("report-results-07-not-an-object", "report", _results("results-07-timing.json", "[1, 2]"),
         ("results-07-timing.json", "list")),
    Case("report-results-06-missing-field", "report", _results("results-06-incremental.json", '{"ns": [1, 2]}'),
         ("results-06-incremental.json", "'chance_m'")),
    Case("report-results-08-older-version", "report",
         _results("results-08-dataset-seeds.json", '{"ns": [9], "comparisons": [{"a": "x", "b": "y"}]}'),
         ("results-08-dataset-seeds.json", "older version")),
    Case("report-missing-figures", "report", lambda w: w.report_args(figures=w.path("nofigs")),
         ("nofigs", "does not exist")),
    Case("report-report-folder-is-a-file", "report",
         lambda w: (w.report_args(), w.text("build/report", ""))[0],
         ("report", "is a file")),
    Case("report-build-read-only", "report",
         lambda w: (w.report_args(), w.read_only("build"))[0],
         ("build", "not writable"), readonly=True),
    Case("report-unknown-profile", "report",
         lambda w: ["--profile", "nope", "--build", str(w.build()[0]), "--figures", str(w.path("figures"))],
         ("'nope'",)),
    Case("report-profile-missing", "report", lambda w: ["--build", str(w.build()[0])], ("--profile",)),

    # --- python -m sfaloc.artefact.student --out DIR -----------------------------------------------
    Case("student-out-is-a-file", "student", lambda w: ["--out", str(w.text("sfile", ""))],
         ("sfile", "is a file, not a folder")),
    Case("student-out-parent-is-a-file", "student", lambda w: (w.text("sfile", ""), ["--out", str(w.path("sfile/sub"))])[1],
         ("sfile", "is a file, not a folder")),
    Case("student-read-only-parent", "student",
         lambda w: (w.read_only("ro"), ["--out", str(w.path("ro/student"))])[1], ("ro", "not writable"), readonly=True),
    Case("student-unknown-option", "student", lambda w: ["--out", str(w.path("s")), "--all"], ("--all",)),

    # --- tools/compare_results.py --------------------------------------------------------------------
    Case("compare-missing-reference", "compare", lambda w: w.compare_args(reference=w.path("noref")),
         ("noref", "not a folder")),
    Case("compare-missing-figures", "compare", lambda w: w.compare_args(figures=w.path("nofigs")),
         ("nofigs", "not a folder")),
    Case("compare-reference-without-record", "compare",
         lambda w: (w.compare_args(), w.path("reference/reference.json").unlink())[0],
         ("reference.json", "is missing")),
    Case("compare-damaged-table", "compare",
         lambda w: (w.compare_args(), w.bytes("rfigures/table-06-comparisons.md", b"| a |\n\xff\xfe"))[0],
         ("table-06-comparisons.md", "not UTF-8")),
    Case("compare-out-parent-is-a-file", "compare",
         lambda w: (w.text("cfile", ""), w.compare_args(out=w.path("cfile/comparison.md")))[1],
         ("cfile", "is a file, not a folder")),
    Case("compare-out-is-a-folder", "compare", lambda w: w.compare_args(out=w.folder("cdir")), ("cdir", "is a folder")),
    Case("compare-negative-tolerance", "compare", lambda w: w.compare_args() + ["--abs-tol", "-1"], ("--abs-tol",)),

    # --- tools/update_readme.py ----------------------------------------------------------------------
    Case("readme-missing-figures", "readme", lambda w: w.readme_args(figures=w.path("nofigs")),
         ("nofigs", "does not exist")),
    Case("readme-missing-table", "readme", _break_readme_input("rfigures/table-06-error-per-n.md", None),
         ("table-06-error-per-n.md", "make reproduce")),
    Case("readme-damaged-timing", "readme", _break_readme_input("rfigures/results-07-timing.json", '{"threads": 1,'),
         ("results-07-timing.json", "not valid JSON")),
    Case("readme-missing-bench", "readme", _break_readme_input("bench/sfa.json", None), ("sfa.json", "make bench")),
    Case("readme-damaged-bench", "readme", _break_readme_input("bench/render.json", b"\x00\xff"),
         ("render.json", "not UTF-8")),
    Case("readme-bench-missing-field", "readme", _break_readme_input("bench/render.json", '{"date": "x"}'),
         ("render.json", "renders")),
    Case("readme-missing-step-bench", "readme", _break_readme_input("bench/dataset_step.json", None),
         ("dataset_step.json", "make bench")),
    Case("readme-step-bench-missing-field", "readme",
         _break_readme_input("bench/dataset_step.json", '{"date": "x", "baseline": "097d479"}'),
         ("dataset_step.json", "speed_vs_baseline")),
    Case("readme-without-markers", "readme", _break_readme_input("README.md", "# A README without markers\n"),
         ("README.md", "lacks the markers")),
    Case("readme-results-doc-without-markers", "readme", _break_readme_input("docs/results.md", "# Results\n"),
         ("results.md", "lacks the markers")),
    Case("readme-perf-doc-missing", "readme", _break_readme_input("docs/performance.md", None),
         ("performance.md", "git checkout")),
    Case("readme-docs-parent-is-a-file", "readme",
         lambda w: (w.text("dfile", ""), w.readme_args(docs=w.path("dfile/docs")))[1],
         ("dfile", "is a file, not a folder")),

    # --- python -m sfaloc.world.dataset --profile P [--workers N | --scheduler ADDRESS] ---------------
    Case("dataset-poses-beyond-memory", "dataset",
         lambda w: _dataset_profile(w, "n_poses: 100000000"), ("100000000 poses", "of memory", "available")),
    Case("dataset-samples-beyond-a-day", "dataset",
         lambda w: _dataset_profile(w, "spp: 100000000"), ("100000000 spp", "limit of 24 h", "--max-hours")),
    Case("dataset-seed-beyond-blender", "dataset",
         lambda w: _dataset_profile(w, "seed: 2147483648"), ("seed 2147483648", "2**31 - 1")),
    Case("dataset-too-many-recordings", "dataset",
         lambda w: _dataset_profile(w, "n_conditions: 100000"), ("n_conditions 100000", "at most 1000")),
    Case("dataset-scheduler-port-not-a-number", "dataset",
         lambda w: ["--profile", PROFILE, "--scheduler", "tcp://host:notaport"], ("--scheduler", "'notaport'")),
    Case("dataset-scheduler-dashboard-address", "dataset",
         lambda w: ["--profile", PROFILE, "--scheduler", "http://x"], ("--scheduler", "http://", "tcp://HOST:PORT")),
    Case("dataset-scheduler-empty", "dataset", lambda w: ["--profile", PROFILE, "--scheduler", ""],
         ("--scheduler ''", "no address")),
    Case("dataset-too-many-workers", "dataset", lambda w: ["--profile", PROFILE, "--workers", "1000"],
         ("--workers 1000", "per core")),
    Case("dataset-shared-fs-without-a-cluster", "dataset", lambda w: ["--profile", PROFILE, "--shared-fs"],
         ("--shared-fs", "--workers N or --scheduler ADDRESS")),
    Case("dataset-max-hours-zero", "dataset", lambda w: ["--profile", PROFILE, "--max-hours", "0"],
         ("--max-hours", "> 0")),
]


@pytest.fixture
def box(tmp_path):
    """The case's :class:`Box` (not named ``world``: conftest's rendered world is another thing)."""
    w = Box(tmp_path)
    yield w
    for p in w.readonly:
        p.chmod(0o755)


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input_is_refused_in_one_line_and_writes_nothing(case, box):
    args = case.setup(box)
    before = snapshot(box.root)
    proc = run(box, case.command, args, readonly=case.readonly)
    assert "Traceback" not in proc.stderr + proc.stdout, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), proc.stderr
    for culprit in case.culprits:
        assert culprit in lines[0], f"{culprit!r} not named in: {lines[0]}"
    assert proc.returncode == case.code, proc.stderr
    assert snapshot(box.root) == before, "the command left files behind"
    assert not (ROOT / "build" / PROFILE).exists(), "a command wrote into the checkout's build/"


def test_there_are_enough_cases():
    assert len(CASES) >= 30 and len({c.id for c in CASES}) == len(CASES)


# --- controls: the same set-ups without the bad input succeed ------------------------------------

@pytest.mark.slow
def test_controls_succeed(box):
    """Each case's set-up minus its one bad input is accepted: what the cases refuse is the bad input."""
    out = box.path("out/x.ipynb")
    proc = run(box, "runbook", _nb_args(_ok(box), box))
    assert proc.returncode == 0 and out.is_file(), proc.stderr
    proc = run(box, "report", box.report_args())
    assert proc.returncode == 0 and box.path("build/report/index.html").is_file(), proc.stderr
    proc = run(box, "student", ["--out", str(box.path("student"))])
    assert proc.returncode == 0 and len(list(box.path("student").glob("*.ipynb"))) >= 9, proc.stderr
    proc = run(box, "compare", box.compare_args())
    assert proc.returncode == 0 and box.path("cmp/comparison.md").is_file(), proc.stderr
    proc = run(box, "readme", box.readme_args())
    assert proc.returncode == 0, proc.stderr
    assert "| what | measured | goal |" in box.path("docs/performance.md").read_text()
    assert "| C1: x. | **supported** | e |" in box.path("README.md").read_text()
    assert "`figures/table-06-error-per-n.md`" in box.path("docs/results.md").read_text()
    assert sorted(p.name for p in box.path("docs").iterdir()) == sorted(
        ["fig-06-error-vs-conditions.png", "fig-06-predicted-vs-true.png", "fig-01-dataset-overview.png",
         "fig-09-error-in-date-order.png", "fig-10-readout-answers.png", "fig-10-cost-vs-map-size.png",
         "fig-11-error-by-test-set.png", "fig-06-comparisons.png", "results.md", "performance.md"])
    assert not list(box.root.rglob(".*.tmp*")), "a temporary file of an atomic write was left"


def test_read_only_folders_are_read_only_for_the_commands(box):
    """The read-only cases refuse for the right reason: the folder cannot be written by the command."""
    ro = box.read_only("ro")
    probe = [sys.executable, "-c", f"open({str(ro / 'probe')!r}, 'w')"]
    proc = subprocess.run(probe, capture_output=True, text=True,
                          preexec_fn=_without_root_override if os.geteuid() == 0 else None)
    assert proc.returncode != 0 and "PermissionError" in proc.stderr
    assert not (ro / "probe").exists()
