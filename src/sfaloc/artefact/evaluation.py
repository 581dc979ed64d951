"""The evaluator's page (``ARTIFACT.md``): per claim, the command that makes its evidence, what that
cost where it was measured, the value to expect with its tolerance, and where the evidence is.

Everything in the page's generated block comes from a run (``make readme`` after ``make
reproduce``): the verdicts from ``figures/claims.md``, the expected values from the tables in
``figures/``, the time and memory from ``build/paper/steps/`` (:mod:`sfaloc.artefact.steps`), the
tolerances from the comparison's rule (``tools/compare_results.py``: exact on the reference's
numeric configuration, else the larger of an absolute, a relative and a spread-based tolerance).

:data:`ROWS` declares, per claim, the notebooks whose results it rests on and the one number an
evaluator checks first (its table, row and column); nothing else here knows about the claims.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from sfaloc.artefact.prose import read_csv
from sfaloc.artefact.claims import C2_CONTROL, CLAIMS, YEAR_HEADING


#: Off the reference's numeric configuration a number may move by the larger of these (``make
#: compare``, ``tools/compare_results.py``) ...
ABS_TOL, REL_TOL = 0.05, 0.05
#: ... and this fraction of its spread over splits in the same row (measured in docs/numerics.md)
SPREAD_FACTOR = 0.5


@dataclass(frozen=True)
class Row:
    """One claim on one experiment: ``experiment`` "lighting" (notebooks 06-08) or "year" (09)."""

    claim: str
    experiment: str
    notebooks: tuple  # the executed notebooks its numbers come from (steps of the chain)
    table: str  # the CSV in figures/ that holds the number to check
    match: dict  # column -> value selecting the row ("max": the largest value of that column)
    column: str  # the number
    spread: str | None  # the column of its spread (a CI half-width, or an interval's two ends "lo..hi")
    what: str  # the number in words
    evidence: str  # where the report shows it


ROWS = [
    Row("C1", "lighting", ("06-incremental",), "table-06-error-per-n.csv", {"n_train_conditions": "max"},
        "fourier-position mean_m", "fourier-position ci95_m", "Fourier model's mean error at the largest n (m)",
        "report: Claims; notebook 06, Fig. fig-06-error-vs-conditions, Table table-06-error-per-n"),
    Row("C2", "lighting", ("06-incremental",), "table-06-same-condition-control.csv", {}, "diff_m",
        "ci_low_m..ci_high_m", "unseen minus same condition, n = 1 (m)",
        "report: Claims; notebook 06, Table table-06-same-condition-control"),
    Row("C3", "lighting", ("06-incremental", "08-dataset-seeds"), "table-06-comparisons.csv",
        {"a": "fourier-position", "b": "fourier-concatenated"}, "diff_m", "ci_low_m..ci_high_m",
        "reordered minus concatenated at the largest n (m)",
        "report: Claims; notebook 06, Table table-06-comparisons; notebook 08, Table table-08-differences-largest-n"),
    Row("C4", "lighting", ("06-incremental",), "table-06-error-per-n.csv", {"n_train_conditions": "max"},
        "hierarchical-position mean_m", "hierarchical-position ci95_m",
        "hierarchical network's mean error at the largest n, the paper's readout (m)",
        "report: Claims; notebook 06, Table table-06-error-per-n; notebook 10, Table table-10-readouts"),
    Row("C5", "lighting", ("07-timing",), "table-07-timing-ratios.csv", {"threads": "1"}, "train_ratio", None,
        "training time, hierarchical / Fourier (ratio)",
        "report: Claims; notebook 07, Table table-07-timing-ratios"),
    Row("C1", "year", ("09-year",), "table-09-error-per-n.csv", {"n_train_visits": "max"},
        "fourier-position mean_m", "fourier-position std_m", "Fourier model's mean error after every visit but one (m)",
        "report: Claims (year); notebook 09, Fig. fig-09-error-in-date-order, Table table-09-error-summary"),
    Row("C2", "year", ("09-year",), "table-09-comparisons.csv", {"a": C2_CONTROL[0], "b": C2_CONTROL[1]}, "diff_m",
        "ci_low_m..ci_high_m",
        "unseen minus same visit, n = 1 (m)", "report: Claims (year); notebook 09"),
    Row("C3", "year", ("09-year",), "table-09-comparisons.csv", {"a": "fourier-position", "b": "fourier-concatenated"},
        "diff_m", "ci_low_m..ci_high_m", "reordered minus concatenated at the largest n (m)",
        "report: Claims (year); notebook 09, Table table-09-comparisons"),
    Row("C4", "year", ("09-year",), "table-09-error-per-n.csv", {"n_train_visits": "max"},
        "hierarchical-position mean_m", "hierarchical-position std_m",
        "hierarchical network's mean error at the largest n, the paper's readout (m)",
        "report: Claims (year); notebook 09, Table table-09-error-summary"),
]

def evidence_names(claim: str, experiment: str | None = None) -> tuple[str, ...]:
    """The figures and tables (``fig-...``, ``table-...``, no extension) that the evidence of
    ``claim`` names, in order, over the rows of ``experiment`` ("lighting", "year"; None: both).
    The PDF refers to them by number (:mod:`sfaloc.artefact.pdf`)."""
    import re

    names = [n for r in ROWS if r.claim == claim and experiment in (None, r.experiment)
             for n in re.findall(r"\b(?:fig|table)-[0-9][0-9]-[a-z0-9-]+", r.evidence)]
    return tuple(dict.fromkeys(names))


#: Tables of measured times: reported, never compared (``make compare``'s "timing: informational").
TIMED = ("table-07-", "table-10-cost")
#: How a row's evidence is regenerated: the executed notebooks of its step (the dataset first, by
#: make), then the claims (the report's step).
COMMAND = "make build/paper/{nb}.ipynb"


def _pick(rows: list[dict], match: dict, table: str) -> dict:
    for col, want in match.items():
        if want == "max":
            top = max(float(r[col]) for r in rows)
            rows = [r for r in rows if float(r[col]) == top]
        else:
            rows = [r for r in rows if r.get(col) == want]
    if not rows:
        raise ValueError(f"{table} has no row {match}; run `make reproduce` again")
    return rows[0]


def expected(row: Row, figures: Path) -> tuple[float, float | None]:
    """The number ``row`` names and its spread (a CI half-width or std, as the table gives it)."""
    picked = _pick(read_csv(figures / row.table), row.match, row.table)
    value = float(picked[row.column])
    if row.spread is None:
        return value, None
    if ".." in row.spread:
        lo, hi = (float(picked[c]) for c in row.spread.split(".."))
        return value, (hi - lo) / 2
    return value, float(picked[row.spread])


def tolerance(value: float, spread: float | None, abs_tol: float = ABS_TOL, rel_tol: float = REL_TOL,
              spread_factor: float = SPREAD_FACTOR) -> float:
    """The comparison's tolerance for a cell off the reference's numeric configuration
    (``tools/compare_results.py``): the larger of ``abs_tol``, ``rel_tol`` of the value and
    ``spread_factor`` times its spread over splits."""
    return max(abs_tol, rel_tol * abs(value), spread_factor * (spread or 0.0))


def verdicts(claims_md: str) -> dict[tuple[str, str], str]:
    """``{(claim, experiment): verdict}`` read from ``claims.md`` (the lighting table, then the
    year's under :data:`sfaloc.artefact.claims.YEAR_HEADING`)."""
    out, experiment = {}, "lighting"
    for line in claims_md.splitlines():
        if line.strip() == YEAR_HEADING:
            experiment = "year"
        m = re.match(r"\|\s*(C\d):.*?\|\s*\*\*(.+?)\*\*\s*\|", line)
        if m:
            out[(m.group(1), experiment)] = m.group(2)
    return out


def _cost(notebooks: tuple, records: dict) -> str:
    recs = [records.get(nb) for nb in notebooks]
    if any(r is None for r in recs):
        return "not measured (run `make reproduce`)"
    wall = sum(r["wall_s"] for r in recs)
    peak = max(r["peak_memory_mb"] for r in recs)
    return f"{wall / 60:.1f} min, {peak / 1024:.1f} GB"


def artifact_rows(figures: Path, records: dict, claims_md: str, abs_tol: float = ABS_TOL, rel_tol: float = REL_TOL,
                  spread_factor: float = SPREAD_FACTOR) -> list[str]:
    """The claims table of ``ARTIFACT.md`` (Markdown lines): one row per claim and experiment."""
    found = verdicts(claims_md)
    lines = ["| claim | experiment | verdict | command | time, peak memory | number to check | expected (tolerance off the "
             "reference's numerics) | evidence |", "|---|---|---|---|---|---|---|---|"]
    for row in ROWS:
        value, spread = expected(row, figures)
        tol = tolerance(value, spread, abs_tol, rel_tol, spread_factor)
        verdict = found.get((row.claim, row.experiment))
        if verdict is None:
            raise ValueError(f"claims.md has no verdict for {row.claim} ({row.experiment}); run `make reproduce` again")
        command = " && ".join(f"`{COMMAND.format(nb=nb)}`" for nb in row.notebooks)
        want = (f"{value:.2f} here (a measured time: differs per machine, not compared)" if row.table.startswith(TIMED)
                else f"{value:.2f} (exact; else +-{tol:.2f})")
        lines.append(f"| {row.claim} | {row.experiment} | {verdict} | {command} | {_cost(row.notebooks, records)} | "
                     f"{row.what} (`figures/{row.table}`) | {want} | {row.evidence} |")
    return lines


def _in_the_run(chain: dict, step: dict) -> bool:
    """Whether ``step`` ended after ``chain`` began (their ``ended_s``, :func:`sfaloc.artefact.steps.read_records`;
    a record without one counts as part of the run): a dataset rendered by an earlier run is not."""
    if "ended_s" not in chain or "ended_s" not in step:
        return True
    return step["ended_s"] >= chain["ended_s"] - chain["wall_s"] - 2.0  # 2 s: file times' granularity


def whole_run(records: dict) -> str:
    """One line: the measured wall time and peak memory of the whole chain (its ``chain`` record,
    start to end, the notebooks two at a time), its dataset step, and the CPU."""
    chain, data = records.get("chain"), records.get("dataset")
    if chain is None:
        return "`make reproduce` has not been measured here (`build/paper/steps/chain.json` is missing)."
    cpus = sorted({str(r.get("cpu")) for r in records.values()})
    if data and _in_the_run(chain, data):
        render = f"; its dataset step {data['wall_s'] / 60:.1f} min (a dataset already rendered and checked takes seconds)"
    elif data:
        render = f"; the dataset was already rendered (in {data['wall_s'] / 60:.1f} min, by an earlier run)"
    else:
        render = ""
    return (f"Measured in the last `make reproduce` on {' and '.join(cpus)}: {chain['wall_s'] / 60:.0f} min from start "
            f"to end, peak memory of one step {chain['peak_memory_mb'] / 1024:.1f} GB{render}.")


def runtime_sentence(records: dict) -> str:
    """The README's sentence on what ``make reproduce`` took here (its ``chain`` and ``dataset``
    records); empty without a measured chain."""
    chain, data = records.get("chain"), records.get("dataset")
    if chain is None:
        return ""
    cpu = chain.get("cpu") or "this machine"
    if data and not _in_the_run(chain, data):
        render = ", the dataset already rendered"  # by an earlier run: not part of this one's time
    else:
        render = f", {data['wall_s'] / 60:.0f} min of it the dataset step" if data and data["wall_s"] >= 60 else ""
    return (f"Its last run took {chain['wall_s'] / 60:.0f} min on {cpu}{render}, at most "
            f"{chain['peak_memory_mb'] / 1024:.1f} GB of memory per step (`build/paper/steps/`).")


def claim_ids() -> list[str]:
    """Every claim of the report (:data:`sfaloc.artefact.claims.CLAIMS`)."""
    return [cid for cid, _ in CLAIMS]
