"""What giving every recording its own sampling noise (renderer version 3) moved, per method.

    .venv/bin/python tools/noise_change.py             rewrite the block in docs/evidence.md
    .venv/bin/python tools/noise_change.py --check     exit 1 when the block is not what the files give

Reads the last results of renderer version 2 (one sampling seed for every view), kept in
``reference/renderer-v2/`` (notebook 06's and 09's error-per-n tables, as published in
``reference/paper/`` before version 3), and the results of version 3 (kept the same way in
``reference/renderer-v3/``, as published at 6adcb7f, before version 4 changed the world), and
writes, between the ``noise-change`` markers of ``docs/evidence.md``, one row per method at the
largest n: the mean error on the unseen condition (or visit) under each version, the change, and
version 3's 95 % half-width over the splits (notebook 06) or spread over the year's splits (09), the
scale a change should be read against. A method that one version does not have shows "—".
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from sfaloc import atomic
from sfaloc.artefact.prose import read_csv, replace_block

ROOT = Path(__file__).resolve().parents[1]

OLD = ROOT / "reference" / "renderer-v2"
NEW = ROOT / "reference" / "renderer-v3"
DOC = ROOT / "docs" / "evidence.md"
START, END = "<!-- noise-change:start -->", "<!-- noise-change:end -->"
#: (table, the column of n, the spread column's suffix, what the spread is, what is tested)
TABLES = (("table-06-error-per-n", "n_train_conditions", "ci95_m", "95 % half-width", "unseen condition"),
          ("table-09-error-per-n", "n_train_visits", "std_m", "spread over splits", "unseen visit"))


def _value(row: dict, column: str) -> float:
    text = (row or {}).get(column, "")
    try:
        return float(text)
    except ValueError:
        return math.nan


def _cell(v: float, sign: bool = False) -> str:
    return "—" if math.isnan(v) else (f"{v:+.2f}" if sign else f"{v:.2f}")


def rows(old: Path, new: Path, table: str, n_col: str, spread: str) -> tuple[int, list[list[str]]]:
    """(the largest n, one ``[method, v2, v3, change, spread]`` row per method of either file)."""
    a, b = read_csv(old / f"{table}.csv"), read_csv(new / f"{table}.csv")
    n = max(int(float(r[n_col])) for r in b)
    last_a = next((r for r in a if int(float(r[n_col])) == n), {})
    last_b = next(r for r in b if int(float(r[n_col])) == n)
    methods = [c[: -len(" mean_m")] for c in list(b[0]) if c.endswith(" mean_m")]
    methods += [c[: -len(" mean_m")] for c in list(a[0]) if c.endswith(" mean_m") and c[: -len(" mean_m")] not in methods]
    out = []
    for m in methods:
        va, vb = _value(last_a, f"{m} mean_m"), _value(last_b, f"{m} mean_m")
        if math.isnan(va) and math.isnan(vb):
            continue
        out.append([f"`{m}`", _cell(va), _cell(vb), _cell(vb - va, sign=True), _cell(_value(last_b, f"{m} {spread}"))])
    return n, out


def block(old: Path = OLD, new: Path = NEW) -> list[str]:
    """The lines between the markers: one table per results table of :data:`TABLES`."""
    parts = []
    for table, n_col, spread, spread_name, tested in TABLES:
        n, body = rows(old, new, table, n_col, spread)
        head = [f"method ({table}, n = {n})", "one seed (v2), m", "own seeds (v3), m", "change, m",
                f"v3 {spread_name}, m"]
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        lines += ["| " + " | ".join(r) + " |" for r in body]
        parts.append(f"Mean error on the {tested} at n = {n}:\n\n" + "\n".join(lines))
    return "\n\n".join(parts).split("\n")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="tools/noise_change.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="only check that docs/evidence.md's block is current")
    a = ap.parse_args(argv)
    try:
        text = DOC.read_text(encoding="utf-8")
        new = replace_block(text, START, END, block())
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if a.check:
        if new != text:
            print(f"{DOC.relative_to(ROOT)}: the noise-change block is not what {OLD.relative_to(ROOT)} and "
                  f"{NEW.relative_to(ROOT)} give; run `.venv/bin/python tools/noise_change.py`", file=sys.stderr)
            return 1
        return 0
    atomic.write_text(DOC, new)
    print(f"{DOC.relative_to(ROOT)}: noise-change block written")
    return 0


if __name__ == "__main__":
    sys.exit(main())
