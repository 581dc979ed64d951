"""Compare freshly generated tables in figures/ with the numbers published in the README.

    .venv/bin/python tools/compare_results.py [--figures DIR] [--abs-tol 0.05] [--rel-tol 0.05]

(``make compare``, after ``make reproduce``.) The README's results section (between
``<!-- results:start -->`` and ``<!-- results:end -->``, written by ``tools/update_readme.py``)
holds one Markdown table per generated file, each after a bold caption line that ends with
``(`figures/<name>.md`)``. For every such table this tool reads the same-named file in the
figures folder and compares the two cell by cell:

* numeric cells agree when ``|a - b| <= abs_tol`` or ``|a - b| <= rel_tol * max(|a|, |b|)``
  (a run on another CPU or BLAS may differ in the last printed decimal);
* text cells must be equal; a missing value ("—", "-", "nan" or empty) only equals another
  missing value;
* rows are matched by their leading key columns (the fewest first columns whose values are
  unique), columns by header name; a row or column on one side only is a difference;
* ``claims.md``: the claims are matched by their id (C1, C2, ...) and only the verdict is
  compared (the evidence column is prose with numbers and units); both of its tables are (the
  lighting's, and the year's as ``claims.md (table 2)``): a file of several tables is compared
  table by table, in order;
* timing tables (``table-07-*``, ``table-10-cost*``) hold measured times, which differ per machine: they are
  compared and reported but flagged "timing: informational" and do not fail the check
  (``--strict-timing`` makes them count).

The Markdown report goes to stdout and, atomically, to ``build/compare/comparison.md``
(``--out``). Exit status: 0 everything agrees within the tolerance, 1 something differs,
2 a table is missing from the figures folder (or the README has no results section).
"""
from __future__ import annotations

import fnmatch
import math
import os
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path

from sfaloc import atomic

ROOT = Path(__file__).resolve().parents[1]
START, END = "<!-- results:start -->", "<!-- results:end -->"
ABS_TOL, REL_TOL = 0.05, 0.05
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

@dataclass
class Table:
    """A Markdown table: header names and rows of cell strings (as written, stripped)."""

    header: list[str]
    rows: list[list[str]]


def split_row(line: str) -> list[str]:
    """Cells of one Markdown table line ``| a | b |``; ``\\|`` is a literal bar inside a cell."""
    s = line.strip()
    if s.startswith("|"):
        s = s[1:]
    if s.endswith("|") and not s.endswith("\\|"):
        s = s[:-1]
    cells, cur, i = [], [], 0
    while i < len(s):
        if s[i] == "\\" and i + 1 < len(s) and s[i + 1] == "|":
            cur.append("|")
            i += 2
            continue
        if s[i] == "|":
            cells.append("".join(cur).strip())
            cur = []
        else:
            cur.append(s[i])
        i += 1
    cells.append("".join(cur).strip())
    return cells


def _is_separator(cells: list[str]) -> bool:
    return bool(cells) and all(re.fullmatch(r":?-{3,}:?", c) for c in cells)


def parse_tables(text: str) -> list[Table]:
    """Every Markdown table in ``text``, in order (a table: header, ``|---|`` line, rows)."""
    lines = text.splitlines()
    tables, i = [], 0
    while i < len(lines):
        if (lines[i].lstrip().startswith("|") and i + 1 < len(lines)
                and _is_separator(split_row(lines[i + 1]))):
            header = split_row(lines[i])
            rows, j = [], i + 2
            while j < len(lines) and lines[j].lstrip().startswith("|"):
                rows.append(split_row(lines[j]))
                j += 1
            tables.append(Table(header, rows))
            i = j
        else:
            i += 1
    return tables


def readme_blocks(readme_text: str) -> list[tuple[str, str, list[Table]]]:
    """``(file name, caption, tables)`` for each caption of the README's results section: every
    table between it and the next caption (``claims.md`` holds two: the lighting's and the year's).

    Raises ``ValueError`` if the section's markers are missing.
    """
    if START not in readme_text or END not in readme_text:
        raise ValueError(f"the README has no results section (markers {START} ... {END})")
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
    """``(file name, caption, table)``: the first table under each caption of the README's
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


def compare_cells(a: str, b: str, abs_tol: float, rel_tol: float) -> str | None:
    """None if README cell ``a`` and figures cell ``b`` agree, else a short note why not."""
    ma, mb = is_missing(a), is_missing(b)
    if ma or mb:
        return None if ma and mb else "missing on one side"
    xa, xb = as_number(a), as_number(b)
    if xa is not None and xb is not None:
        if math.isclose(xa, xb, rel_tol=rel_tol, abs_tol=abs_tol):
            return None
        d = xb - xa
        rel = abs(d) / max(abs(xa), abs(xb))
        return f"{d:+.4g} ({100 * rel:.1f} %)"
    return None if _plain(a) == _plain(b) else "text differs"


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
                   abs_tol: float = ABS_TOL, rel_tol: float = REL_TOL) -> TableResult:
    """Compare one README table with its figures file's table (see the module docstring)."""
    res = TableResult(name, caption, informational=any(fnmatch.fnmatch(name, p) for p in INFORMATIONAL))
    res.rows_readme, res.rows_figures = len(readme.rows), len(figures.rows)
    if not readme.header:
        res.problems.append("the README has a caption for this file but no table under it")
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
            res.problems.append(f"key column `{h}` is only in the README")
            return res
    for h in readme.header[width:]:
        if only is not None and h not in only:
            res.columns_skipped.append(h)
        elif h in fig_index:
            res.columns_compared.append(h)
        else:
            res.problems.append(f"column `{h}` is only in the README")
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
            res.problems.append(f"row `{key}` is only in the README")
            continue
        res.rows_compared += 1
        for h in res.columns_compared:
            i = readme.header.index(h)
            a, b = cell(rrow, i), frow[i]
            res.cells += 1
            note = compare_cells(a, b, abs_tol, rel_tol)
            if note:
                res.diffs.append(CellDiff(key, h, a, b, note))
    return res


def compare(readme_text: str, figures_dir: Path, abs_tol: float = ABS_TOL,
            rel_tol: float = REL_TOL) -> list[TableResult]:
    """Compare every captioned table of the README's results section with ``figures_dir``."""
    results = []
    for name, caption, readme in readme_blocks(readme_text):
        readme = readme or [Table([], [])]
        path = figures_dir / name
        if not path.is_file():
            r = TableResult(name, caption, missing_file=True,
                            informational=any(fnmatch.fnmatch(name, p) for p in INFORMATIONAL))
            r.rows_readme = len(readme[0].rows)
            results.append(r)
            continue
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            raise ValueError(f"{_label(path)} is not UTF-8 text (damaged); run `make reproduce` again to "
                             "rewrite it") from None
        except OSError as err:
            raise ValueError(f"{_label(path)} cannot be read ({err.strerror})") from None
        tables = parse_tables(text)
        # A file of several tables (claims.md: the lighting's, then the year's) is compared table by
        # table, in order; the second and later are reported as "<file> (table k)".
        for k in range(max(len(readme), len(tables))):
            r = compare_tables(name, caption, readme[k] if k < len(readme) else Table([], []),
                               tables[k] if k < len(tables) else Table([], []), abs_tol, rel_tol)
            if k:
                r.name = f"{name} (table {k + 1})"
                if k >= len(readme):
                    r.problems = [f"table {k + 1} of the figures file is not in the README"]
            results.append(r)
    return results


def exit_code(results: list[TableResult], strict_timing: bool = False) -> int:
    if not results or any(r.missing_file for r in results):
        return 2
    counted = [r for r in results if r.counts or strict_timing]
    return 0 if all(r.agrees for r in counted) else 1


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


def report(results: list[TableResult], figures_label: str, readme_label: str, abs_tol: float,
           rel_tol: float, strict_timing: bool = False) -> str:
    """The Markdown report of :func:`compare`'s results."""
    code = exit_code(results, strict_timing)
    verdict = {0: "everything agrees within the tolerance", 1: "some results differ",
               2: "incomplete: a table is missing from the figures folder"}[code]
    lines = ["# Published results (README) vs a new run (figures)", "",
             f"README: `{readme_label}` (between `{START}` and `{END}`); figures: `{figures_label}/`.",
             f"Numbers agree when they differ by at most {abs_tol:g} or by at most {100 * rel_tol:g} % of the "
             "larger; text must be equal; \"—\" only equals \"—\". "
             + ("Timing tables count towards the verdict (--strict-timing)." if strict_timing else
                "Timing tables (`table-07-*`, `table-10-cost*`) are measured times: reported, not part of the verdict."),
             "", f"**Verdict: {verdict}.**", "",
             "| table | rows compared | columns compared | cells compared | cells that differ | status |",
             "|---|---|---|---|---|---|"]
    for r in results:
        if r.missing_file:
            lines.append(f"| `{r.name}` | — | — | — | — | {_status(r, strict_timing)} |")
        else:
            lines.append(f"| `{r.name}` | {r.rows_compared} of {r.rows_readme} | {len(r.columns_compared)} | "
                         f"{r.cells} | {len(r.diffs)} | {_status(r, strict_timing)} |")
    for r in results:
        lines += ["", f"## `{r.name}`", "", f"{_md(r.caption)}.", ""]
        if r.missing_file:
            lines.append(f"Missing: `{figures_label}/{r.name}` does not exist (run `make reproduce` first).")
            continue
        matched = (f"matched by {', '.join(f'`{c}`' for c in r.key_columns)}" if r.key_columns
                   else "matched by position")
        lines.append(f"Rows: {r.rows_readme} in the README, {r.rows_figures} in the figures file, {r.rows_compared} "
                     f"compared ({matched}). Columns compared: "
                     f"{', '.join(f'`{c}`' for c in r.columns_compared) or 'none'}.")
        if r.columns_skipped:
            lines.append(f"Not compared: {', '.join(f'`{c}`' for c in r.columns_skipped)} (prose with numbers).")
        if r.informational:
            lines.append("Timing: informational (measured on the machine that ran it).")
        for p in r.problems:
            lines.append(f"- {p}")
        if r.diffs:
            lines += ["", "| row | column | README | figures | difference |", "|---|---|---|---|---|"]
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
    ap.add_argument("--readme", type=Path, default=ROOT / "README.md", help="README with the published tables")
    ap.add_argument("--out", type=Path, default=ROOT / "build" / "compare" / "comparison.md", help="report file")
    ap.add_argument("--abs-tol", type=float, default=ABS_TOL, help=f"absolute tolerance for numbers (default {ABS_TOL})")
    ap.add_argument("--rel-tol", type=float, default=REL_TOL, help=f"relative tolerance, 0.05 = 5 %% (default {REL_TOL})")
    ap.add_argument("--strict-timing", action="store_true", help="let the timing tables (table-07-*, table-10-cost*) fail the check too")
    args = ap.parse_args(argv)
    for name, value in (("--abs-tol", args.abs_tol), ("--rel-tol", args.rel_tol)):
        if not value >= 0 or math.isinf(value):
            ap.error(f"{name} {value} must be a finite number >= 0")
    try:
        if not args.readme.is_file():
            raise ValueError(f"--readme {_label(args.readme)} does not exist; give the README with the published "
                             "tables (default README.md)")
        if not args.figures.is_dir():
            raise ValueError(f"--figures {_label(args.figures)} is not a folder; run `make reproduce` first (it writes "
                             "the tables there), or give the folder of the new tables")
        atomic.check_target(args.out, "--out")
        try:
            readme_text = args.readme.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            raise ValueError(f"--readme {_label(args.readme)} is not UTF-8 text; give the README") from None
        try:
            results = compare(readme_text, args.figures, args.abs_tol, args.rel_tol)
        except ValueError as e:
            if "no results section" not in str(e):
                raise
            raise ValueError(f"--readme {_label(args.readme)}: {e}; give the README that `make readme` filled") from None
    except ValueError as e:
        print(f"error: {atomic.one_line(e)}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"error: {atomic.one_line(e)}", file=sys.stderr)
        return 2
    if not results:
        print(f"error: {_label(args.readme)} has no captioned tables in its results section", file=sys.stderr)
        return 2
    fig_label = _label(args.figures)
    text = report(results, fig_label, _label(args.readme), args.abs_tol, args.rel_tol, args.strict_timing)
    sys.stdout.write(text)
    atomic.write_text(args.out, text)
    print(f"\nreport written to {_label(args.out)}")
    code = exit_code(results, args.strict_timing)
    missing = [f"{fig_label}/{r.name}" for r in results if r.missing_file]
    if missing:
        print(f"error: {', '.join(missing)} missing: run `make reproduce` first", file=sys.stderr)
    if code == 1:
        print("some results differ beyond the tolerance (see the report)", file=sys.stderr)
    return code


if __name__ == "__main__":
    sys.exit(main())
