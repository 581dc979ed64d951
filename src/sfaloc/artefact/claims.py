"""The paper's claims and our verdicts on them, computed from the result files the notebooks write.

:func:`claims_markdown` is the claims table (``claims.md`` in the profile's figures folder, shown
on the report's index and in the README): for each claim of the paper (``docs/paper-notes.md``),
the measured evidence and a verdict from ``results-06-incremental.json``, ``results-07-timing.json``
and ``results-08-dataset-seeds.json``, then C1-C4 once more on the year outdoors from
``results-09-year.json`` (notebook 09, the same :class:`IncrementalSummary` as notebook 06's). The
rules of the verdicts (:data:`RULES`) are fixed here, before any run. Nothing in the table is typed
by hand; a claim whose result file is missing is "not testable here", a damaged file raises
ValueError naming it and how to remake it.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from sfaloc import atomic
from sfaloc.paths import figures_dir, shown
from sfaloc.localization.methods import METHODS, find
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
#: The baselines the claims name: the maps whose settings are chosen on the training conditions
#: (on Fourier magnitudes, and on gradient histograms), each quoted where it was run; neither is
#: called the strongest before the run (the tables show which errs less). The raw map (one
#: nearest view on raw Fourier magnitudes) only where neither selected map was run.
_DESCRIPTORS = {"fourier": "Fourier", "hog": "gradient-histogram"}
SELECTED_MAPS = {m.name: f"the selected {_DESCRIPTORS[m.inputs]} map" for m in METHODS.values() if m.is_map and m.selects}
RAW_MAP = "nn-fourier"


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


def _readouts_of(s: IncrementalSummary, base: str) -> list[tuple[str, str]]:
    """``(row name, readout)`` of every row of ``s`` that is ``base`` with another readout than the
    paper's (:func:`sfaloc.localization.methods.find`; a control's label is no method)."""
    return [(name, m.readout) for name, m in ((n, find(n)) for n in s.per_split_m)
            if m is not None and m.base == base and m.readout != "linear"]


def _baselines(s: IncrementalSummary, n: int) -> list[str]:
    """The baselines a claim at ``n`` is measured against: every selected map run there
    (:data:`SELECTED_MAPS`), else the raw map if it was."""
    run = [b for b in SELECTED_MAPS if s.split_values(b, n)]
    return run or [b for b in (RAW_MAP,) if s.split_values(b, n)]


def _baseline_text(s: IncrementalSummary, method: str, n: int) -> str:
    """``"; against the selected Fourier map (nn-fourier-selected, ... m): difference ..."``, one
    such part per baseline of :func:`_baselines`, each on the splits both ran; ``""`` if none."""
    margin = next((c["margin_m"] for c in s.comparisons if "margin_m" in c), DEFAULT_MARGIN_M)  # the profile's
    out = ""
    a = s.split_values(method, n)
    for base in _baselines(s, n):
        b = s.split_values(base, n)
        reps = sorted(set(a) & set(b))
        if not reps:
            continue
        row = paired_comparison(method, base, [a[r] for r in reps], [b[r] for r in reps], n, margin_m=margin)
        which = SELECTED_MAPS.get(base, "the raw map")
        out += f"; against {which} ({base}, {row['mean_b_m']:.2f} m): {describe(row)}"
    return out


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
        ours = {ro: _interval(s, m, hn) for m, ro in _readouts_of(s, "hierarchical-position")
                if s.split_values(m, hn)}
        best_ro = min(ours, key=lambda k: ours[k][0]) if ours else None
        if best_ro is not None:
            ev += f"; with our {best_ro} readout {_fmt(ours[best_ro])}"
            a = s.split_values(f"hierarchical-position+{best_ro}", hn)
            ratios = []
            for base in _baselines(s, hn):
                b = s.split_values(base, hn)
                reps = sorted(set(a) & set(b))
                if reps and np.mean([b[r] for r in reps]) > 0:
                    ratio = np.mean([a[r] for r in reps]) / np.mean([b[r] for r in reps])
                    ratios.append(f"{ratio:.1f}x the error of {base} on the same {len(reps)} splits")
            if ratios:
                ev += f" ({'; '.join(ratios)})"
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
    # "N times", not "xN": "x86" would read as the processor
    ev = (f"the hierarchical model takes {ratio_train:.0f} times the Fourier model's training time and "
          f"{ratio_exec:.0f} times its execution time per frame; "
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
         f"above 10, on x86. Every comparison names its baselines (the nearest-neighbour maps with their settings "
         f"chosen on the training conditions: {' and '.join(SELECTED_MAPS)}; {RAW_MAP}, the raw map, only where "
         f"neither was run).")


#: How a damaged result file is remade.
RERUN = ("run notebook {nb} again (delete build/{profile}/{nb}.ipynb so that make reruns it, "
          "or run it with python -m sfaloc.artefact.runbook)")


def read_results(path: Path, profile: str = "<profile>") -> dict | None:
    """The result file ``path`` a notebook writes (``results-NN-name.json``): ``None`` if it is
    missing (its claims are "not testable here"); ValueError naming it, and how to remake it
    with ``profile``, if it is damaged (unreadable, truncated, not JSON, not a JSON object)."""
    nb = path.stem.removeprefix("results-")
    rerun = RERUN.format(nb=nb, profile=profile)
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
                             f"{RERUN.format(nb=name, profile=profile)}") from None

    inc, year = summary_of("06-incremental", inc), summary_of("09-year", year)
    for name, res in (("08-dataset-seeds", seeds),):
        if res and not isinstance(res.get("comparisons", []), list):
            raise ValueError(f"{shown(files[name])}: its comparisons are not a list; "
                             f"{RERUN.format(nb=name, profile=profile)}")
        if res and any(not isinstance(c, dict) or "better" not in c for c in res.get("comparisons", [])):
            raise ValueError(f"{shown(files[name])} was written by an older version of notebook {name} "
                             "(its comparisons have no 'better' column); run the notebook again (make reruns it)")

    def verdict_of(name: str, compute):
        try:
            return compute()
        except (KeyError, TypeError, AttributeError, IndexError, ValueError) as err:
            what = f"has no {err.args[0]!r}" if isinstance(err, KeyError) else f"has an unexpected form ({err})"
            raise ValueError(f"{shown(files[name])} {what}: not what notebook {name} writes; "
                             f"{RERUN.format(nb=name, profile=profile)}") from None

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
