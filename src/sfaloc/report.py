"""The report: executed notebooks as HTML with an index page, and the claims table.

    python -m sfaloc.report --profile paper

- ``build/<profile>/report/NN-name.html`` from every executed notebook in ``build/<profile>/``
  (nbconvert), and ``index.html`` linking them.
- ``claims.md`` in the profile's figures folder: for each claim of the paper (from
  ``../shared/paper/notes.md``), the measured evidence and a verdict, computed from the result
  files the notebooks write (``results-06-incremental.json``, ``results-07-timing.json``,
  ``results-08-dataset-seeds.json``).
  Nothing in it is typed by hand; a claim whose result file is missing is "not testable here".
"""
from __future__ import annotations

import argparse
import html
import sys
from pathlib import Path

import numpy as np

from . import atomic
from .paths import BUILD, ROOT, check_profile, figures_dir

CLAIMS = [
    ("C1", "Localization from a single image (SFA outputs of one view -> x, y)."),
    ("C2", "Changes in conditions between training and test degrade the learned representation."),
    ("C3", "Joining recordings by position correspondence makes the representation increasingly "
           "invariant: localization on an unseen condition improves as conditions are added."),
    ("C4", "The hierarchical SFA model trained on raw images performs well."),
    ("C5", "Fourier features + two-step SFA cut training and execution time enough for an ARM "
           "embedded system (the hierarchical model is too slow for it)."),
]


def is_clear(d) -> bool:
    """The project's rule for a difference bigger than its spread: paired differences ``d`` (one
    per repeat: condition order or world, at least 3) all of one sign, and their mean more than
    twice its standard error."""
    d = np.asarray(d, dtype=float)
    return bool(len(d) > 2 and (np.all(d < 0) or np.all(d > 0))
                and abs(d.mean()) > 2 * d.std(ddof=1) / np.sqrt(len(d)))


def paired_comparison(a: str, b: str, va, vb, n: int) -> dict:
    """Compare the mean errors ``va`` of ``a`` and ``vb`` of ``b`` (metres, paired by repeat).

    Returns the row notebooks 06 and 08 tabulate: means, mean and std of the differences a - b
    (negative: a better) and whether the difference is clear (:func:`is_clear`).
    """
    va, vb = np.asarray(va, dtype=float), np.asarray(vb, dtype=float)
    d = va - vb
    return {"a": a, "b": b, "n": n, "mean_a_m": float(va.mean()), "mean_b_m": float(vb.mean()),
            "diff_m": float(d.mean()), "spread_m": float(d.std()), "clear": "yes" if is_clear(d) else "no"}


def _mean(summary: dict, method: str, n) -> float | None:
    return summary.get("mean_error_m", {}).get(method, {}).get(str(n))


def _clear(summary: dict, a: str, b: str) -> dict | None:
    for c in summary.get("comparisons", []):
        if c["a"] == a and c["b"] == b:
            return c
    return None


def incremental_verdicts(summary: dict) -> list[str]:
    """Plain-language verdicts for C1-C4 from the incremental experiment's summary dict."""
    return [f"{cid}: {verdict} — {evidence}" for cid, verdict, evidence in _incremental_claims(summary)]


def _incremental_claims(s: dict) -> list[tuple[str, str, str]]:
    out = []
    ns = s.get("ns") or []
    if not ns:
        return [(c, "not testable here", "no incremental results") for c in ("C1", "C2", "C3", "C4")]
    chance, first, last = s["chance_m"], ns[0], ns[-1]
    fp_last, fp_first = _mean(s, "fourier-position", last), _mean(s, "fourier-position", first)
    hp_last = _mean(s, "hierarchical-position", last)
    best = min(v for v in (fp_last, hp_last) if v is not None) if (fp_last or hp_last) else None
    if best is None:
        out.append(("C1", "not testable here", "neither SFA model was run"))
    else:
        ok = best < 0.5 * chance
        out.append(("C1", "supported" if ok else "not supported",
                    f"best SFA model error on the unseen condition {best:.2f} m at n={last} vs chance {chance:.2f} m"))
    if fp_first is not None:
        deg = fp_first > 0.3 * chance
        out.append(("C2", "supported" if deg else "not supported",
                    f"Fourier model trained on one condition: {fp_first:.2f} m on another (chance {chance:.2f} m)"))
    else:
        out.append(("C2", "not testable here", "fourier-position not run"))
    if fp_last is not None and len(ns) > 1:
        cmp_n = _clear(s, f"fourier-position n={last}", f"fourier-position n={first}")
        cmp_c = _clear(s, "fourier-position", "fourier-concatenated")
        improves = cmp_n is not None and cmp_n["diff_m"] < 0 and cmp_n["clear"] == "yes"
        beats = cmp_c is None or (cmp_c["diff_m"] < 0 and cmp_c["clear"] == "yes")
        ev = f"Fourier model {fp_first:.2f} m at n={first} -> {fp_last:.2f} m at n={last}"
        if cmp_n is not None:
            ev += f" (paired difference {cmp_n['diff_m']:+.2f} m, spread {cmp_n['spread_m']:.2f}, clear: {cmp_n['clear']})"
        if cmp_c is not None:
            ev += (f"; position-reordered vs concatenated at n={last}: {cmp_c['mean_a_m']:.2f} vs "
                   f"{cmp_c['mean_b_m']:.2f} m (clear: {cmp_c['clear']})")
        verdict = "supported" if improves and beats else ("partly supported" if improves or beats else "not supported")
        out.append(("C3", verdict, ev))
    else:
        out.append(("C3", "not testable here", "needs at least two training-set sizes"))
    if hp_last is not None:
        ok = hp_last < 0.5 * chance
        out.append(("C4", "supported" if ok else "not supported",
                    f"hierarchical model on raw panoramas: {hp_last:.2f} m at n={last} (chance {chance:.2f} m)"))
    else:
        out.append(("C4", "not testable here", "hierarchical-position not run"))
    return out


def timing_claim(t: dict | None) -> tuple[str, str, str]:
    """Verdict for C5 from the timing notebook's results dict."""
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
    return ("C5", "supported" if ok else "not supported", ev)


def seeds_check(verdict: str, evidence: str, seeds: dict) -> tuple[str, str]:
    """C3 (verdict, evidence) extended by notebook 08: does reordering beat concatenation in
    every seeded world? If not, a "supported" becomes "partly supported"."""
    last = max(seeds.get("ns") or [0])
    c = next((c for c in seeds.get("comparisons", []) if c["n"] == last and c["a"] == "fourier-position"
              and c["b"] == "fourier-concatenated"), None)
    if c is None:
        return verdict, evidence
    evidence += (f"; in {c['worlds']} other seeded worlds (notebook 08, smaller datasets) reordered beat "
                 f"concatenated in {c['a_better_in']} at n={last}, by {-c['diff_m']:.2f} m on average "
                 f"({'beyond' if c['clear'] == 'yes' else 'within'} the spread over worlds)")
    if verdict == "supported" and c["a_better_in"] < c["worlds"]:
        verdict = "partly supported"
    return verdict, evidence


def claims_markdown(profile: str) -> str:
    """The claims table of ``profile`` as Markdown, from its result files."""
    out = figures_dir(profile)
    inc = atomic.read_json(out / "results-06-incremental.json")
    tim = atomic.read_json(out / "results-07-timing.json")
    verdicts = {c: (v, e) for c, v, e in (_incremental_claims(inc) if inc else
                                          [(c, "not testable here", "results-06-incremental.json missing")
                                           for c in ("C1", "C2", "C3", "C4")])}
    seeds = atomic.read_json(out / "results-08-dataset-seeds.json")
    if seeds and "C3" in verdicts:
        verdicts["C3"] = seeds_check(*verdicts["C3"], seeds)
    c5 = timing_claim(tim)
    verdicts[c5[0]] = (c5[1], c5[2])
    lines = [f"# The paper's claims and our evidence ({profile} profile)", "",
             "Generated by `python -m sfaloc.report` from the result files of notebooks 06, 07 and 08; "
             "thresholds: an SFA model 'localizes' when its mean error is below half the chance level.", "",
             "| claim | verdict | evidence |", "|---|---|---|"]
    for cid, text in CLAIMS:
        v, e = verdicts[cid]
        lines.append(f"| {cid}: {text} | **{v}** | {e} |")
    return "\n".join(lines) + "\n"


def build_report(profile: str) -> Path:
    """Render every executed notebook of ``profile`` to HTML, write the index and claims.md."""
    import nbformat
    from nbconvert import HTMLExporter

    check_profile(profile)
    src = BUILD / profile
    notebooks = sorted(src.glob("[0-9][0-9]-*.ipynb"))
    if not notebooks:
        raise ValueError(f"no executed notebooks in {src}; run `make {'reproduce' if profile == 'paper' else 'quick'}`")
    report = src / "report"
    exporter = HTMLExporter()
    items = []
    for nb_path in notebooks:
        nb = nbformat.read(nb_path, as_version=4)
        body, _ = exporter.from_notebook_node(nb)
        atomic.write_text(report / f"{nb_path.stem}.html", body)
        title = next((c.source.splitlines()[0].lstrip("# ") for c in nb.cells if c.cell_type == "markdown" and c.source), nb_path.stem)
        items.append((nb_path.stem, title))
    claims = claims_markdown(profile)
    claims_path = atomic.write_text(figures_dir(profile) / "claims.md", claims)
    rows = "\n".join(f'<li><a href="{html.escape(stem)}.html">{html.escape(title)}</a></li>' for stem, title in items)
    page = (f"<!doctype html><html><head><meta charset='utf-8'><title>sfaloc report ({profile})</title></head><body>"
            f"<h1>Robust outdoor self-localization with SFA — reproduction report ({profile} profile)</h1>"
            f"<p>Executed notebooks, in order:</p><ol>{rows}</ol>"
            f"<h2>Claims</h2><pre>{html.escape(claims)}</pre>"
            f"<p>Figures and tables: <code>{html.escape(str(figures_dir(profile).relative_to(ROOT)))}/</code></p>"
            "</body></html>\n")
    atomic.write_text(report / "index.html", page)
    print(f"report: {(report / 'index.html').relative_to(ROOT)}, claims: {claims_path.relative_to(ROOT)}")
    return report / "index.html"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m sfaloc.report", description=__doc__.split("\n\n")[0])
    ap.add_argument("--profile", required=True, help="quick or paper")
    args = ap.parse_args(argv)
    try:
        build_report(args.profile)
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
