"""Reading back what the notebooks write through :mod:`sfaloc.artefact.plotting`: the Markdown
tables of :func:`~sfaloc.artefact.plotting.save_table` (the report, its PDF and
tools/compare_results.py read them) and the provenance files of
:func:`~sfaloc.artefact.plotting.set_context`.

Apart from plotting so that a reader needs no matplotlib: tools/compare_results.py starts in
0.3 s instead of 0.8 s. Every reader (the report, its PDF, make readme, compare) imports them from here.
"""
from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path


def provenance_record(figures_dir: Path) -> dict:
    """How a figures folder was made, read back from the ``provenance-*.json`` that
    :func:`~sfaloc.artefact.plotting.set_context` writes: ``machine`` (the one machine
    record they share, or None if they disagree or lack one), ``source`` (commit), ``datasets``
    (name -> checksum) and ``notebooks``."""
    machines, sources, datasets, notebooks = [], [], {}, []
    for prov in sorted(figures_dir.glob("provenance-*.json")):
        try:
            d = json.loads(prov.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        if not isinstance(d, dict):
            continue
        notebooks.append(str(d.get("notebook", prov.stem)))
        machines.append(d.get("machine"))
        sources.append(d.get("source"))
        ds = d.get("dataset")
        for one in (ds if isinstance(ds, list) else [ds] if ds else []):
            if isinstance(one, dict) and "name" in one:
                datasets[str(one["name"])] = one.get("checksum")
    machine = machines[0] if machines and all(m == machines[0] for m in machines) else None
    source = sources[0] if sources and all(s == sources[0] for s in sources) else None
    return {"machine": machine, "source": source, "datasets": datasets, "notebooks": notebooks}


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
    # a bar splits unless a backslash stands right before it (then the pair is one literal bar)
    return [c.replace("\\|", "|").strip() for c in _UNESCAPED_BAR.split(s)]


_UNESCAPED_BAR = re.compile(r"(?<!\\)\|")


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
