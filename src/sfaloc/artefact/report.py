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
- ``claims.md`` in the profile's figures folder: for each claim of the paper (from
  ``docs/paper-notes.md``), the measured evidence and a verdict, computed from the result
  files the notebooks write (``results-06-incremental.json``, ``results-07-timing.json``,
  ``results-08-dataset-seeds.json``), then C1-C4 once more on the year outdoors from
  ``results-09-year.json`` (notebook 09, the same :class:`IncrementalSummary` as notebook 06's).
  Nothing in it is typed by hand; a claim whose result file is missing is "not testable here".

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

import numpy as np

from sfaloc import atomic
from sfaloc.paths import BUILD, check_profile, figures_dir, shown
from sfaloc.artefact.report_templates import FIGURES, INDEX, NOTEBOOK, NOTEBOOK_CSS, render_page
from sfaloc.localization.analysis import DEFAULT_MARGIN_M, better_side, describe, paired_comparison, t_interval, trend
from sfaloc.localization.summary import IncrementalSummary

CLAIMS = [
    ("C1", "Localization from a single image (SFA outputs of one view -> x, y)."),
    ("C2", "Changes in conditions between training and test degrade the learned representation."),
    ("C3", "Joining recordings by position correspondence makes the representation increasingly "
           "invariant: localization on an unseen condition improves as conditions are added."),
    ("C4", "The hierarchical SFA model trained on raw images performs well."),
    ("C5", "Fourier features + two-step SFA cut training and execution time enough for an ARM "
           "embedded system (the hierarchical model is too slow for it)."),
]


#: C1 and C4: an SFA model "localizes" when the upper end of its error's interval over the splits
#: lies below this fraction of the chance level (a quarter: within ~1.8 m of the place on the
#: paper's 15 x 15 m garden, where always answering the centre errs ~7 m); below chance but not
#: below this, the claim is only partly supported. Declared here, before any run, for every profile.
LOCALIZES_FRACTION = 0.25
#: C2's control: the Fourier model trained on one condition's even frames, tested on the odd
#: frames of an unseen condition (a) and of the training condition itself (b), paired by split
#: (notebook 06's rows of these names).
C2_CONTROL = ("fourier-position n=1, unseen condition (between poses)",
              "fourier-position n=1, same condition (between poses)")
#: The baselines the claims name: the strongest first (the map with its settings chosen on the
#: training conditions), then the raw map (one nearest view on raw Fourier magnitudes); a claim
#: quotes the first of them that was run.
BASELINES = ("nn-fourier-selected", "nn-fourier")


def incremental_verdicts(summary: IncrementalSummary) -> list[str]:
    """Plain-language verdicts for C1-C4 from the incremental experiment's summary."""
    return [f"{cid}: {verdict} — {evidence}" for cid, verdict, evidence in _incremental_claims(summary)]


def _interval(s: IncrementalSummary, method: str, n: int) -> tuple[float, float, float, int] | None:
    """``(mean, low, high, splits)`` of ``method``'s error at ``n`` over its splits, or None."""
    per = s.split_values(method, n)
    if not per:
        return None
    mean, low, high = t_interval(list(per.values()))
    return mean, low, high, len(per)


def _fmt(iv) -> str:
    mean, low, high, k = iv
    ci = "no interval" if np.isnan(low) else f"95 % CI {low:.2f} to {high:.2f}"
    return f"{mean:.2f} m ({ci}, {k} splits)"


def _localizes(iv, chance: float) -> str:
    """"yes" (interval below :data:`LOCALIZES_FRACTION` x chance), "partly" (below chance) or "no"."""
    if iv is None or np.isnan(iv[2]):
        return "no"
    return "yes" if iv[2] < LOCALIZES_FRACTION * chance else "partly" if iv[2] < chance else "no"


def _baseline(s: IncrementalSummary, n: int) -> str | None:
    """The strongest of :data:`BASELINES` run at ``n``, or None."""
    return next((b for b in BASELINES if s.split_values(b, n)), None)


def _baseline_text(s: IncrementalSummary, method: str, n: int) -> str:
    """``"; against the strongest map (nn-fourier-selected, ...): difference ..."`` on the splits
    both ran, or ``""``."""
    base = _baseline(s, n)
    a, b = s.split_values(method, n), s.split_values(base, n) if base else {}
    reps = sorted(set(a) & set(b))
    if not reps:
        return ""
    margin = next((c["margin_m"] for c in s.comparisons if "margin_m" in c), DEFAULT_MARGIN_M)  # the profile's
    row = paired_comparison(method, base, [a[r] for r in reps], [b[r] for r in reps], n, margin_m=margin)
    which = "the strongest map" if base == BASELINES[0] else "the raw map"
    return f"; against {which} ({base}, {row['mean_b_m']:.2f} m): {describe(row)}"


_VERDICT = {"yes": "supported", "partly": "partly supported", "no": "not supported"}


def _incremental_claims(s: IncrementalSummary) -> list[tuple[str, str, str]]:
    """C1-C4 from a summary, each by its rule (the claims file states them, :data:`RULES`)."""
    out = []
    ns = s.ns
    if not ns:
        return [(c, "not testable here", "no incremental results") for c in ("C1", "C2", "C3", "C4")]
    chance, first, last = s.chance_m, ns[0], ns[-1]
    # C1: the paper's SFA models (linear readout) at the largest n, against chance; the map named.
    ivs = {m: _interval(s, m, last) for m in ("fourier-position", "hierarchical-position")}
    ivs = {m: iv for m, iv in ivs.items() if iv is not None}
    if not ivs:
        out.append(("C1", "not testable here", "neither SFA model was run on every split"))
    else:
        m = min(ivs, key=lambda k: ivs[k][2] if not np.isnan(ivs[k][2]) else np.inf)
        ev = (f"{m} on the unseen condition at n={last}: {_fmt(ivs[m])}; chance {chance:.2f} m, "
              f"'localizes' below {LOCALIZES_FRACTION * chance:.2f} m") + _baseline_text(s, m, last)
        out.append(("C1", _VERDICT[_localizes(ivs[m], chance)], ev))
    # C2: the unseen condition against held-out poses of the training condition itself.
    ctl = s.comparison(*C2_CONTROL)
    if ctl is None:
        iv = _interval(s, "fourier-position", first)
        ev = "no same-condition control in the results"
        if iv is not None:
            ev += f" (Fourier model trained on one condition: {_fmt(iv)} on another; chance {chance:.2f} m)"
        out.append(("C2", "not testable here", ev))
    else:
        side = better_side(ctl)
        ev = (f"Fourier model trained on one condition, tested between its poses: {ctl['mean_a_m']:.2f} m on an "
              f"unseen condition vs {ctl['mean_b_m']:.2f} m on the training condition ({describe(ctl)})")
        out.append(("C2", "supported" if side == "b" else "not supported", ev))
    # C3: reordered better than concatenated at the largest n, and the error falls with n over the splits.
    if len(ns) > 1 and s.split_values("fourier-position", last):
        tr = trend({n: s.split_values("fourier-position", n) for n in ns
                    if s.split_values("fourier-position", n)})
        falls = tr is not None and not np.isnan(tr["ci_high_m"]) and tr["ci_high_m"] < 0
        cmp_c = s.comparison("fourier-position", "fourier-concatenated")
        beats = cmp_c is not None and better_side(cmp_c) == "a"
        ev = "Fourier model: "
        if tr is not None:
            ci = "no interval" if np.isnan(tr["ci_low_m"]) else f"95 % CI {tr['ci_low_m']:+.3f} to {tr['ci_high_m']:+.3f}"
            ev += (f"error slope {tr['slope_m']:+.3f} m per added condition over n={tr['ns'][0]}..{tr['ns'][-1]} "
                   f"({ci}, {tr['splits']} splits)")
        if cmp_c is not None:
            ev += (f"; position-reordered vs concatenated at n={last}: {cmp_c['mean_a_m']:.2f} vs "
                   f"{cmp_c['mean_b_m']:.2f} m ({describe(cmp_c)})")
        else:
            ev += "; no concatenated control in the results"
        verdict = "supported" if falls and beats else ("partly supported" if falls or beats else "not supported")
        out.append(("C3", verdict, ev))
    else:
        out.append(("C3", "not testable here", "needs at least two training-set sizes"))
    # C4: the hierarchical model at its largest n; "supported" with the paper's linear readout,
    # "partly" when only one of ours localizes; the map's ratio on the same splits.
    hn = max((n for n in ns if s.split_values("hierarchical-position", n)), default=None)
    if hn is not None:
        hp = _interval(s, "hierarchical-position", hn)
        ev = (f"hierarchical model on raw panoramas at n={hn}"
              f"{'' if hn == last else ' (the largest n it was run at)'}, the paper's linear readout: {_fmt(hp)}")
        ours = {m.partition("+")[2]: _interval(s, m, hn) for m in s.per_split_m
                if m.startswith("hierarchical-position+") and s.split_values(m, hn)}
        best_ro = min(ours, key=lambda k: ours[k][0]) if ours else None
        if best_ro is not None:
            ev += f"; with our {best_ro} readout {_fmt(ours[best_ro])}"
            base = _baseline(s, hn)
            a, b = s.split_values(f"hierarchical-position+{best_ro}", hn), s.split_values(base, hn) if base else {}
            reps = sorted(set(a) & set(b))
            if reps and np.mean([b[r] for r in reps]) > 0:
                ratio = np.mean([a[r] for r in reps]) / np.mean([b[r] for r in reps])
                ev += f" ({ratio:.1f}x the error of {base} on the same {len(reps)} splits)"
        if _localizes(hp, chance) == "yes":
            verdict = "supported"
        elif best_ro is not None and _localizes(ours[best_ro], chance) == "yes":
            verdict = "partly supported"
            ev += ": only with a readout beyond the paper"
        elif _localizes(hp, chance) == "partly":
            verdict = "partly supported"
            ev += ": better than chance, not to within a quarter of it"
        else:
            verdict = "not supported"
        out.append(("C4", verdict, ev))
    else:
        out.append(("C4", "not testable here", "hierarchical-position not run"))
    return out


#: C5's verdict when both ratios hold: what was measured is x86, not the paper's ARM board.
C5_X86 = "supported on x86 only (no ARM board measured)"


def timing_claim(t: dict | None) -> tuple[str, str, str]:
    """Verdict for C5 from the timing notebook's results dict: both hierarchical / Fourier ratios
    (training, execution per frame) above 10, measured on this x86 machine (:data:`C5_X86`)."""
    if not t:
        return ("C5", "not testable here", "no timing results")
    ratio_exec = t.get("exec_ratio")
    ratio_train = t.get("train_ratio")
    per_frame = t.get("fourier_per_frame_ms")
    ok = ratio_exec is not None and ratio_exec > 10 and ratio_train is not None and ratio_train > 10
    ev = (f"hierarchical / Fourier: training x{ratio_train:.0f}, execution per frame x{ratio_exec:.0f}; "
          f"Fourier localization {per_frame:.3f} ms per frame on this x86 machine "
          "(no ARM board here: the ratio, not the absolute time, is what carries over)")
    agree = t.get("fourier_agreement")
    if agree:
        ev += (f"; its robot path's positions lie within {agree['median_diff_m']:.2f} m (median) of the "
               f"experiment's, mean error {agree['mean_error_robot_m']:.2f} m vs "
               f"{agree['mean_error_experiment_m']:.2f} m")
    return ("C5", C5_X86 if ok else "not supported", ev)


def seeds_check(verdict: str, evidence: str, seeds: dict) -> tuple[str, str]:
    """C3 (verdict, evidence) extended by notebook 08: does reordering beat concatenation over the
    seeded worlds (paired by world, :func:`sfaloc.localization.analysis.paired_comparison`)? If
    not, a "supported" becomes "partly supported"."""
    last = max(seeds.get("ns") or [0])
    c = next((c for c in seeds.get("comparisons", []) if c["n"] == last and c["a"] == "fourier-position"
              and c["b"] == "fourier-concatenated"), None)
    if c is None:
        return verdict, evidence
    evidence += (f"; in {c['worlds']} other seeded worlds (notebook 08, smaller datasets) reordered beat "
                 f"concatenated in {c['a_better_in']} at n={last}, reordered - concatenated {describe(c)} (worlds)")
    if verdict == "supported" and better_side(c) != "a":
        verdict = "partly supported"
    return verdict, evidence


#: The rules of the verdicts, printed above the claims table.
RULES = (f"Rules, fixed before any run: intervals are 95 % Student-t intervals over distinct splits "
         f"(sfaloc.localization.analysis). C1 and C4: an SFA model localizes when its error's interval lies "
         f"below {LOCALIZES_FRACTION:g} x chance (below chance only: partly). C2: the unseen condition against "
         f"held-out poses of the training condition. C3: reordered better than concatenated at the largest n "
         f"and an error slope over n whose interval is below zero (one of the two: partly). C5: both time ratios "
         f"above 10, on x86. Every comparison names its baseline ({BASELINES[0]}: the nearest-neighbour map with "
         f"its settings chosen on the training conditions, the strongest; {BASELINES[1]}: the raw map).")


#: How a damaged result file is remade.
_RERUN = ("run notebook {nb} again (delete build/{profile}/{nb}.ipynb so that make reruns it, "
          "or run it with python -m sfaloc.artefact.runbook)")


def read_results(path: Path, profile: str = "<profile>") -> dict | None:
    """The result file ``path`` a notebook writes (``results-NN-name.json``): ``None`` if it is
    missing (its claims are "not testable here"); ValueError naming it, and how to remake it
    with ``profile``, if it is damaged (unreadable, truncated, not JSON, not a JSON object)."""
    nb = path.stem.removeprefix("results-")
    rerun = _RERUN.format(nb=nb, profile=profile)
    if not path.exists():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as err:
        raise ValueError(f"{shown(path)} is damaged (not valid JSON: {err.msg}, line {err.lineno} column "
                         f"{err.colno}); {rerun}") from None
    except (OSError, UnicodeDecodeError) as err:
        raise ValueError(f"{shown(path)} cannot be read ({atomic.one_line(err)}); {rerun}") from None
    if not isinstance(data, dict):
        raise ValueError(f"{shown(path)} holds a JSON {type(data).__name__}, not the results object notebook {nb} "
                         f"writes; {rerun}")
    return data


#: The heading of the claims file's second table: C1-C4 on the year outdoors (notebook 09). A third-level
#: heading, so that it nests under the section the file's table is shown in (the README's "## Results",
#: the report index's "The paper's claims" section).
YEAR_HEADING = "### The same claims on the year outdoors (notebook 09)"


def _year_intro(year: IncrementalSummary | None) -> str:
    """The sentence under :data:`YEAR_HEADING`: what notebook 09 measured (from its summary)."""
    text = "The stand-in for the paper's year of outdoor recordings"
    if year is None:
        return text + ": train on n consecutive visits in date order, test on the next visit. Not run for this profile yet."
    if year.dataset:
        text += f" (dataset `{year.dataset}`)"
    text += ": train on n consecutive visits in date order"
    if year.ns:
        text += f" (n = {year.ns[0]}" + (f" to {year.ns[-1]})" if len(year.ns) > 1 else ")")
    text += ", test on the next visit"
    if year.n_repeats:
        text += (f"; means over {year.n_repeats} starting date{'s' if year.n_repeats != 1 else ''} "
                 "(cyclic rotations of the visit order)")
    return text + ". A condition in the claims is a visit here; the rules are the same."


#: The notebooks whose result files the claims read.
CLAIM_NOTEBOOKS = ("06-incremental", "07-timing", "08-dataset-seeds", "09-year")


def claims_markdown(profile: str, figures: str | Path | None = None) -> str:
    """The claims table of ``profile`` as Markdown, from the result files in ``figures`` (by
    default the profile's figures folder), followed by C1-C4 on the year outdoors (notebook 09,
    under :data:`YEAR_HEADING`). A missing result file makes its claims "not testable here"; a
    damaged one, or one without the fields the verdicts read, raises ValueError naming it."""
    out = Path(figures) if figures is not None else figures_dir(profile)
    files = {name: out / f"results-{name}.json" for name in CLAIM_NOTEBOOKS}
    inc, tim, seeds, year = (read_results(path, profile) for path in files.values())

    def summary_of(name: str, data: dict | None) -> IncrementalSummary | None:
        if data is None:
            return None
        try:
            return IncrementalSummary.from_dict(data)
        except (TypeError, ValueError) as err:
            raise ValueError(f"{shown(files[name])} {err}: not what notebook {name} writes; "
                             f"{_RERUN.format(nb=name, profile=profile)}") from None

    inc, year = summary_of("06-incremental", inc), summary_of("09-year", year)
    for name, res in (("08-dataset-seeds", seeds),):
        if res and not isinstance(res.get("comparisons", []), list):
            raise ValueError(f"{shown(files[name])}: its comparisons are not a list; "
                             f"{_RERUN.format(nb=name, profile=profile)}")
        if res and any(not isinstance(c, dict) or "better" not in c for c in res.get("comparisons", [])):
            raise ValueError(f"{shown(files[name])} was written by an older version of notebook {name} "
                             "(its comparisons have no 'better' column); run the notebook again (make reruns it)")

    def verdict_of(name: str, compute):
        try:
            return compute()
        except (KeyError, TypeError, AttributeError, IndexError, ValueError) as err:
            what = f"has no {err.args[0]!r}" if isinstance(err, KeyError) else f"has an unexpected form ({err})"
            raise ValueError(f"{shown(files[name])} {what}: not what notebook {name} writes; "
                             f"{_RERUN.format(nb=name, profile=profile)}") from None

    verdicts = {c: (v, e) for c, v, e in (verdict_of("06-incremental", lambda: _incremental_claims(inc)) if inc else
                                          [(c, "not testable here", "results-06-incremental.json missing")
                                           for c in ("C1", "C2", "C3", "C4")])}
    if seeds and "C3" in verdicts:
        verdicts["C3"] = verdict_of("08-dataset-seeds", lambda: seeds_check(*verdicts["C3"], seeds))
    c5 = verdict_of("07-timing", lambda: timing_claim(tim))
    verdicts[c5[0]] = (c5[1], c5[2])
    year_verdicts = {c: (v, e) for c, v, e in (verdict_of("09-year", lambda: _incremental_claims(year)) if year else
                                               [(c, "not testable here", "results-09-year.json missing (run notebook 09)")
                                                for c in ("C1", "C2", "C3", "C4")])}
    header = ["| claim | verdict | evidence |", "|---|---|---|"]
    lines = [f"# The paper's claims and our evidence ({profile} profile)", "",
             "Generated by `python -m sfaloc.artefact.report` from the result files of notebooks 06, 07, 08 and 09. "
             + RULES, ""] + header
    lines += [f"| {cid}: {text} | **{verdicts[cid][0]}** | {verdicts[cid][1]} |" for cid, text in CLAIMS]
    lines += ["", YEAR_HEADING, "", _year_intro(year), ""] + header
    lines += [f"| {cid}: {text} | **{year_verdicts[cid][0]}** | {year_verdicts[cid][1]} |"
              for cid, text in CLAIMS if cid in year_verdicts]
    return "\n".join(lines) + "\n"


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
    and ``html`` (written by :func:`build_report`). ValueError names a notebook nbconvert cannot render."""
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
        pages.append({"stem": path.stem, "href": f"{path.stem}.html", "title": titles[i], "sections": _sections(body),
                      "html": body})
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


def _figure_files(figures: Path, report: Path, pages: list[dict]) -> dict:
    """Copy the figures folder's figures, tables and result files into ``report/figures/``;
    returns what the figures page lists (``figs``, ``tables``, ``files``)."""
    by_number = {p["stem"][:2]: p for p in pages}

    def notebook(name: str):
        m = re.match(r"(?:fig|table|results|provenance)-(\d\d)", name)
        return by_number.get(m.group(1)) if m else None

    out = report / "figures"
    figs, tables, files = [], [], []
    for png in sorted(figures.glob("*.png")):
        pdf = png.with_suffix(".pdf")
        atomic.copy_file(png, out / png.name)
        if pdf.exists():
            atomic.copy_file(pdf, out / pdf.name)
        figs.append({"name": png.stem, "id": png.stem, "src": f"figures/{png.name}",
                     "pdf": f"figures/{pdf.name}" if pdf.exists() else None, "notebook": notebook(png.stem)})
    for md in sorted(figures.glob("*.md")):
        if md.name in ("README.md", "claims.md"):
            continue
        csv = md.with_suffix(".csv")
        atomic.copy_file(md, out / md.name)
        if csv.exists():
            atomic.copy_file(csv, out / csv.name)
        text = md.read_text(encoding="utf-8")
        rows = max(0, sum(line.startswith("|") for line in text.splitlines()) - 2)
        tables.append({"name": md.stem, "id": md.stem, "src": f"figures/{md.name}", "html": _md_to_html(text), "rows": rows,
                       "csv": f"figures/{csv.name}" if csv.exists() else None, "notebook": notebook(md.stem)})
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
         "the notebooks below, executed in order on a simulated Blender dataset; the claims table is "
         "generated from their result files, not typed.")


def build_report(profile: str, build: Path | None = None, figures: Path | None = None) -> Path:
    """Write ``<build>/report/``: every executed notebook of ``build`` as an HTML page, ``index.html``
    (contents, claims table, key figures) and ``figures.html`` (every figure and table of
    ``figures``, copied into ``report/figures/``), and ``claims.md`` in ``figures``.

    ``build`` defaults to ``build/<profile>/``, ``figures`` to the profile's figures folder. Every
    input is read and checked first: ValueError, naming the culprit, for a missing build or
    figures folder, a damaged executed notebook or result file, or a folder that cannot be
    written, and then nothing is written. Every file is written atomically and is the same
    bytes for the same inputs. Returns the index path.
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
    report = atomic.check_target(build / "report", "the report folder", folder=True,
                                 remedy="give another --build")
    nbs = [read_notebook(path, remedy=f"delete it and run `{make}` to execute it again") for path in notebooks]
    figures = figures if figures is not None else figures_dir(profile)
    atomic.check_target(figures / "claims.md", "the figures folder's claims.md")
    for nb in CLAIM_NOTEBOOKS:  # a notebook that ran but left no results would make its claims silently untested
        if (build / f"{nb}.ipynb").is_file() and not (figures / f"results-{nb}.json").is_file():
            raise ValueError(f"notebook {nb} ran ({shown(build / (nb + '.ipynb'))}) but its results file "
                             f"{shown(figures / ('results-' + nb + '.json'))} is missing; "
                             + _RERUN.format(nb=nb, profile=profile))
    claims = claims_markdown(profile, figures)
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
    tables, numbered, each caption naming its notebook; the provenance line says which run."""
    from sfaloc.artefact.pdf import build_pdf
    from sfaloc.artefact.plotting import provenance_record, provenance_sentence

    provenance = provenance_sentence(provenance_record(figures))
    notebooks = {p["stem"][:2]: p["title"] for p in pages}
    return build_pdf(report, claims, title, INTRO, provenance, dict(KEY_FIGURES), notebooks)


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
    args = ap.parse_args(argv)
    try:
        index = build_report(args.profile, build=args.build, figures=args.figures)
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
