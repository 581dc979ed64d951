"""Numbers in prose that come from the results: each one carries its source, and is refreshed from it.

A number quoted in a document's prose (``docs/discussion.md``, the README) is written after a
comment that names where it comes from, which Markdown does not show::

    falls to <!--=table-06-error-per-n:n_train_conditions=9:fourier-position mean_m-->0.87 m

``table:rows:column``: the CSV ``<table>.csv`` of a results folder, the row whose columns have
the given values (``col=value&col=value``; empty: the first row), and the column. A source of the
form ``params/<profile>.yaml::a.b`` reads a value of a profile instead (a declared setting, such
as the equivalence margin). The number keeps the decimals it is written with (and a ``+`` sign).

:func:`refresh` rewrites every sourced number from a results folder (``make readme``, from the
run's ``figures/``); :func:`problems` lists every sourced number that disagrees with its source,
every source that cannot be read, and every number with a unit (metres, per cent) in the prose
that has no source: a test runs it on the committed documents against the published reference
results (``reference/paper/``), so that no typed number survives in them.
"""
from __future__ import annotations

import csv
import re
from functools import lru_cache
from pathlib import Path

import yaml

#: A sourced number: the comment, then the number as written.
SOURCED = re.compile(r"<!--=(?P<source>[^>]*?)-->(?P<num>[-+]?\d+(?:\.\d+)?)")
#: A number with a unit that must carry a source (decimal metres, per cent of a result).
UNIT_NUMBER = re.compile(r"(?<![\w.=+-])[-+]?\d+\.\d+(?= ?m\b)")
#: What is not prose: generated blocks, code spans, other comments, link targets.
_NOT_PROSE = re.compile(r"<!-- (\w+):start -->.*?<!-- \1:end -->|`[^`\n]*`|<!--(?!=).*?-->|\]\([^)]*\)", re.S)


def read_csv(path: Path) -> list[dict]:
    """The rows of a results table's CSV (a dict per row); ValueError names a missing file."""
    if not path.is_file():
        raise ValueError(f"{path.name} is missing in {path.parent}; run `make reproduce` first")
    with path.open(newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def lookup(source: str, results: Path, root: Path) -> float:
    """The value a source names (module docstring), from the CSV tables in ``results`` or a
    profile under ``root``; ValueError says what is missing."""
    source = source.strip()
    if source.startswith("params/"):  # params/<profile>.yaml::a.b
        file, _, path = source.partition("::")
        value = yaml.safe_load((root / file).read_text(encoding="utf-8"))
        for key in path.split("."):
            if not isinstance(value, dict) or key not in value:
                raise ValueError(f"{file} has no {path}")
            value = value[key]
        return float(value)
    try:
        table, rows, column = source.split(":", 2)
    except ValueError:
        raise ValueError(f"source {source!r} is not table:rows:column") from None
    data = _cached_csv(str(results / f"{table}.csv"))
    for cond in filter(None, (c.strip() for c in rows.split("&"))):
        key, _, want = cond.partition("=")
        data = [r for r in data if r.get(key.strip()) == want.strip()]
    if not data:
        raise ValueError(f"{table}.csv has no row {rows!r}")
    if column not in data[0]:
        raise ValueError(f"{table}.csv has no column {column!r}")
    return float(data[0][column])


@lru_cache(maxsize=64)
def _cached_csv(path: str) -> list[dict]:
    return read_csv(Path(path))


def _format(value: float, written: str) -> str:
    decimals = len(written.split(".")[1]) if "." in written else 0
    text = f"{value:.{decimals}f}"
    if written.startswith("+") and value >= 0:
        text = "+" + text
    return text


def refresh(text: str, results: Path, root: Path) -> str:
    """``text`` with every sourced number rewritten from its source (ValueError on a bad source)."""
    _cached_csv.cache_clear()
    return SOURCED.sub(lambda m: m.group(0)[: m.start("num") - m.start()] +
                       _format(lookup(m.group("source"), results, root), m.group("num")), text)


def problems(text: str, results: Path, root: Path, name: str = "") -> list[str]:
    """What is wrong with the numbers of ``text``'s prose, one line each (empty: nothing)."""
    _cached_csv.cache_clear()
    out = []
    for m in SOURCED.finditer(text):
        try:
            value = lookup(m.group("source"), results, root)
        except (ValueError, OSError) as err:
            out.append(f"{name}: source {m.group('source')!r}: {err}")
            continue
        if _format(value, m.group("num")) != m.group("num"):
            out.append(f"{name}: {m.group('num')} but {m.group('source')} says {_format(value, m.group('num'))}")
    prose = SOURCED.sub(" ", _NOT_PROSE.sub(" ", text))
    for m in UNIT_NUMBER.finditer(prose):
        line = prose[max(0, prose.rfind("\n", 0, m.start()) + 1): prose.find("\n", m.end())].strip()
        out.append(f"{name}: {m.group(0)} m has no source (write <!--=table:rows:column--> before it): {line[:100]}")
    return out


def replace_block(text: str, start: str, end: str, lines: list[str]) -> str:
    """``text`` with what stands between the markers ``start`` and ``end`` replaced by ``lines``
    (a blank line after ``start`` and before ``end``): the generated sections of the README and
    the docs. ValueError if a marker is missing."""
    if start not in text or end not in text:
        raise ValueError(f"lacks the markers {start} ... {end}")
    head, rest = text.split(start, 1)
    return head + "\n".join([start, ""] + lines + ["", end]) + rest.split(end, 1)[1]
