"""Compare a new run's tables in figures/ with the committed reference results (reference/paper/).

    .venv/bin/python tools/compare_results.py                   (make compare, after make reproduce)
    .venv/bin/python tools/compare_results.py --abs-tol 0 --rel-tol 0     every cell to the last digit
    .venv/bin/python tools/compare_results.py --write-reference   figures/ -> reference/paper/ (publish a run)

The reference folder holds the published results as files: every table of the paper profile's
figures folder (``*.md``, and the same numbers as ``*.csv``) and ``reference.json``, which says
which commit, which machine and numeric configuration (:func:`sfaloc.numerics.describe`: CPU, BLAS
kernels and threads, numpy's SIMD, Cycles' CPU kernel) and which datasets made them, with each
file's SHA-256. ``--write-reference`` writes it from a run's figures folder (its provenance files
say how the run was made) atomically, file by file, ``reference.json`` last.

Every Markdown table of every reference file is compared cell by cell with the same file in the
figures folder (a file of several tables, like ``claims.md``, table by table):

* rows are matched by their leading key columns (the fewest first columns whose values are
  unique), columns by header name; a row or column on one side only is a difference;
* text cells must be equal; a missing value ("—", "-", "nan" or empty) only equals another
  missing value; ``claims.md``: only the verdict is compared (the evidence is prose);
* numeric cells: **exactly** when the run's numeric configuration is the reference's (same
  pinned kernels, libraries and SIMD: then every digit must agree, and a difference means the
  code or the data changed). Otherwise within a tolerance per cell: the larger of ``ABS_TOL`` /
  ``REL_TOL`` of the value and ``SPREAD_FACTOR`` times the spread over splits that the same row
  gives for that number (``<m> std_m`` or ``<m> ci95_m`` beside ``<m> mean_m``, half the interval
  ``ci_low_m``..``ci_high_m`` or ``spread_m`` beside ``diff_m``):
  other kernels perturb a fit the way another training order does, only less (docs/numerics.md
  has the measurement). ``--abs-tol`` / ``--rel-tol`` set one tolerance for every cell instead;
* timing tables (``table-07-*``, ``table-10-cost*``) hold measured times, which differ per
  machine: compared and reported but "timing: informational" (``--strict-timing`` counts them).

A cell that differs is reported with both values and its likely cause (other numeric kernels,
other renders, or other code), and both machines are shown side by side. The Markdown report goes
to stdout and, atomically, to ``build/compare/comparison.md`` (``--out``). Exit status: 0
everything agrees, 1 something differs, 2 a table is missing (or the reference is).
"""
from __future__ import annotations

import fnmatch
import json
import math
import os
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path

from sfaloc import atomic
# the readers of plotting's tables and provenance, without plotting's matplotlib (0.5 s of every start)
from sfaloc.artefact.tables import Table, parse_tables, split_row  # noqa: F401  (the one Markdown table reader)
from sfaloc.artefact.tables import provenance_record as run_record

ROOT = Path(__file__).resolve().parents[1]
START, END = "<!-- results:start -->", "<!-- results:end -->"
REFERENCE = ROOT / "reference" / "paper"
# Off the reference's numeric configuration: the tolerances (sfaloc.artefact.evaluation, which the
# evaluator's page quotes)
from sfaloc.artefact.evaluation import ABS_TOL, REL_TOL, SPREAD_FACTOR  # noqa: E402
#: the file of the reference folder that says where its tables come from
RECORD = "reference.json"
#: tables whose numbers are measured times: reported, but not part of the verdict by default
INFORMATIONAL = ("table-07-*", "table-10-cost*")
#: per file: the only columns compared besides the row key (None: all columns)
ONLY_COLUMNS = {"claims.md": {"verdict"}}
#: per file: how a row's key is read from its first cell (a regex whose group 1 is the key)
KEY_PATTERNS = {"claims.md": re.compile(r"^\s*(C\d+)\b")}
MISSING = {"", "—", "–", "-", "nan", "n/a", "na", "none"}
_CAPTION = re.compile(r"^\*\*(?P<caption>.+?)\*\*.*\(`figures/(?P<name>[^`]+)`\)\s*$")
_NUMBER = re.compile(r"^[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?$")


# --- parsing ---------------------------------------------------------------------------------

def readme_blocks(readme_text: str) -> list[tuple[str, str, list[Table]]]:
    """``(file name, caption, tables)`` for each caption of a results section (``docs/results.md``,
    as tools/update_readme.py writes it): every
    table between it and the next caption (``claims.md`` holds two: the lighting's and the year's).

    Raises ``ValueError`` if the section's markers are missing.
    """
    if START not in readme_text or END not in readme_text:
        raise ValueError(f"the text has no results section (markers {START} ... {END})")
    section = readme_text.split(START, 1)[1].split(END, 1)[0]
    blocks, current = [], None
    for line in section.splitlines():
        m = _CAPTION.match(line.strip())
        if m:
            current = [m.group("name"), m.group("caption"), []]
            blocks.append(current)
        elif current is not None:
            current[2].append(line)
    return [(name, caption, parse_tables("\n".join(body))) for name, caption, body in blocks]


def readme_tables(readme_text: str) -> list[tuple[str, str, Table]]:
    """``(file name, caption, table)``: the first table under each caption of a
    results section (:func:`readme_blocks`); a caption without a table gets an empty one
    (reported as such)."""
    return [(name, caption, tables[0] if tables else Table([], []))
            for name, caption, tables in readme_blocks(readme_text)]


# --- comparing -------------------------------------------------------------------------------

def _plain(cell: str) -> str:
    """The cell without Markdown emphasis or code marks around it."""
    s = cell.strip()
    while len(s) >= 2 and s[0] == s[-1] and s[0] in "*_`":
        s = s[1:-1].strip()
    return s


def is_missing(cell: str) -> bool:
    return _plain(cell).lower() in MISSING


def as_number(cell: str) -> float | None:
    s = _plain(cell).replace("\u2212", "-")
    return float(s) if _NUMBER.match(s) else None


@dataclass
class CellDiff:
    row: str
    column: str
    readme: str
    figures: str
    note: str


@dataclass
class TableResult:
    name: str
    caption: str
    informational: bool = False
    missing_file: bool = False
    rows_compared: int = 0
    rows_readme: int = 0
    rows_figures: int = 0
    key_columns: list[str] = field(default_factory=list)
    columns_compared: list[str] = field(default_factory=list)
    columns_skipped: list[str] = field(default_factory=list)
    cells: int = 0
    diffs: list[CellDiff] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)  # structural: rows/columns on one side

    @property
    def agrees(self) -> bool:
        return not self.missing_file and not self.diffs and not self.problems

    @property
    def counts(self) -> bool:
        """Whether this table decides the verdict."""
        return not self.informational


@dataclass(frozen=True)
class Tolerance:
    """How far a number may move: ``abs_tol``, ``rel_tol`` of the larger value, and
    ``spread_factor`` times the spread over splits its row gives (0: not used). All 0: exact."""

    abs_tol: float = 0.0
    rel_tol: float = 0.0
    spread_factor: float = 0.0

    @property
    def exact(self) -> bool:
        return self.abs_tol == 0 and self.rel_tol == 0 and self.spread_factor == 0

    def describe(self) -> str:
        if self.exact:
            return "exactly (every printed digit)"
        s = f"within {self.abs_tol:g} or {100 * self.rel_tol:g} % of the larger value"
        if self.spread_factor:
            s += f", or {self.spread_factor:g} x the spread over splits of the same row (std_m or ci95_m; the interval)"
        return s


def compare_cells(a: str, b: str, abs_tol: float, rel_tol: float, spread: float | None = None,
                  spread_factor: float = 0.0) -> str | None:
    """None if reference cell ``a`` and figures cell ``b`` agree, else a short note why not.
    ``spread``: the spread over splits of this number (its row's std or spread), if any."""
    ma, mb = is_missing(a), is_missing(b)
    if ma or mb:
        return None if ma and mb else "missing on one side"
    xa, xb = as_number(a), as_number(b)
    if xa is not None and xb is not None:
        allowed = max(abs_tol, spread_factor * spread if spread is not None and math.isfinite(spread) else 0.0)
        if math.isclose(xa, xb, rel_tol=rel_tol, abs_tol=allowed):
            return None
        d = xb - xa
        rel = abs(d) / max(abs(xa), abs(xb))
        note = f"{d:+.4g} ({100 * rel:.1f} %)"
        if spread is not None and spread > 0:
            note += f", {abs(d) / spread:.2g} x its spread {spread:g}"
        return note
    return None if _plain(a) == _plain(b) else "text differs"


def spread_column(column: str, header: list[str]) -> str | None:
    """The column of the same row that holds ``column``'s spread over splits, if the table has one:
    ``<m> std_m`` or ``<m> ci95_m`` (the half-width of its 95 % interval) for ``<m> mean_m`` (and
    ``std_m`` for ``mean_m``), ``spread_m`` for ``diff_m`` (a comparison row with an interval:
    :func:`row_spread`)."""
    if column.endswith("mean_m"):
        cands = [column[: -len("mean_m")] + "std_m", column[: -len("mean_m")] + "ci95_m"]
    elif column == "diff_m":
        cands = ["spread_m"]
    else:
        return None
    return next((c for c in cands if c in header), None)


def row_spread(column: str, header: list[str], cells: list[str]) -> float | None:
    """``column``'s spread over splits in a row (``cells``, under ``header``): its spread column's value
    (:func:`spread_column`), or for ``diff_m`` in a row with ``ci_low_m`` and ``ci_high_m`` half the
    width of that interval."""
    sc = spread_column(column, header)
    if sc:
        return as_number(cells[header.index(sc)])
    if column == "diff_m" and {"ci_low_m", "ci_high_m"} <= set(header):
        lo, hi = as_number(cells[header.index("ci_low_m")]), as_number(cells[header.index("ci_high_m")])
        return (hi - lo) / 2 if lo is not None and hi is not None else None
    return None


def _keys(table: Table, name: str, width: int) -> list[str]:
    pattern = KEY_PATTERNS.get(name)
    out = []
    for r in table.rows:
        cells = [_plain(c) for c in (r + [""] * width)[:width]]
        if pattern and cells:
            m = pattern.match(cells[0])
            cells[0] = m.group(1) if m else cells[0]
        out.append(" / ".join(cells))
    return out


def _key_width(a: Table, b: Table, name: str) -> int:
    """The fewest leading columns (at most 3) whose values are unique in both tables; 0: none."""
    for w in range(1, min(3, len(a.header) or 1) + 1):
        ka, kb = _keys(a, name, w), _keys(b, name, w)
        if len(set(ka)) == len(ka) and len(set(kb)) == len(kb):
            return w
    return 0


def compare_tables(name: str, caption: str, readme: Table, figures: Table,
                   tol: Tolerance = Tolerance()) -> TableResult:
    """Compare one reference table (``readme``: the published side) with its figures file's table
    (see the module docstring); exact unless ``tol`` says otherwise."""
    res = TableResult(name, caption, informational=any(fnmatch.fnmatch(name, p) for p in INFORMATIONAL))
    res.rows_readme, res.rows_figures = len(readme.rows), len(figures.rows)
    if not readme.header:
        res.problems.append("the reference file holds no Markdown table")
        return res
    if not figures.header:
        res.problems.append("the figures file holds no Markdown table")
        return res
    only = ONLY_COLUMNS.get(name)
    fig_index = {h: i for i, h in enumerate(figures.header)}

    def cell(row: list[str], idx: int) -> str:
        return row[idx] if idx < len(row) else ""

    # The figures rows in the README's column order ("" where the figures file lacks a column).
    aligned = Table(list(readme.header), [[cell(r, fig_index[h]) if h in fig_index else "" for h in readme.header]
                                          for r in figures.rows])
    width = _key_width(readme, aligned, name)
    res.key_columns = list(readme.header[:width])
    for h in readme.header[:width]:
        if h not in fig_index:
            res.problems.append(f"key column `{h}` is only in the reference")
            return res
    for h in readme.header[width:]:
        if only is not None and h not in only:
            res.columns_skipped.append(h)
        elif h in fig_index:
            res.columns_compared.append(h)
        else:
            res.problems.append(f"column `{h}` is only in the reference")
    for h in figures.header:
        if h not in readme.header and (only is None or h in only):
            res.problems.append(f"column `{h}` is only in the figures file")
    if width:
        ka, kb = _keys(readme, name, width), _keys(aligned, name, width)
        fig_rows = dict(zip(kb, aligned.rows))
        pairs = [(k, r, fig_rows.get(k)) for k, r in zip(ka, readme.rows)]
        res.problems += [f"row `{k}` is only in the figures file" for k in kb if k not in set(ka)]
    else:  # no unique key: by position
        pairs = [(f"row {i + 1}", r, aligned.rows[i] if i < len(aligned.rows) else None)
                 for i, r in enumerate(readme.rows)]
        res.problems += [f"row {i + 1} is only in the figures file" for i in range(len(readme.rows), len(aligned.rows))]
    for key, rrow, frow in pairs:
        if frow is None:
            res.problems.append(f"row `{key}` is only in the reference")
            continue
        res.rows_compared += 1
        for h in res.columns_compared:
            i = readme.header.index(h)
            a, b = cell(rrow, i), frow[i]
            res.cells += 1
            spread = row_spread(h, readme.header, [cell(rrow, k) for k in range(len(readme.header))]) \
                if tol.spread_factor else None
            note = compare_cells(a, b, tol.abs_tol, tol.rel_tol, spread, tol.spread_factor)
            if note:
                res.diffs.append(CellDiff(key, h, a, b, note))
    return res


def reference_files(reference: Path) -> list[Path]:
    """The table files of a reference folder (``*.md``, sorted); ValueError if there are none."""
    files = sorted(f for f in reference.glob("*.md") if f.name != "README.md")
    if not files:
        raise ValueError(f"the reference folder {_label(reference)} holds no tables (*.md); restore it "
                         "(git checkout reference/) or publish a run with --write-reference")
    return files


def _caption(text: str, name: str) -> str:
    """A table file's caption: its first heading or bold line, else its name."""
    for line in text.splitlines():
        s = line.strip()
        if s.startswith("#"):
            return s.lstrip("#").strip()
        if s.startswith("**") and s.endswith("**"):
            return s.strip("*").strip()
        if s.startswith("|"):
            break
    return name


def _read(path: Path, remedy: str) -> str:
    return atomic.read_text(path, remedy)


def compare(reference: Path, figures_dir: Path, tol: Tolerance) -> list[TableResult]:
    """Compare every table of every reference file with the same file in ``figures_dir``."""
    results = []
    for ref_path in reference_files(reference):
        name = ref_path.name
        ref_text = _read(ref_path, "restore it (git checkout reference/)")
        ref_tables, caption = parse_tables(ref_text), _caption(ref_text, name)
        path = figures_dir / name
        informational = any(fnmatch.fnmatch(name, pat) for pat in INFORMATIONAL)
        if not path.is_file():
            r = TableResult(name, caption, missing_file=True, informational=informational)
            r.rows_readme = len(ref_tables[0].rows) if ref_tables else 0
            results.append(r)
            continue
        tables = parse_tables(_read(path, "run `make reproduce` again to rewrite it"))
        # A file of several tables (claims.md: the lighting's, then the year's) is compared table by
        # table, in order; the second and later are reported as "<file> (table k)".
        for k in range(max(len(ref_tables), len(tables), 1)):
            r = compare_tables(name, caption, ref_tables[k] if k < len(ref_tables) else Table([], []),
                               tables[k] if k < len(tables) else Table([], []), tol)
            if k:
                r.name = f"{name} (table {k + 1})"
                if k >= len(ref_tables):
                    r.problems = [f"table {k + 1} of the figures file is not in the reference"]
            results.append(r)
    return results


def exit_code(results: list[TableResult], strict_timing: bool = False) -> int:
    if not results or any(r.missing_file for r in results):
        return 2
    counted = [r for r in results if r.counts or strict_timing]
    return 0 if all(r.agrees for r in counted) else 1


# --- where results come from -------------------------------------------------------------------

# (run_record: sfaloc.artefact.tables.provenance_record, the reader of plotting.set_context's provenance)


def load_record(reference: Path) -> dict:
    """The reference folder's ``reference.json``; ValueError naming it if missing or damaged."""
    path = reference / RECORD
    try:
        d = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ValueError(f"{_label(path)} is missing: the reference folder does not say where its tables come "
                         "from; restore it (git checkout reference/) or publish a run with --write-reference") from None
    except (OSError, ValueError) as err:
        raise ValueError(f"{_label(path)} cannot be read as JSON ({atomic.one_line(err)}); restore it "
                         "(git checkout reference/)") from None
    if not isinstance(d, dict) or not isinstance(d.get("files"), dict):
        raise ValueError(f"{_label(path)} is not a reference record (no 'files'); restore it (git checkout reference/)")
    return d


def same_numerics(ref: dict, run: dict) -> bool:
    """Whether the run computed with the reference's numeric configuration (exact comparison)."""
    from sfaloc.numerics import same_configuration

    a, b = ref.get("machine"), run.get("machine")
    return isinstance(a, dict) and isinstance(b, dict) and same_configuration(a, b)


def likely_cause(ref: dict, run: dict) -> str:
    """Why a cell differs, as far as the records can tell."""
    causes = []
    if not same_numerics(ref, run):
        causes.append("other numeric kernels (see the machines above): SFA fits move in their last bits, "
                      "and ill-conditioned ones more")
    rd, nd = ref.get("datasets") or {}, run.get("datasets") or {}
    other = sorted(n for n in set(rd) & set(nd) if rd[n] != nd[n])
    if other:
        causes.append(f"other renders (dataset checksums differ: {', '.join(other)})")
    rc, nc = (ref.get("source") or {}).get("commit"), (run.get("source") or {}).get("commit")
    if rc and nc and rc != nc:
        causes.append(f"other code (reference commit {rc[:10]}, this run {nc[:10]})")
    elif (run.get("source") or {}).get("dirty"):
        causes.append("uncommitted changes in the run's checkout")
    return "; ".join(causes) or "nothing in the records differs: a defect of determinism (please report it)"


def _machine_rows(ref: dict, run: dict) -> list[str]:
    def blas(m):
        return ", ".join(f"{b.get('library')} {b.get('coretype')}/{b.get('threads')}t" for b in m.get("blas", []))

    def simd(m):
        s = m.get("numpy_simd") or []
        return "AVX-512" if any(x.startswith("AVX512") for x in s) else ("AVX2" if "AVX2" in s else "below AVX2")

    fields = [("CPU", lambda m: m.get("cpu")), ("CPU flags (SHA-256)", lambda m: m.get("cpu_flags_sha256")),
              ("numerics", lambda m: m.get("numerics")), ("BLAS kernels / threads", blas),
              ("numpy's SIMD loops", simd), ("numpy / scipy", lambda m: f"{m.get('numpy')} / {m.get('scipy')}"),
              ("Cycles", lambda m: m.get("cycles"))]
    rm, nm = ref.get("machine") or {}, run.get("machine") or {}
    rows = ["| | reference | this run |", "|---|---|---|"]
    for label, get in fields:
        rows.append(f"| {label} | {_md(str(get(rm) if rm else '—'))} | {_md(str(get(nm) if nm else '—'))} |")
    rc, nc = ref.get("source") or {}, run.get("source") or {}
    rows.append(f"| commit | {rc.get('commit', '—')}{' (dirty)' if rc.get('dirty') else ''} | "
                f"{nc.get('commit', '—')}{' (dirty)' if nc.get('dirty') else ''} |")
    return rows


def write_reference(figures_dir: Path, reference: Path) -> Path:
    """Publish a run: copy its tables (``*.md``, ``*.csv``) into ``reference`` and write
    ``reference.json`` (where they come from) last; files of an older reference are removed."""
    run = run_record(figures_dir)
    if not run["notebooks"]:
        raise ValueError(f"{_label(figures_dir)} has no provenance files: publish only a complete run "
                         "(make reproduce)")
    if run["machine"] is None:
        raise ValueError(f"the provenance files of {_label(figures_dir)} disagree on the machine (or lack one): "
                         "run make reproduce again in one go before publishing it")
    tables = sorted(f for f in figures_dir.iterdir() if f.suffix in (".md", ".csv") and f.name != "README.md")
    if not any(f.suffix == ".md" for f in tables):
        raise ValueError(f"{_label(figures_dir)} holds no tables")
    reference.mkdir(parents=True, exist_ok=True)
    files = {}
    for f in tables:
        atomic.copy_file(f, reference / f.name)
        files[f.name] = atomic.sha256(reference / f.name)
    for stale in reference.iterdir():
        if stale.suffix in (".md", ".csv") and stale.name not in files and stale.name != "README.md":
            stale.unlink()
    return atomic.write_json(reference / RECORD, {**run, "files": files})


# --- report ----------------------------------------------------------------------------------

def _md(s: str) -> str:
    return s.replace("|", "\\|").replace("\n", " ")


def _status(r: TableResult, strict_timing: bool) -> str:
    if r.missing_file:
        return "**missing**"
    s = "agrees" if r.agrees else "**differs**"
    if r.informational and not strict_timing:
        s = f"timing: informational ({'agrees' if r.agrees else 'differs'})"
    return s


def report(results: list[TableResult], figures_label: str, reference_label: str, tol: Tolerance,
           ref: dict, run: dict, strict_timing: bool = False, brief: bool = False) -> str:
    """The Markdown report of :func:`compare`'s results (``brief``: only the tables that differ)."""
    code = exit_code(results, strict_timing)
    verdict = {0: "everything agrees" + ("" if tol.exact else " within the tolerance"), 1: "some results differ",
               2: "incomplete: a table is missing from the figures folder"}[code]
    same = same_numerics(ref, run)
    lines = ["# Published results (reference) vs a new run (figures)", "",
             f"Reference: `{reference_label}/` ({RECORD} says where it comes from); new run: `{figures_label}/`.", "",
             *_machine_rows(ref, run), "",
             ("The numeric configuration is the reference's: numbers must agree to the last printed digit. "
              if same else "The numeric configuration differs from the reference's (or is not recorded). ")
             + f"Numbers are compared {tol.describe()}; text must be equal; \"—\" only equals \"—\". "
             + ("Timing tables count towards the verdict (--strict-timing)." if strict_timing else
                "Timing tables (`table-07-*`, `table-10-cost*`) are measured times: reported, not part of the verdict."),
             "", f"**Verdict: {verdict}.**", ""]
    if code == 1:
        lines += [f"Likely cause of the differences: {likely_cause(ref, run)}.", ""]
    lines += ["| table | rows compared | columns compared | cells compared | cells that differ | status |",
              "|---|---|---|---|---|---|"]
    shown = [r for r in results if not (brief and r.agrees)]
    if brief:
        lines[-2:-2] = [f"{len(results) - len(shown)} of {len(results)} tables agree in every compared cell; "
                        "the others:", ""]
    for r in shown:
        if r.missing_file:
            lines.append(f"| `{r.name}` | — | — | — | — | {_status(r, strict_timing)} |")
        else:
            lines.append(f"| `{r.name}` | {r.rows_compared} of {r.rows_readme} | {len(r.columns_compared)} | "
                         f"{r.cells} | {len(r.diffs)} | {_status(r, strict_timing)} |")
    for r in shown:
        lines += ["", f"## `{r.name}`", "", f"{_md(r.caption)}.", ""]
        if r.missing_file:
            lines.append(f"Missing: `{figures_label}/{r.name}` does not exist (run `make reproduce` first).")
            continue
        matched = (f"matched by {', '.join(f'`{c}`' for c in r.key_columns)}" if r.key_columns
                   else "matched by position")
        lines.append(f"Rows: {r.rows_readme} in the reference, {r.rows_figures} in the figures file, {r.rows_compared} "
                     f"compared ({matched}). Columns compared: "
                     f"{', '.join(f'`{c}`' for c in r.columns_compared) or 'none'}.")
        if r.columns_skipped:
            lines.append(f"Not compared: {', '.join(f'`{c}`' for c in r.columns_skipped)} (prose with numbers).")
        if r.informational:
            lines.append("Timing: informational (measured on the machine that ran it).")
        for p in r.problems:
            lines.append(f"- {p}")
        if r.diffs:
            lines += ["", "| row | column | reference | figures | difference |", "|---|---|---|---|---|"]
            lines += [f"| {_md(d.row)} | {_md(d.column)} | {_md(d.readme)} | {_md(d.figures)} | {d.note} |"
                      for d in r.diffs]
        elif not r.problems:
            lines.append("All compared cells agree.")
    return "\n".join(lines) + "\n"


def _label(p: Path) -> str:
    for base in (Path.cwd(), ROOT):
        try:
            return str(p.resolve().relative_to(base.resolve()))
        except ValueError:
            pass
    return str(p)


def main(argv: list[str] | None = None) -> int:
    from sfaloc.process import ArgumentParser

    ap = ArgumentParser(prog="tools/compare_results.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("--figures", type=Path, default=ROOT / "figures", help="folder with the new tables (default figures/)")
    ap.add_argument("--reference", type=Path, default=REFERENCE,
                    help="the published results (default reference/paper/)")
    ap.add_argument("--out", type=Path, default=ROOT / "build" / "compare" / "comparison.md", help="report file")
    ap.add_argument("--abs-tol", type=float, default=None,
                    help="one absolute tolerance for every number (default: exact on the reference's numeric "
                         f"configuration, else {ABS_TOL} or {SPREAD_FACTOR} x the row's spread)")
    ap.add_argument("--rel-tol", type=float, default=None,
                    help=f"one relative tolerance for every number, 0.05 = 5 %% (default: 0 or {REL_TOL}, as --abs-tol)")
    ap.add_argument("--strict-timing", action="store_true", help="let the timing tables (table-07-*, table-10-cost*) fail the check too")
    ap.add_argument("--brief", action="store_true", help="report only the tables that differ")
    ap.add_argument("--write-reference", action="store_true",
                    help="publish the figures folder's tables as the reference (after make reproduce), instead of comparing")
    args = ap.parse_args(argv)
    for name, value in (("--abs-tol", args.abs_tol), ("--rel-tol", args.rel_tol)):
        if value is not None and (not value >= 0 or math.isinf(value)):
            ap.error(f"{name} {value} must be a finite number >= 0")
    try:
        if not args.figures.is_dir():
            raise ValueError(f"--figures {_label(args.figures)} is not a folder; run `make reproduce` first (it writes "
                             "the tables there), or give the folder of the new tables")
        if args.write_reference:
            record = write_reference(args.figures, args.reference)
            n = len(json.loads(record.read_text())["files"])
            print(f"{n} tables of {_label(args.figures)}/ published to {_label(args.reference)}/ ({RECORD} says "
                  "from which commit, machine and datasets); commit them")
            return 0
        if not args.reference.is_dir():
            raise ValueError(f"--reference {_label(args.reference)} is not a folder; give the folder of the published "
                             "results (default reference/paper/, in git)")
        atomic.check_target(args.out, "--out")
        ref = load_record(args.reference)
        run = run_record(args.figures)
        if args.abs_tol is not None or args.rel_tol is not None:
            tol = Tolerance(args.abs_tol or 0.0, args.rel_tol or 0.0)
        elif same_numerics(ref, run):
            tol = Tolerance()
        else:
            tol = Tolerance(ABS_TOL, REL_TOL, SPREAD_FACTOR)
        results = compare(args.reference, args.figures, tol)
    except (ValueError, OSError) as e:
        print(f"error: {atomic.one_line(e)}", file=sys.stderr)
        return 2
    fig_label = _label(args.figures)
    text = report(results, fig_label, _label(args.reference), tol, ref, run, args.strict_timing, args.brief)
    sys.stdout.write(text)
    atomic.write_text(args.out, text)
    print(f"\nreport written to {_label(args.out)}")
    code = exit_code(results, args.strict_timing)
    missing = [f"{fig_label}/{r.name}" for r in results if r.missing_file]
    if missing:
        print(f"error: {', '.join(missing)} missing: run `make reproduce` first", file=sys.stderr)
    if code == 1:
        print(f"some results differ ({tol.describe()}; see the report)", file=sys.stderr)
    return code


if __name__ == "__main__":
    sys.exit(main())
