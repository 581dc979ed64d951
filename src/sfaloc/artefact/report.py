"""The report: executed notebooks as HTML with an index page, and the claims table.

    python -m sfaloc.artefact.report --profile paper     (prints the report's broken links, if any; exit 1)
    python -m sfaloc.artefact.report --profile quick --build DIR --figures DIR    (another build)

- ``build/<profile>/report/``, self-contained: ``NN-name.html`` from every executed notebook in
  ``build/<profile>/`` (nbconvert's lab template extended by a navigation bar and CSS for wide
  outputs; links to ``NN-name.ipynb`` rewritten to the pages), ``index.html`` (what the artefact
  is, contents down to each notebook's sections, the claims table, the key figures) and
  ``figures.html`` (every figure and table of the profile, copied into ``report/figures/``).
  Templates: :mod:`sfaloc.artefact.report_templates`; :func:`check_report` checks every link.
  The pages load nothing from the internet: MathJax (the notebooks' formulas) comes from the
  jupyter-server-mathjax package, copied into ``report/mathjax/`` (:func:`mathjax_files`), and
  require.js, which nbconvert's template loads from a CDN for widgets, is left out (the pages
  have none).
- ``claims.md`` in the profile's figures folder: the claims table of :mod:`sfaloc.artefact.claims`,
  computed from the result files the notebooks write.

Why nbconvert and a template rather than a book tool: Jupyter Book 2 needs Node.js and Jupyter
Book 1 pulls in the whole Sphinx stack, while nbconvert (with jinja2, mistune and bs4) is already
installed for the notebooks. Every file is written atomically and is the same bytes for the same inputs.

Every input is read and checked before the first file is written: a missing build folder, an
executed notebook or a result file that is damaged (truncated, not JSON, not a notebook) stops
the command with one line ``error: ...`` naming the file, exit 2, and nothing written.
"""
from __future__ import annotations

import json
import re
import sys
from pathlib import Path


from sfaloc import atomic
from sfaloc.paths import BUILD, check_profile, figures_dir, shown
from sfaloc.artefact.claims import RERUN, CLAIM_NOTEBOOKS, claims_markdown
from sfaloc.artefact.report_templates import FIGURES, INDEX, NOTEBOOK, NOTEBOOK_CSS, render_page

def _md_to_html(text: str) -> str:
    """Markdown (with tables) as HTML, by mistune 3 (which nbconvert depends on)."""
    import mistune

    return mistune.create_markdown(escape=True, plugins=["table"])(text)


def _sections(page: str) -> list[dict]:
    """``{"id", "title"}`` of every second-level heading of the Markdown cells of an nbconvert lab
    page, with the ids nbconvert gave them (so that links to them resolve)."""
    from bs4 import BeautifulSoup

    soup = BeautifulSoup(page, "html.parser")
    sections = []
    for h in soup.find_all("h2"):
        if h.find_parent("div", class_="jp-MarkdownCell") is None:
            continue
        for a in h.find_all("a", class_="anchor-link"):
            a.decompose()
        text = " ".join(h.get_text().split())
        if h.get("id"):
            sections.append({"id": h["id"], "title": text})
    return sections


#: MathJax's configuration for the notebook pages (nbconvert's default, TeX-AMS_CHTML-full, is
#: not in the package: this one reads the same TeX and draws it with the HTML-CSS output).
MATHJAX_CONFIG = "TeX-AMS-MML_HTMLorMML-full,Safe"
#: What of the package's MathJax the pages never load, and the report does not carry (~7 of its
#: 10 MB): the SVG output, the accessibility explorer's speech rules, other languages than English.
_MATHJAX_LEFT_OUT = ("jax/output/SVG/", "extensions/a11y/mathmaps/", "extensions/a11y/mathjax-sre.js",
                     "localization/")
_MATHJAX_KEPT = ("localization/en/",)


def mathjax_files() -> list[tuple[Path, str]]:
    """(source file, path under ``report/mathjax/``) of every MathJax file a report carries,
    sorted. ValueError, saying how to install it, when jupyter-server-mathjax is missing."""
    try:
        import jupyter_server_mathjax
    except ImportError:
        raise ValueError("the report needs MathJax from the jupyter-server-mathjax package, which is not "
                         "installed; run `make venv` (it is in requirements.lock)") from None
    root = Path(jupyter_server_mathjax.__file__).parent / "static"
    out = []
    for f in sorted(root.rglob("*")):
        rel = f.relative_to(root).as_posix()
        if f.is_file() and (rel.startswith(_MATHJAX_KEPT) or not rel.startswith(_MATHJAX_LEFT_OUT)):
            out.append((f, rel))
    return out


#: A figure's or table's name written in a cell (what it saves): the cell a caption links to.
_MADE = re.compile(r"""["']((?:fig|table)-\d\d-[A-Za-z0-9_-]+)["']""")
_NB_LINK = re.compile(r'(href=")(\d\d-[^"#/]*)\.ipynb((?:#[^"]*)?")')


def page_meta(figures: Path, stem: str, profile: str) -> str:
    """One line for a notebook's page: the profile, and the commit and machine its provenance
    file (``figures/provenance-<stem>.json``) records; what is not recorded is said so."""
    try:
        prov = json.loads((figures / f"provenance-{stem}.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        prov = None
    if not isinstance(prov, dict):
        return f"Profile {profile}; this notebook's provenance file is missing (run it again to record it)."
    src = prov.get("source") if isinstance(prov.get("source"), dict) else {}
    machine = prov.get("machine") if isinstance(prov.get("machine"), dict) else {}
    commit = src.get("commit")
    commit = (f"commit {commit[:10]}" + (" with uncommitted changes" if src.get("dirty") else "")) if commit \
        else "no recorded commit"
    return f"Profile {profile}; executed at {commit} on {machine.get('cpu') or 'an unrecorded machine'}."


def _notebook_pages(notebooks: list[Path], nbs: list, figures: Path | None = None, profile: str = "") -> list[dict]:
    """Render every executed notebook (``nbs``, read from ``notebooks``) as the HTML of
    ``report/NN-name.html``; returns, in order, each page's href, title, second-level sections
    and ``html`` (written by :func:`build_report`), and ``made``: each figure or table name a cell
    writes literally -> that cell's anchor on the page (``cell-id=<id>``, nbconvert's). ValueError
    names a notebook nbconvert cannot render."""
    from nbconvert import HTMLExporter

    exporter = HTMLExporter(template_name="lab")
    exporter.raw_template = NOTEBOOK
    exporter.mathjax_url = f"mathjax/MathJax.js?config={MATHJAX_CONFIG}"
    titles = [next((line.lstrip("#").strip().replace("`", "") for c in nb.cells if c.cell_type == "markdown"
                    for line in c.source.splitlines() if line.startswith("# ")), p.stem)
              for p, nb in zip(notebooks, nbs)]
    pages = []
    for i, (path, nb) in enumerate(zip(notebooks, nbs)):
        link = lambda j: {"href": f"{notebooks[j].stem}.html", "title": titles[j]} if 0 <= j < len(nbs) else None
        resources = {"metadata": {"name": titles[i]},
                     "sfaloc": {"index": "index.html", "figures": "figures.html", "prev": link(i - 1),
                                "next": link(i + 1), "css": NOTEBOOK_CSS,
                                "meta": page_meta(figures, path.stem, profile) if figures is not None else ""}}
        try:
            body, _ = exporter.from_notebook_node(nb, resources=resources)
        except Exception as err:  # nbconvert and its filters raise many kinds
            raise ValueError(f"{shown(path)} cannot be rendered as HTML ({type(err).__name__}: "
                             f"{atomic.one_line(err)}); run the notebook again or delete it") from None
        body = _NB_LINK.sub(r"\1\2.html\3", body)
        made = {}
        for c in nb.cells:
            if c.cell_type == "code" and c.get("id") and f'id="cell-id={c.id}"' in body:
                for m in _MADE.finditer(c.source):
                    made.setdefault(m.group(1), f"cell-id={c.id}")
        pages.append({"stem": path.stem, "href": f"{path.stem}.html", "title": titles[i], "sections": _sections(body),
                      "html": body, "made": made})
    return pages


#: The figures the index shows, in this order, when the profile has them, with their captions.
KEY_FIGURES = [
    ("fig-06-error-vs-conditions", "Mean localization error on the unseen condition against the number of "
                                   "training conditions n, for every method of the experiment"),
    ("fig-01-dataset-overview", "The simulated dataset: the route and views under the different conditions"),
    ("fig-06-predicted-vs-true", "Predicted against true positions, for the fewest and the most training conditions"),
    ("fig-09-one-place-over-the-year", "The year outdoors: the charging station on every visit of the year"),
    ("fig-09-error-in-date-order", "The year outdoors: error on the next visit against the number of visits so far, "
                                   "in date order from several starting dates"),
    ("fig-10-readout-answers", "Ours, beyond the paper: where each readout of the Fourier model's slow outputs places "
                               "the unseen condition's views (the paper's linear readout draws a shrunken loop)"),
    ("fig-10-in-sample-vs-unseen", "Ours: each model and readout's error on its own training images and on the "
                                   "unseen condition"),
    ("fig-10-cost-vs-map-size", "Ours: memory and time per frame against the number of training recordings: "
                                "the map grows, the SFA model with a fixed-size readout does not"),
    ("fig-11-error-by-test-set", "Ours: harder tests — beside the route, between its places, turned round, and "
                                 "under kinds of condition the training lightings did not contain"),
]


def _notebook_number(name: str) -> str | None:
    """The notebook number (``"06"``) a figure, table, results or provenance file name carries."""
    m = re.match(r"(?:fig|table|results|provenance)-(\d\d)", name)
    return m.group(1) if m else None


def cell_links(pages: list[dict]) -> dict[str, str]:
    """Per figure or table name, the link to the cell of its notebook's page that wrote it
    (``NN-name.html#cell-id=...``; a name no cell writes literally has none): the captions of the
    figures page and of the PDF."""
    links = {}
    for p in pages:
        for name, anchor in p.get("made", {}).items():
            if _notebook_number(name) == p["stem"][:2]:
                links[name] = f"{p['href']}#{anchor}"
    return links


def _figure_files(figures: Path, report: Path, pages: list[dict]) -> dict:
    """Copy the figures folder's figures, tables and result files into ``report/figures/``;
    returns what the figures page lists (``figs``, ``tables``, ``files``)."""
    by_number = {p["stem"][:2]: p for p in pages}

    def notebook(name: str):
        return by_number.get(_notebook_number(name))

    cell = cell_links(pages).get

    from sfaloc.artefact.plotting import split_wide

    out = report / "figures"
    figs, tables, files = [], [], []
    for png in sorted(figures.glob("*.png")):
        pdf = png.with_suffix(".pdf")
        atomic.copy_file(png, out / png.name)
        if pdf.exists():
            atomic.copy_file(pdf, out / pdf.name)
        figs.append({"name": png.stem, "id": png.stem, "src": f"figures/{png.name}",
                     "pdf": f"figures/{pdf.name}" if pdf.exists() else None, "notebook": notebook(png.stem),
                     "cell": cell(png.stem)})
    for md in sorted(figures.glob("*.md")):
        if md.name in ("README.md", "claims.md"):
            continue
        csv = md.with_suffix(".csv")
        atomic.copy_file(md, out / md.name)
        if csv.exists():
            atomic.copy_file(csv, out / csv.name)
        text = md.read_text(encoding="utf-8")
        rows = max(0, sum(line.startswith("|") for line in text.splitlines()) - 2)
        tables.append({"name": md.stem, "id": md.stem, "src": f"figures/{md.name}", "html": _md_to_html(split_wide(text)),
                       "rows": rows,
                       "csv": f"figures/{csv.name}" if csv.exists() else None, "notebook": notebook(md.stem),
                       "cell": cell(md.stem)})
    listed = {p.name for p in figures.glob("*.png")} | {p.with_suffix(".pdf").name for p in figures.glob("*.png")}
    listed |= {p.name for p in figures.glob("*.md")} | {p.with_suffix(".csv").name for p in figures.glob("*.md")}
    for f in sorted(figures.iterdir()):
        if f.is_file() and not f.name.startswith(".") and f.name not in listed and f.suffix in (".json", ".csv", ".pdf", ".md"):
            atomic.copy_file(f, out / f.name)
            files.append({"name": f.name, "src": f"figures/{f.name}"})
    return {"figs": figs, "tables": tables, "files": files}


def _groups(listing: dict, pages: list[dict]) -> list[dict]:
    """The figures and tables of ``listing`` grouped by the notebook that wrote them, in the
    notebooks' order; those of no executed notebook last."""
    groups = [{"id": f"notebook-{p['stem'][:2]}", "title": p["title"], "notebook": p,
               "figs": [f for f in listing["figs"] if f["notebook"] is p],
               "tables": [t for t in listing["tables"] if t["notebook"] is p]} for p in pages]
    other = {"id": "other", "title": "Other figures and tables", "notebook": None,
             "figs": [f for f in listing["figs"] if f["notebook"] is None],
             "tables": [t for t in listing["tables"] if t["notebook"] is None]}
    return [g for g in groups + [other] if g["figs"] or g["tables"]]


INTRO = ("An executable reproduction of Haris, Franzius & Bauer-Wersing, “Robust Outdoor Self-localization "
         "In Changing Environments” (IEEE/RSJ IROS 2019): a robot learns its position from single "
         "omnidirectional images by Slow Feature Analysis, made robust to changing lighting by joining "
         "recordings of the same route by position. Every number, figure and table here was computed by "
         "the notebooks below, each executed after those whose results it reads, on a simulated Blender "
         "dataset; the claims table is generated from their result files, not typed.")


def build_report(profile: str, build: Path | None = None, figures: Path | None = None,
                 with_solutions: bool = False) -> Path:
    """Write ``<build>/report/``: every executed notebook of ``build`` as an HTML page, ``index.html``
    (contents, claims table, key figures) and ``figures.html`` (every figure and table of
    ``figures``, copied into ``report/figures/``), and ``claims.md`` in ``figures``.

    ``build`` defaults to ``build/<profile>/``, ``figures`` to the profile's figures folder. Every
    input is read and checked first: ValueError, naming the culprit, for a missing build or
    figures folder, a damaged executed notebook or result file, or a folder that cannot be
    written, and then nothing is written. Every file is written atomically and is the same
    bytes for the same inputs. Returns the index path. The exercises' solutions and their
    checks' verdicts are left out (the pages are the course's reading) unless ``with_solutions``
    (a teacher's build, written to ``<build>/report-solutions/`` instead).
    """
    from sfaloc.artefact.runbook import read_notebook

    check_profile(profile)
    make = f"make {'reproduce' if profile == 'paper' else 'quick'}"
    build = (Path(build) if build is not None else BUILD / profile).resolve()
    if not build.is_dir():
        what = "is a file, not a folder" if build.exists() else "does not exist"
        raise ValueError(f"the build folder {shown(build)} {what}; run `{make}` first (it executes the notebooks "
                         "into it), or give the folder of the executed notebooks with --build")
    notebooks = sorted(build.glob("[0-9][0-9]-*.ipynb"))
    if not notebooks:
        raise ValueError(f"no executed notebooks in {shown(build)}; run `{make}`")
    if figures is not None:
        figures = Path(figures).resolve()
        if not figures.is_dir():
            what = "is a file, not a folder" if figures.exists() else "does not exist"
            raise ValueError(f"the figures folder {shown(figures)} {what}; give the folder the notebooks wrote "
                             "their figures and result files to (--figures)")
    report = atomic.check_target(build / ("report-solutions" if with_solutions else "report"), "the report folder", folder=True,
                                 remedy="give another --build")
    nbs = [read_notebook(path, remedy=f"delete it and run `{make}` to execute it again") for path in notebooks]
    figures = figures if figures is not None else figures_dir(profile)
    atomic.check_target(figures / "claims.md", "the figures folder's claims.md")
    for nb in CLAIM_NOTEBOOKS:  # a notebook that ran but left no results would make its claims silently untested
        if (build / f"{nb}.ipynb").is_file() and not (figures / f"results-{nb}.json").is_file():
            raise ValueError(f"notebook {nb} ran ({shown(build / (nb + '.ipynb'))}) but its results file "
                             f"{shown(figures / ('results-' + nb + '.json'))} is missing; "
                             + RERUN.format(nb=nb, profile=profile))
    claims = claims_markdown(profile, figures)
    if not with_solutions:
        from sfaloc.artefact.student import without_solutions

        shown_nbs = []
        for path, nb in zip(notebooks, nbs):
            try:
                shown_nbs.append(without_solutions(nb))
            except ValueError as err:  # an executed copy of an older notebook: exercises laid out otherwise
                raise ValueError(f"{shown(path)}: its exercises are not laid out as today's notebooks' ({err}); "
                                 f"delete it and run `{make}` to execute it again") from None
        nbs = shown_nbs
    pages = _notebook_pages(notebooks, nbs, figures, profile)
    mathjax = mathjax_files()
    # Everything is read and rendered: from here on only writes.
    made = atomic.make_dirs(report) + ([] if (report / "figures").exists() else [report / "figures"])
    try:
        atomic.sweep_stale(report, recursive=True)
        atomic.sweep_stale(figures)
        index = _write_report(profile, build, figures, report, claims, pages, mathjax)
    except BaseException:
        atomic.remove_empty(made)
        raise
    return index


def _write_report(profile: str, build: Path, figures: Path, report: Path, claims: str, pages: list[dict],
                  mathjax: list[tuple[Path, str]]) -> Path:
    """The writing half of :func:`build_report`."""
    claims_path = atomic.write_text(figures / "claims.md", claims)
    for src, rel in mathjax:
        (report / "mathjax" / rel).parent.mkdir(parents=True, exist_ok=True)
        atomic.copy_file(src, report / "mathjax" / rel)
    for page in pages:
        atomic.write_text(report / f"{page['stem']}.html", page["html"])
    listing = _figure_files(figures, report, pages)
    atomic.copy_file(claims_path, report / "figures" / "claims.md")
    by_name = {f["name"]: f for f in listing["figs"]}
    key = [dict(by_name[name], caption=caption) for name, caption in KEY_FIGURES if name in by_name]
    claims_body = claims.split("\n", 1)[1]  # without its "# ..." title: the page has its own
    claims_html = _md_to_html(claims_body).replace("<table>", '<table class="claims">')  # both tables
    title = f"Robust outdoor self-localization with SFA — reproduction report ({profile} profile)"
    context = {"profile": profile, "build": shown(build), "figures": shown(figures), "pdf": "report.pdf"}
    from sfaloc.artefact.glossary import legend_rows

    atomic.write_text(report / "index.html", render_page(
        INDEX, title=title, intro=INTRO, notebooks=pages, claims=claims_html, key_figures=key,
        glossary=legend_rows(), **context))
    atomic.write_text(report / "figures.html", render_page(
        FIGURES, title=f"Figures and tables ({profile} profile)", groups=_groups(listing, pages),
        files=listing["files"], **context))
    keep = {f"{p['stem']}.html" for p in pages} | {"index.html", "figures.html", "report.pdf", "report.typ"}
    keep_figs = {Path(f[k]).name for group in listing.values() for f in group for k in ("src", "pdf", "csv") if f.get(k)}
    keep_figs.add("claims.md")
    carried = {report / "mathjax" / rel for _, rel in mathjax}
    for stale in [p for p in list(report.glob("*.html")) + list(report.glob("report.*")) if p.name not in keep] + \
                 [p for p in (report / "figures").iterdir() if p.is_file() and p.name not in keep_figs] + \
                 [p for p in (report / "mathjax").rglob("*") if p.is_file() and p not in carried]:
        stale.unlink()  # left by an earlier build (a renamed notebook or figure, another MathJax)
    _write_pdf(report, claims, title, pages, figures)  # from report/figures/, now without stale files
    print(f"report: {shown(report / 'index.html')}, claims: {shown(claims_path)}")
    return report / "index.html"


def _write_pdf(report: Path, claims: str, title: str, pages: list[dict], figures: Path) -> Path:
    """``report/report.pdf`` (:mod:`sfaloc.artefact.pdf`): the claims, every figure and the key
    tables, numbered, each caption naming its notebook and linking to the cell that made it in the
    HTML report beside it; the provenance line says which run."""
    from sfaloc.artefact.pdf import build_pdf
    from sfaloc.artefact.plotting import provenance_sentence
    from sfaloc.artefact.tables import provenance_record

    provenance = provenance_sentence(provenance_record(figures))
    notebooks = {p["stem"][:2]: p["title"] for p in pages}
    return build_pdf(report, claims, title, INTRO, provenance, dict(KEY_FIGURES), notebooks, cell_links(pages))


def check_report(folder: str | Path) -> list[str]:
    """Problems of the report in ``folder``: every local ``href``/``src`` of every page must name a
    file inside ``folder`` (and, for ``page.html#anchor``, an id of that page); no link may point
    to a notebook (``.ipynb``); no script, style sheet, image or frame may come from the internet
    (a link to a web page may); ``index.html`` must exist. Returns one line per problem."""
    from html.parser import HTMLParser
    from urllib.parse import unquote, urlsplit

    class Links(HTMLParser):
        def __init__(self):
            super().__init__(convert_charrefs=True)
            self.ids, self.refs = set(), []

        def handle_starttag(self, tag, attrs):
            for k, v in attrs:
                if k in ("id", "name") and v:
                    self.ids.add(v)
                elif k in ("href", "src") and v is not None:
                    self.refs.append((tag, k, v))

    folder = Path(folder).resolve()
    if not (folder / "index.html").is_file():
        return [f"{folder}: no index.html"]
    parsed = {}
    for page in sorted(folder.rglob("*.html")):
        p = Links()
        p.feed(page.read_text(encoding="utf-8"))
        parsed[page.resolve()] = p
    problems = []
    for page, p in parsed.items():
        name = page.relative_to(folder)
        for tag, attr, ref in p.refs:
            url = urlsplit(ref)
            remote = url.scheme in ("http", "https") or ref.startswith("//")
            if remote and tag in ("script", "link", "img", "iframe"):
                problems.append(f"{name}: <{tag} {attr}={ref!r}> loads from the internet (the report must work "
                                "without it)")
                continue
            if url.scheme or ref.startswith("//"):
                continue  # data: URIs, web links
            path = unquote(url.path)
            if path.endswith(".ipynb"):
                problems.append(f"{name}: <{tag} {attr}={ref!r}> points to a notebook, not its page")
                continue
            target = (page.parent / path).resolve() if path else page
            if not target.is_relative_to(folder):
                problems.append(f"{name}: <{tag} {attr}={ref!r}> points outside the report folder")
            elif not target.is_file():
                problems.append(f"{name}: <{tag} {attr}={ref!r}>: no such file")
            elif url.fragment and target.suffix == ".html":
                ids = parsed[target].ids if target in parsed else set()
                if url.fragment not in ids and unquote(url.fragment) not in ids:
                    problems.append(f"{name}: <{tag} {attr}={ref!r}>: no id {url.fragment!r} in {target.name}")
    return problems


def main(argv: list[str] | None = None) -> int:
    from sfaloc.process import ArgumentParser

    ap = ArgumentParser(prog="python -m sfaloc.artefact.report", description=__doc__.split("\n\n")[0])
    ap.add_argument("--profile", required=True, help="a profile: params/<profile>.yaml (quick, paper)")
    ap.add_argument("--build", type=Path, default=None,
                    help="folder of the executed notebooks; the report goes to its report/ (default build/<profile>/)")
    ap.add_argument("--figures", type=Path, default=None,
                    help="folder of the profile's figures and result files; claims.md is written there "
                         "(default: figures/ for paper, build/<profile>/figures/ otherwise)")
    ap.add_argument("--with-solutions", action="store_true",
                    help="show the exercises' solutions and their checks' verdicts (a teacher's copy of the report)")
    args = ap.parse_args(argv)
    try:
        index = build_report(args.profile, build=args.build, figures=args.figures, with_solutions=args.with_solutions)
    except ValueError as err:
        print(f"error: {atomic.one_line(err)}", file=sys.stderr)
        return 2
    except OSError as err:  # a write that failed after the checks (disk full, ...)
        print(f"error: {atomic.one_line(err)}; the report is incomplete, run again", file=sys.stderr)
        return 1
    problems = check_report(index.parent)
    for line in problems:
        print(f"report problem: {line}", file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
