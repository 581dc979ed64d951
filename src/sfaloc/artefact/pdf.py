"""The report as a PDF: the claims with links to their evidence, then every figure and the key
tables, numbered, with captions that name the notebook that made them.

Built offline with Typst (the ``typst`` package from the lock: a self-contained compiler with its
own fonts, no TeX installation and no network), which is why it was chosen over nbconvert's LaTeX
route (a TeX distribution is not a Python package the project's files can install). The Typst
source is written beside the PDF (``report/report.typ``) so that a reader can see what it is made of.

Text goes into Typst as string literals (``#"..."``), never as markup, so that a method name with
an underscore or a ``*`` in a caption cannot change the typesetting.
"""
from __future__ import annotations

import re
from pathlib import Path

from sfaloc import atomic

#: Tables printed in the PDF (in this order) when the run made them: narrow enough for a page; the
#: others are named, with their file, at the end.
KEY_TABLES = ("table-06-comparisons", "table-06-same-condition-control", "table-07-timing-ratios",
              "table-09-error-summary", "table-09-comparisons", "table-10-readouts", "table-11-error-by-test-set")
#: At most this many columns in a printed table (the key columns first; the file has them all).
MAX_COLUMNS = 8
#: The bibliography (BibTeX), printed at the end; the intro cites the reproduced paper by its key.
BIBLIOGRAPHY = Path(__file__).resolve().parents[3] / "docs" / "references.bib"
PAPER_KEY = "haris2019"
def _referenced() -> list[str]:
    """Every figure and table some claim's evidence names, in order: the PDF refers to the ones its
    row of the evaluator's page names (one list, evaluation.ROWS)."""
    from sfaloc.artefact.evaluation import ROWS, evidence_names

    return list(dict.fromkeys(n for r in ROWS for n in evidence_names(r.claim, r.experiment)))


def _s(text: str) -> str:
    """A Typst string literal of ``text``: shown as it is, never read as markup."""
    return '"' + str(text).replace("\\", "\\\\").replace('"', '\\"').replace("\n", " ") + '"'


def _label(name: str) -> str:
    """A Typst label for a figure or table name (letters, digits, ``-``, ``_``, ``.``, ``:``)."""
    return re.sub(r"[^A-Za-z0-9_.:-]", "-", name)


def _md_table(text: str) -> tuple[list[str], list[list[str]]]:
    """Header and rows of the first Markdown table in ``text``
    (:func:`sfaloc.artefact.tables.parse_tables`)."""
    from sfaloc.artefact.tables import parse_tables

    tables = parse_tables(text)
    if not tables:
        raise ValueError("no Markdown table")
    return tables[0].header, tables[0].rows


def _made_by(href: str | None) -> str:
    """Typst content that links a caption to the cell of the HTML report that made its figure or
    table (``href``: ``NN-name.html#cell-id=...``, relative to the report folder where the PDF
    lies); nothing when no cell is known."""
    return f" #link({_s(href)})[#{_s('(the cell that made it)')}]" if href else ""


def _table(name: str, text: str, caption: str, cell: str | None = None) -> str:
    header, rows = _md_table(text)
    cut = len(header) > MAX_COLUMNS
    header, rows = header[:MAX_COLUMNS], [r[:MAX_COLUMNS] for r in rows]
    note = f" (the first {MAX_COLUMNS} columns; all of them in figures/{name}.csv)" if cut else ""
    cells = ", ".join(f"strong({_s(h)})" for h in header) + ", " + ", ".join(_s(c) for r in rows for c in r)
    return (f"#figure(text(size: 7pt, table(columns: {len(header)}, inset: 3pt, {cells})),\n"
            f"  caption: [#{_s(caption + note)}{_made_by(cell)}], kind: table) <{_label(name)}>\n")


def _claims(claims_md: str) -> str:
    """The claims tables of ``claims.md``, each claim with references to its evidence."""
    from sfaloc.artefact.evaluation import evidence_names

    out = []
    for block in re.split(r"\n(?=### )", claims_md):
        heading = re.match(r"### (.+)", block)
        if heading:
            out.append(f"== #{_s(heading.group(1))}\n")
        experiment = "year" if heading and "year" in heading.group(1) else "lighting"
        rows = [l for l in block.splitlines() if re.match(r"\|\s*C\d:", l)]
        if not rows:
            continue
        cells = []
        for line in rows:
            claim, verdict, evidence = [c.strip() for c in line.strip().strip("|").split("|")[:3]]
            cid = claim.split(":")[0]
            refs = " ".join(f"@{_label(ref)}" for ref in evidence_names(cid, experiment))
            cells += [_s(claim), f"strong({_s(verdict.strip('*'))})", f"[#{_s(evidence)} {refs}]"]
        out.append(f"#text(size: 8pt, table(columns: (3fr, 1.3fr, 6fr), inset: 4pt, "
                   f"strong(\"claim\"), strong(\"verdict\"), strong(\"evidence\"), {', '.join(cells)}))\n")
    return "\n".join(out)


def _glossary() -> str:
    """The method names once in words (:mod:`sfaloc.artefact.glossary`)."""
    from sfaloc.artefact.glossary import legend_rows

    cells = ", ".join(f"raw({_s(n)}), {_s(m)}" for n, m in legend_rows())
    return ("= #\"Method names\"\n#text(size: 8pt, table(columns: (1.6fr, 5fr), inset: 3pt, stroke: none, "
            f"{cells}))\n")


def typst_source(figures: Path, claims_md: str, title: str, intro: str, provenance: str,
                 captions: dict[str, str], notebooks: dict[str, str],
                 cells: dict[str, str] | None = None) -> tuple[str, list[Path]]:
    """The Typst document of the report and the figure files it shows.

    ``figures``: the profile's figures folder (``fig-*.png``, ``table-*.md``); ``captions``:
    caption per figure name (others get their notebook's title); ``notebooks``: title per
    notebook number (``"06"``), named in every caption; ``cells``: per figure or table name the
    HTML report's link to the cell that made it, linked from its caption."""
    cells = cells or {}
    pngs = sorted(figures.glob("fig-*.png"))
    # no date and Typst's own fonts only: the same inputs give the same bytes on every machine
    parts = [f"#set document(title: {_s(title)}, date: none)",
             '#set page(paper: "a4", margin: 1.8cm, numbering: "1")', '#set text(size: 10pt, font: "Libertinus Serif")',
             '#show raw: set text(font: "DejaVu Sans Mono")',
             '#set heading(numbering: "1.")', "#show link: underline",
             f"#align(center, text(size: 16pt, strong({_s(title)})))", f"#par(justify: true)[#{_s(intro)} @{PAPER_KEY}]",
             f"#text(size: 8pt)[#{_s(provenance)}]", "#outline(depth: 1)", "= #\"The claims and their verdicts\"",
             f"#par[#{_s('Each claim is followed by its evidence: the figures and tables it rests on are referred to by number.')}]",
             _claims(claims_md), _glossary(), "= #\"Figures\""]
    refs = _referenced()
    for png in pngs:
        nb = png.stem[4:6]
        lead = f"{captions[png.stem]}. " if png.stem in captions else ""
        text = f"{lead}Notebook {notebooks.get(nb, nb)}; file figures/{png.name}"
        # at most ~40 % of a page high, so that two figures share a page
        parts.append(f"#figure(image({_s('figures/' + png.name)}, width: 100%, height: 38%, fit: \"contain\"),\n"
                     f"  caption: [#{_s(text)}{_made_by(cells.get(png.stem))}]) <{_label(png.stem)}>\n")
    parts.append("= #\"Key tables\"")
    shown = []
    for name in dict.fromkeys(list(KEY_TABLES) + [r for r in refs if r.startswith("table-")]):
        md = figures / f"{name}.md"
        if md.is_file():
            nb = name[6:8]
            parts.append(_table(name, md.read_text(encoding="utf-8"),
                                f"Notebook {notebooks.get(nb, nb)}; file figures/{name}.md", cells.get(name)))
            shown.append(name)
    missing = sorted(r for r in refs if r not in shown and not (figures / f"{r}.png").is_file())
    for name in missing:  # a claim refers to it: it must exist as a label
        parts.append(f"#figure([#{_s(f'{name}: not made by this run')}], kind: table, "
                     f"caption: [#{_s(name)}]) <{_label(name)}>")
    others = sorted(p.stem for p in figures.glob("table-*.md") if p.stem not in shown)
    if others:
        parts.append(f"#par[#{_s('Every other table is a file in figures/ (CSV and Markdown): ' + ', '.join(others) + '.')}]")
    parts.append(f'#bibliography("{BIBLIOGRAPHY.name}", title: "References", full: true)')
    return "\n".join(parts) + "\n", pngs


def build_pdf(report: Path, claims_md: str, title: str, intro: str, provenance: str,
              captions: dict[str, str], notebooks: dict[str, str], cells: dict[str, str] | None = None) -> Path:
    """Write ``report/report.pdf`` (and its source, ``report/report.typ``) from the figures and
    tables the report has copied into ``report/figures/``; returns the PDF's path. ``cells``: as
    in :func:`typst_source`."""
    import typst

    source, pngs = typst_source(report / "figures", claims_md, title, intro, provenance, captions, notebooks, cells)
    for png in pngs:  # name a damaged figure, rather than leave it to the typesetter's message
        try:
            import matplotlib.image

            matplotlib.image.imread(png)
        except (OSError, ValueError, SyntaxError) as err:
            raise ValueError(f"{png.name} is not a readable PNG ({atomic.one_line(err)}); run notebook "
                             f"{png.stem[4:6]} again to write it") from None
    typ, pdf = report / "report.typ", report / "report.pdf"
    if not BIBLIOGRAPHY.is_file():
        raise ValueError(f"the bibliography {BIBLIOGRAPHY} is missing; restore it from the repository (git checkout -- docs/references.bib)")
    atomic.copy_file(BIBLIOGRAPHY, report / BIBLIOGRAPHY.name)  # Typst reads files inside its root only
    atomic.write_text(typ, source)
    with atomic.atomic_path(pdf) as tmp:
        try:
            typst.compile(str(typ), output=str(tmp), root=str(report), ignore_system_fonts=True)
        except typst.TypstError as err:
            raise ValueError(f"the report's PDF could not be typeset: {atomic.one_line(err)}") from None
    return pdf
