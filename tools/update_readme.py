"""Fill the README's headline, ``docs/results.md`` and ``docs/performance.md`` from generated files.

    .venv/bin/python tools/update_readme.py        (make readme, after make reproduce and make bench)

Three documents, each between its markers, so that the prose around them stays as written:

- the README (``<!-- results:start -->`` ... ``<!-- results:end -->``): the headline figure and
  the claims tables (``figures/claims.md``), and where the rest is;
- ``docs/results.md`` (the same markers): every generated table (error per n, comparisons,
  timing ratios, claims, the year's tables, notebooks 10 and 11's) with its key figures, which
  are copied to ``docs/`` so that both documents show them in a fresh clone;
- ``docs/performance.md`` (``<!-- perf:start -->`` ... ``<!-- perf:end -->``): the performance
  table, from the benchmarks' JSON (``build/bench/``) and notebook 07's ``results-07-timing.json``.

Nothing in any of these blocks is typed.

Every input is read and checked before anything is written: a missing or damaged file (not
UTF-8, not JSON, without the fields the tables need) or a README without the markers stops it
with one line ``error: ...`` naming the file, exit 2, and neither README.md nor docs/ changes.
``--figures``, ``--bench``, ``--readme`` and ``--docs`` point it at other folders (the tests do);
``docs/results.md`` and ``docs/performance.md`` are the ``--docs`` folder's.
"""
import json
import statistics
import sys
from pathlib import Path

from sfaloc import atomic
from sfaloc.process import ArgumentParser
from sfaloc.paths import shown
from sfaloc.profiles import dataset_fields

ROOT = Path(__file__).resolve().parents[1]
FIG = ROOT / "figures"
DOCS = ROOT / "docs"
START, END = "<!-- results:start -->", "<!-- results:end -->"
TABLES = [
    ("table-06-error-per-n.md", "Mean localization error on the unseen condition (m), by number of training conditions n, over one split per condition; ci95_m: half-width of its 95 % interval"),
    ("table-06-comparisons.md", "Paired differences at the largest n over the splits (leave-one-condition-out; diff_m = a - b, negative: a better; ci_low_m, ci_high_m: its 95 % t interval; better: the method whose interval lies on its side of zero, 'equivalent within +-m m' when the interval lies inside the profile's margin, else not distinguishable)"),
    ("table-07-timing-ratios.md", "Computation time, hierarchical vs Fourier model"),
    ("table-08-error-over-seeds.md", "The same experiment in other seeded worlds (notebook 08; smaller datasets, see there): mean, min and max over the worlds (m)"),
    ("table-08-differences-largest-n.md", "Differences between methods at the largest n across the seeded worlds (paired by world; diff_m = a - b, negative: a better; ci_low_m, ci_high_m: its 95 % t interval; better: the method whose interval lies on its side of zero, 'equivalent within +-m m' when the interval lies inside the profile's margin, else not distinguishable)"),
]
# The year outdoors (notebook 09), after the lighting experiment's tables and claims.
YEAR_TABLES = [
    ("table-09-error-summary.md", "The year outdoors: mean error on the next visit (m) after n visits in date order, at five points of the year, mean over the starting dates"),
    ("table-09-comparisons.md", "The year: paired differences over the starting dates (diff_m = a - b, negative: a better; ci_low_m, ci_high_m: its 95 % t interval; better: as in notebook 06)"),
    ("table-09-error-by-season.md", "The year: mean error (m) by season of the test visit, over every run trained on at least half the visits"),
    ("table-09-error-by-weather.md", "The year: mean error (m) by sky and weather of the test visit, over every run trained on at least half the visits"),
]
# Beyond the paper (notebooks 10 and 11): the readout question, its cost, and the harder tests.
BEYOND_TABLES = [
    ("table-10-readouts.md", "Ours, beyond the paper (notebook 10): every model with every readout on the paper profile's unseen lighting at the largest n; in_sample_mean_m: the error on the model's own training images; stores_training: the readout keeps every training output (its size grows with the training set); mean over the splits (hierarchical: the first five)"),
    ("table-10-targets.md", "Ours: the fixed-size SFA localizers against the nearest-neighbour map, paired over the splits (95 % interval; better: as in notebook 06)"),
    ("table-10-cost-summary.md", "Ours: memory and time per frame (features -> position, one frame at a time) with the fewest and the most training recordings, measured in one run; the error is that of the natural order's run"),
    ("table-11-error-by-test-set.md", "Ours (notebook 11): mean error (m) on harder test sets, rendered under the unseen lighting: between and beside the route, turned round, and with one kind of change the training lightings did not contain; the paper's model is the row without a +readout"),
]
# (the year's strip of one place on every visit, fig-09-one-place-over-the-year, is 2 MB: in the
# report's key figures, not in git)
FIGURES = ["fig-06-error-vs-conditions.png", "fig-06-predicted-vs-true.png", "fig-01-dataset-overview.png",
           "fig-09-error-in-date-order.png", "fig-10-readout-answers.png", "fig-10-cost-vs-map-size.png",
           "fig-11-error-by-test-set.png", "fig-06-comparisons.png"]


BENCH = ROOT / "build" / "bench"
PERF_START, PERF_END = "<!-- perf:start -->", "<!-- perf:end -->"


def _met(ok: bool, goal: str) -> str:
    return f"{goal}: {'met' if ok else '**not met**'}"


FIDELITY_TOLERANCE = 0.005


FOG_GOAL = 1.5  # a fog frame costs at most this many clear frames (issue 29)


def _no_worse(a: dict, b: dict) -> dict[str, bool]:
    """Is each fidelity measure of render ``a`` no worse than ``b``'s (within ``FIDELITY_TOLERANCE``)?
    The MAD to the reference and the spread of a local change (where both have it) not higher,
    the heading/place ratio not lower."""
    tol = FIDELITY_TOLERANCE
    out = {"MAD": a["mad_to_reference"] <= b["mad_to_reference"] * (1 + tol),
           "heading/place ratio": a["ratio"] >= b["ratio"] * (1 - tol)}
    if "spread" in a and "spread" in b:
        out["spread"] = a["spread"] <= b["spread"] * (1 + tol)
    return out


def _today(render: dict) -> dict | None:
    """bench_render's row of today's frame (None: a JSON without candidates)."""
    return next((t for t in render.get("candidates") or [] if t["candidate"].startswith("today")), None)


def _previous_kept(render: dict | None) -> dict[str, bool] | None:
    """Today's frame's fidelity measures against the renderer before today's, measure by measure
    (:func:`_no_worse`); None where the render JSON has no such row."""
    trials = (render or {}).get("candidates") or []
    today, previous = _today(render or {}), next((t for t in trials if t.get("previous")), None)
    return None if today is None or previous is None else _no_worse(today, previous)


def frame_rows(render: dict) -> list[str]:
    """Rows of bench_render's breakdown of a paper frame, its candidates for a faster one (none
    when the JSON has no breakdown: ``--no-candidates``), the previous renderer measured the same
    way, and the frame's time by weather. A candidate keeps the fidelity when no measure is
    worse than today's frame's by more than ``FIDELITY_TOLERANCE`` (0.5 %: a candidate that
    changes no pixel, such as adaptive sampling at 4 spp, measures the same up to rounding): the
    MAD to the reference and the spread of a local change (where the JSON has it) not higher,
    the heading/place ratio not lower. The previous renderer's row says which measures today's
    frame keeps against it."""
    split, trials = render.get("breakdown"), render.get("candidates") or []
    if not split:
        return []
    single, block = split["frame_one_call_each_s"], split["frame_block_s"]
    speed = single / block
    rows = [f"| paper frame: one render call per view (the dataset until 2026-12) vs a block of views in one call "
            f"(now; the same pixels) | {single:.2f} vs {block:.2f} s/frame (x{speed:.2f}); of a block's frame: scene "
            f"sync + set-up {split['setup_s']:.3f} s, path tracing {split['path_tracing_s']:.3f} s, denoising "
            f"{split['denoising_s']:.3f} s, PNG round trip {split['png_round_trip_s']:.4f} s | — |"]
    today = _today(render)
    tol = FIDELITY_TOLERANCE
    for t in trials:
        if t is today:
            continue
        spread = (f", spread of a local change {t['spread']:.3f} ({today['spread']:.3f})"
                  if "spread" in t and "spread" in today else "")
        measures = (f"MAD to the 64-spp reference {t['mad_to_reference']:.3f} (today {today['mad_to_reference']:.3f}), "
                    f"heading/place ratio {t['ratio']:.2f} ({today['ratio']:.2f}){spread}")
        if t.get("previous"):  # bench_render's row of the renderer before today's
            kept = _previous_kept(render)  # the judgement the dataset step's row reads too
            verdict = ", ".join(f"{k} {'kept' if ok else '**worse**'}" for k, ok in kept.items())
            rows.append(f"| today's frame against {t['candidate']} | today x{1 / t['speed_vs_today']:.2f} faster; "
                        f"{measures} | today's fidelity within {100 * tol:.1f} %: {verdict} |")
            continue
        kept = all(_no_worse(t, today).values())
        rows.append(f"| candidate for a faster frame: {t['candidate']} | x{t['speed_vs_today']:.2f} vs today's block; "
                    f"{measures} | fidelity kept (within {100 * tol:.1f} %): {'yes' if kept else '**no**'} |")
    w = render.get("weather")
    if w:
        ratios = w["vs_clear"]
        rows.append(f"| paper frame by weather, paired against the clear light (s/frame: clear "
                    f"{w['s_per_frame']['clear']:.3f}) | " + ", ".join(f"{k} x{v:.2f}" for k, v in ratios.items())
                    + f" | {_met(ratios['fog'] <= FOG_GOAL, f'fog <= {FOG_GOAL}x clear')} |")
    return rows


def step_rows(step: dict, render: dict | None = None) -> list[str]:
    """The row of bench_dataset_step: the dataset step's seconds per view, the baseline revision's
    code against this tree's (or HEAD with the JSON's ``patch`` applied), alternately in one run.
    The goal is 1.5x at equal fidelity: the speed from this JSON, the fidelity from ``render``
    (bench_render's JSON: today's frame against the renderer before today's, every measure kept).
    Without that row the goal is not called met: its fidelity half was not measured."""
    base = statistics.median(r["baseline_s_per_view"] for r in step["rounds"])
    this = statistics.median(r["this_tree_s_per_view"] for r in step["rounds"])
    pairs = len(step["rounds"])
    goal, fast = ">= 1.5x faster at equal fidelity", step["speed_vs_baseline"] >= 1.5
    kept = _previous_kept(render)
    if not fast or (kept is not None and all(kept.values())):
        verdict = _met(fast, goal)
    elif kept is None:
        verdict = f"{goal}: **not met** (fast enough; the fidelity not measured: make bench's render part)"
    else:
        worse = ", ".join(k for k, ok in kept.items() if not ok)
        verdict = f"{goal}: **not met** (fast enough; {worse} worse than the renderer before today's: its row)"
    ours = f"{step['head']} + {step['patch']}" if step.get("patch") else f"this tree ({step['head']})"
    return [f"| the frame as the dataset step renders it (s/view, everything included; {step['conditions']} recordings x "
            f"{step['poses']} views at the paper profile's settings): the code of {step['baseline']} vs {ours}, "
            f"alternately, {pairs} pair{'s' if pairs > 1 else ''} in one run | "
            f"{base:.3f} vs {this:.3f} s/view (x{step['speed_vs_baseline']:.2f}) | {verdict} |"]


def cluster_rows(cluster: dict) -> list[str]:
    """Rows of bench_cluster's views per second (in-process, 1 and 2 local workers) and its model
    of N machines."""
    rates = " / ".join(f"{r['views_per_s']:.2f}" for r in cluster["runs"])
    model = ", ".join(f"{m['machines']}: {m['views_per_s']:.0f}" for m in cluster["model"] if m["machines"] in (2, 8, 32))
    one = next(r for r in cluster["runs"] if r.get("workers") == 1)
    starts = " / ".join(f"{r['start_up_s']:.1f}" for r in cluster["runs"])
    return [
        f"| dataset render at 300 px, {cluster['spp']} spp, views/s once running: in-process (2 threads) / 1 local "
        f"Dask worker (2 threads) / 2 local workers (1 thread each) | {rates}; 2 workers / 1 worker "
        f"x{cluster['two_over_one']:.2f}; start-up {starts} s; "
        f"the three datasets byte-identical: {'yes' if cluster['identical'] else '**no**'} | "
        f"{_met(bool(cluster['identical']), 'byte-identical')} |",
        f"| model of N machines (each at one worker's {one['views_per_s']:.2f} views/s; the client caps it at "
        f"{cluster['client_limit_views_per_s']:.0f} views/s: {1e3 * cluster['client_s_per_view']:.1f} ms of work and "
        f"{cluster['png_bytes'] / 1e3:.0f} kB per view at {8 * cluster['network_bytes_s'] / 1e9:.0f} Gbit/s; "
        f"{1e3 * cluster['scheduler_s_per_task']:.1f} ms of scheduling per task of {cluster['block']} views) | "
        f"N = {model} views/s | — |"]


def performance_rows(render: dict, sfa: dict, timing: dict, paper_spp: int, cluster: dict | None = None,
                     step: dict | None = None) -> list[str]:
    """The performance table (Markdown lines) from bench_render/bench_sfa/bench_cluster/
    bench_dataset_step JSON and notebook 07's results.

    ``paper_spp``: the samples per pixel of the paper profile (``params/paper.yaml``), whose
    rendering time and Fourier distance check the table reports.
    """
    rows = ["| what | measured | goal |", "|---|---|---|"]
    by = {(r["resolution"], r["spp"]): r["wall_s_per_frame"] for r in render["renders"]}
    paper = by.get((300, paper_spp))
    if paper is None:
        raise ValueError(f"build/bench/render.json has no 300 px render at {paper_spp} spp "
                         f"(params/paper.yaml); run `make bench` again")
    rows.append(f"| rendering, paper profile (300 x 300, {paper_spp} spp, {render['threads']} threads) | "
                f"{paper:.2f} s/frame ({1 / paper:.2f} frames/s) | {_met(paper <= 1.0, '<= 1 s/frame')} |")
    if step is not None:
        rows += step_rows(step, render)
    rows += frame_rows(render)
    if cluster is not None:
        rows += cluster_rows(cluster)
    quick = by.get((150, 2))
    if quick is not None:
        rows.append(f"| rendering, quick setting (150 px, 2 spp) | {quick:.2f} s/frame | — |")
    rows.append(f"| unwrap 300 x 300 -> 600 x 60 (RGB, OpenCV remap) | {render['unwrap_ms']:.3f} ms/frame; "
                f"+ grey + 450 Fourier features: {render['unwrap_features_ms']:.3f} ms | — |")
    for c in render.get("distance_check", []):
        if c["spp"] == paper_spp:
            ratio = c["neighbour"] / c["same_place"]
            rows.append(f"| Fourier features at {paper_spp} spp: same place at two headings vs two places 0.5 m apart | "
                        f"{c['same_place']:.0f} vs {c['neighbour']:.0f} (ratio {ratio:.1f}) | "
                        f"{_met(ratio >= 3, 'several times (>= 3)')} |")
    m = {r["model"].split()[0]: r for r in sfa["models"]}
    names = ("linear", "quadratic", "two-step")
    tr = [m[k]["train_mdp"] / m[k]["train_ours"] for k in names]
    corr = min(m[k]["min_corr"] for k in names)
    f = sfa["floor"]
    n, d = sfa["shape"]
    rows.append(f"| our SFA vs MDP `SFANode`, training, {n} x {d} (linear 450->20 / quadratic 20->8 / two-step) | "
                f"{tr[0]:.2f}x / {tr[1]:.2f}x / {tr[2]:.2f}x MDP's speed; outputs equal (min \\|corr\\| {corr:.6f}) | "
                f"{_met(min(tr) >= 1.05 and corr >= 0.999999, '>= 1.05x MDP in all three')} |")
    rows.append(f"| the exact float64 floor of that linear training, each part timed alone: passes over the data "
                f"(mean, shift, derivative) / the two covariance products / Cholesky + reduction to a standard "
                f"eigenproblem / tridiagonal reduction + {f['k']} eigenpairs | "
                f"{1e3 * f['passes_s']:.1f} / {1e3 * f['products_s']:.1f} / "
                f"{1e3 * (f['cholesky_s'] + f['reduction_s']):.1f} / {1e3 * f['eigenpairs_s']:.1f} ms, "
                f"{1e3 * f['floor_s']:.1f} ms = {100 * f['floor_s'] / f['mdp_linear_train_s']:.0f} % of MDP's linear "
                f"SFA: no exact float64 method can be more than {f['ceiling_float64']:.2f}x MDP's speed here "
                f"(float32 products: {f['ceiling_float32']:.2f}x, at float32 accuracy) | — |")
    if sfa.get("sklearn_sfa"):
        sk = [m[k]["train_sk"] / m[k]["train_ours"] for k in names]
        rows.append(f"| our SFA vs sklearn-sfa 0.1.6, training (same three models) | "
                    f"{sk[0]:.1f}x / {sk[1]:.1f}x / {sk[2]:.1f}x faster | — |")
    h = sfa.get("hierarchy")
    if h:
        rows.append(f"| hierarchical network, training on {h['n_panoramas']} panoramas (synthetic, 60 x 600) | "
                    f"{h['train_s']:.0f} s, peak RSS {h['peak_rss_gib']:.2f} GiB | "
                    f"{_met(h['train_s'] < 600 and h['peak_rss_gib'] < 4, '< 10 min, < 4 GB')} |")
        rows.append(f"| hierarchical network, execution in batches | {h['exec_ms_per_frame']:.1f} ms/frame | — |")
    run = timing["runs"][str(timing["threads"])]
    st = run["fourier"]["stages"]
    hier = run.get("hierarchical", {}).get("stages")
    if hier:
        rows.append(f"| hierarchical model, one omnidirectional image -> (x, y), {timing['threads']} thread (notebook 07) | "
                    f"{1e3 * hier['total']:.1f} ms | — |")
    a = run["fourier"].get("agreement")
    agree = (f"; positions within {a['median_diff_m']:.2f} m (median) of the experiment's, mean error "
             f"{a['mean_error_robot_m']:.2f} vs {a['mean_error_experiment_m']:.2f} m") if a else ""
    ref = run["fourier"].get("stages_reference")  # notebook 07 runs before 2026-12-24 timed the robot path alone
    beside = (f"; the same stages as the library's per-frame functions {1e3 * ref['total']:.3f} ms "
              f"(x{run['fourier']['ratio_to_reference']:.2f}, alternating rounds)") if ref else ""
    rows.append(f"| Fourier model, one omnidirectional image -> (x, y), {timing['threads']} thread (notebook 07, robot path) | "
                f"{1e3 * st['total']:.3f} ms (unwrap {1e3 * st['unwrap']:.3f}, features {1e3 * st['features']:.3f}, "
                f"SFA {1e3 * st['sfa']:.3f}, regression {1e3 * st['regression']:.3f}){beside}{agree} | "
                f"{_met(st['total'] <= 2e-4, '<= 0.2 ms median')} |")
    fl = run["fourier"].get("unwrap_floor")  # notebook 07 runs before 2026-12-24 (afternoon) did not time it
    if fl:
        rows.append(f"| the robot path's unwrap stage, each part timed alone (notebook 07): reading a frame from memory "
                    f"/ the colour remap into 300 x 30 with the frame in cache / grey | {1e6 * fl['read_s']:.1f} / "
                    f"{1e6 * fl['remap_hot_s']:.1f} / {1e6 * fl['grey_hot_s']:.1f} us: a floor of "
                    f"{1e6 * fl['floor_s']:.1f} us on OpenCV's remap; the stage itself {1e6 * fl['stage_cold_s']:.1f} us "
                    f"from memory | frame {_met(st['total'] <= 4e-5, '<= 40 us')} |")
    return rows


def _replace(text: str, start: str, end: str, body: list[str], readme: Path) -> str:
    from sfaloc.artefact.prose import replace_block

    try:
        return replace_block(text, start, end, body)
    except ValueError as err:
        raise ValueError(f"{shown(readme)} {err}; put them around the section to fill (see the repository's "
                         "README.md)") from None


def _read_text(path: Path, remedy: str) -> str:
    return atomic.read_text(path, remedy)


#: The top-level fields each JSON input must have (what :func:`performance_rows` reads).
_FIELDS = {"render.json": ("threads", "renders", "unwrap_ms", "unwrap_features_ms", "date"),
           "sfa.json": ("shape", "models", "floor", "date"),
           "cluster.json": ("runs", "model", "identical", "two_over_one", "date"),
           "dataset_step.json": ("baseline", "head", "rounds", "speed_vs_baseline", "conditions", "poses", "date"),
           "results-07-timing.json": ("threads", "runs")}


def _read_json(path: Path, remedy: str) -> dict:
    text = _read_text(path, remedy)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as err:
        raise ValueError(f"{shown(path)} is damaged (not valid JSON: {err.msg}, line {err.lineno} column "
                         f"{err.colno}); {remedy}") from None
    missing = [k for k in _FIELDS.get(path.name, ()) if not isinstance(data, dict) or k not in data]
    if missing:
        raise ValueError(f"{shown(path)} has no {', '.join(missing)} (written by an older version?); {remedy}")
    return data


def main(argv: list[str] | None = None) -> int:
    ap = ArgumentParser(prog="tools/update_readme.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("--figures", type=Path, default=FIG, help="the paper profile's figures and tables (default figures/)")
    ap.add_argument("--bench", type=Path, default=BENCH, help="the benchmarks' JSON (default build/bench/)")
    ap.add_argument("--readme", type=Path, default=ROOT / "README.md", help="the README to fill (default README.md)")
    ap.add_argument("--docs", type=Path, default=DOCS,
                    help="where results.md and performance.md are and the figures are copied (default docs/)")
    ap.add_argument("--artifact", type=Path, default=None,
                    help="the evaluator's page to fill as well (make readme: ARTIFACT.md; default: none)")
    ap.add_argument("--steps", type=Path, default=ROOT / "build",
                    help="the build folder whose paper/steps/ records say what each step cost (default build/)")
    ap.add_argument("--results-only", action="store_true",
                    help="fill only the results section (after make reproduce, without make bench)")
    args = ap.parse_args(argv)
    try:
        copies, texts = prepare(args.figures, args.bench, args.readme, args.docs, results_only=args.results_only,
                                artifact=args.artifact, build=args.steps)
    except ValueError as err:
        print(f"error: {atomic.one_line(err)}", file=sys.stderr)
        return 2
    try:
        for src, dst in copies:
            atomic.copy_file(src, dst)
        for path, text in texts.items():
            atomic.write_text(path, text)
    except OSError as err:
        print(f"error: {atomic.one_line(err)}; {shown(args.readme)} and {shown(args.docs)}/ may be partly updated, "
              "run again", file=sys.stderr)
        return 1
    print(f"{', '.join(shown(p) for p in texts)} updated from {shown(args.figures)}/"
          + ("" if args.results_only else f" and {shown(args.bench)}/"))
    return 0


#: The documents :func:`prepare` fills, in the ``--docs`` folder.
RESULTS_DOC, PERF_DOC = "results.md", "performance.md"


def results_parts(tables: dict, claims: list[str], prefix: str) -> list[str]:
    """The lines of every generated table and key figure (``docs/results.md``); figures are linked
    as ``prefix + name``."""
    parts = [f"![error vs conditions]({prefix}{FIGURES[0]})", ""]
    for name, caption in TABLES:
        parts += [f"**{caption}** (`figures/{name}`)", "", tables[name], ""]
        if name == "table-06-comparisons.md":
            parts += [f"![paired differences with their intervals]({prefix}{FIGURES[7]})", ""]
    parts += [f"![predicted vs true]({prefix}{FIGURES[1]})", ""]
    # claims.md: the lighting experiment's table, then the year's (under its own heading), which the year's
    # figures and tables follow
    parts += ["**The paper's claims and our verdicts** (`figures/claims.md`)", ""] + claims[2:] + [""]
    parts += ["**The year outdoors** (notebook 09): the error on the next visit as the visits accumulate (one "
              "place on every visit of the year: `fig-09-one-place-over-the-year`, in the report)", "",
              f"![error in date order]({prefix}{FIGURES[3]})", ""]
    for name, caption in YEAR_TABLES:
        parts += [f"**{caption}** (`figures/{name}`)", "", tables[name], ""]
    parts += ["### Beyond the paper: a better readout, its cost, and harder tests (notebooks 10 and 11)", "",
              "Where each readout of the Fourier model's 8 slow outputs places the unseen lighting's views "
              "(`fig-10-readout-answers`):", "", f"![readout answers]({prefix}{FIGURES[4]})", ""]
    for name, caption in BEYOND_TABLES[:3]:
        parts += [f"**{caption}** (`figures/{name}`)", "", tables[name], ""]
    parts += [f"![cost against map size]({prefix}{FIGURES[5]})", ""]
    parts += [f"**{BEYOND_TABLES[3][1]}** (`figures/{BEYOND_TABLES[3][0]}`)", "", tables[BEYOND_TABLES[3][0]], "",
              f"![error by test set]({prefix}{FIGURES[6]})", ""]
    return parts


def headline_parts(claims: list[str], provenance: str) -> list[str]:
    """The README's block: the headline figure, the claims tables (``claims.md`` less its title) and
    where everything else is."""
    return ([f"![error vs conditions](docs/{FIGURES[0]})", "",
             f"![paired differences with their intervals](docs/{FIGURES[7]})", "", *claims[2:], "",
             f"Every table and figure: [docs/results.md](docs/{RESULTS_DOC}) (generated, like this block). {provenance}",
             ""])


ARTIFACT_START, ARTIFACT_END = "<!-- artifact:start -->", "<!-- artifact:end -->"
#: The README's sentence on the last run's time, inline in its paragraph.
RUNTIME_START, RUNTIME_END = "<!-- runtime:start -->", "<!-- runtime:end -->"


def artifact_parts(fig: Path, build: Path | None, claims: str) -> list[str]:
    """The evaluator's page's block (:mod:`sfaloc.artefact.evaluation`): the whole run's cost and
    one row per claim, from the run's tables and step records (``build/paper/steps/``)."""
    from sfaloc.artefact.evaluation import artifact_rows, whole_run
    from sfaloc.artefact.steps import read_records

    records = read_records("paper", build) if build is not None else {}
    return [whole_run(records), "", *artifact_rows(fig, records, claims)]


def prepare(fig: Path, bench: Path, readme_path: Path, docs: Path,
            results_only: bool = False, artifact: Path | None = None,
            build: Path | None = None) -> tuple[list[tuple[Path, Path]], dict]:
    """Read and check every input; returns the figure copies to make (source, destination) and
    ``{path: new text}`` of the README, ``docs/results.md`` and (unless ``results_only``)
    ``docs/performance.md``, and writes nothing. Raises ValueError naming the file that is
    missing or damaged, or the destination that cannot be written. ``results_only``: the
    performance document is left as it is (no benchmark files needed)."""
    if not fig.is_dir():
        raise ValueError(f"the figures folder {shown(fig)} does not exist; run `make reproduce` first (or give --figures)")
    missing = [n for n, _ in TABLES + YEAR_TABLES + BEYOND_TABLES if not (fig / n).is_file()] + [f for f in FIGURES if not (fig / f).is_file()]
    missing += [n for n in ("results-07-timing.json", "claims.md") if not (fig / n).is_file()]
    if missing:
        raise ValueError(f"run `make reproduce` first; missing in {shown(fig)}/: {', '.join(missing)}")
    if not readme_path.is_file():
        raise ValueError(f"--readme {shown(readme_path)} does not exist; give the README to fill (default README.md)")
    render, sfa, cluster, step = (bench / n for n in ("render.json", "sfa.json", "cluster.json", "dataset_step.json"))
    for path in () if results_only else (render, sfa, cluster, step):
        if not path.is_file():
            raise ValueError(f"run `make bench` first; missing {shown(path)}")
    again = "run `make reproduce` again to rewrite it"
    tables = {name: _read_text(fig / name, again).strip() for name, _ in TABLES + YEAR_TABLES + BEYOND_TABLES}
    claims = _read_text(fig / "claims.md", again).strip().splitlines()
    timing = _read_json(fig / "results-07-timing.json", again)
    if not results_only:
        render_d = _read_json(render, "run `make bench` again to rewrite it")
        sfa_d = _read_json(sfa, "run `make bench` again to rewrite it")
        cluster_d = _read_json(cluster, "run `make bench` again to rewrite it")
        step_d = _read_json(step, "run `make bench` again to rewrite it")
    readme = _read_text(readme_path, "give the README to fill with --readme")
    results_path, perf_path = docs / RESULTS_DOC, docs / PERF_DOC
    copies = [(fig / f, docs / f) for f in FIGURES]
    for _, dst in copies:
        atomic.check_target(dst, "--docs")
    for path in (readme_path, results_path) + (() if results_only else (perf_path,)):
        atomic.check_target(path, "--readme" if path == readme_path else "--docs")
    results_doc = _read_text(results_path, f"restore it (git checkout docs/{RESULTS_DOC})")
    perf_doc = None if results_only else _read_text(perf_path, f"restore it (git checkout docs/{PERF_DOC})")
    provenance = _provenance(fig)
    texts = {readme_path: _replace(readme, START, END, headline_parts(claims, provenance), readme_path),
             results_path: _replace(results_doc, START, END, [provenance, ""] + results_parts(tables, claims, ""),
                                    results_path)}
    if build is not None and RUNTIME_START in readme:
        from sfaloc.artefact.evaluation import runtime_sentence
        from sfaloc.artefact.steps import read_records

        sentence = runtime_sentence(read_records("paper", build))
        if sentence:
            head, rest = texts[readme_path].split(RUNTIME_START, 1)
            texts[readme_path] = head + RUNTIME_START + sentence + RUNTIME_END + rest.split(RUNTIME_END, 1)[1]
    # every sourced number of the prose refreshed from the run's tables (sfaloc.artefact.prose)
    from sfaloc.artefact.prose import refresh

    for doc in (docs / "discussion.md", docs / "evidence.md"):
        if doc.is_file():
            atomic.check_target(doc, "--docs")
            texts[doc] = _read_text(doc, f"restore it (git checkout docs/{doc.name})")
    try:
        for path in list(texts):
            texts[path] = refresh(texts[path], fig, ROOT)
    except (ValueError, OSError) as err:
        raise ValueError(f"a sourced number cannot be refreshed from {shown(fig)}: {atomic.one_line(err)}; "
                         "run `make reproduce` again, or correct its source comment") from None
    teachers = docs / "teachers.md"
    if teachers.is_file():  # the course guide: its exercise table from the notebooks, run times from make quick
        from sfaloc.artefact.course import fill_guide

        atomic.check_target(teachers, "--docs")
        texts[teachers] = fill_guide(_read_text(teachers, "restore it (git checkout docs/teachers.md)"), build)
    if artifact is not None:
        atomic.check_target(artifact, "--artifact")
        page = _read_text(artifact, "restore it (git checkout ARTIFACT.md)")
        texts[artifact] = _replace(page, ARTIFACT_START, ARTIFACT_END,
                                   [provenance, ""] + artifact_parts(fig, build, "\n".join(claims)), artifact)
    if results_only:
        return copies, texts
    paper_spp = int(dataset_fields("paper")[1]["spp"])
    try:
        rows = performance_rows(render_d, sfa_d, timing, paper_spp, cluster_d, step_d)
    except (KeyError, TypeError, IndexError, ZeroDivisionError) as err:
        raise ValueError(f"{shown(render)}, {shown(sfa)}, {shown(cluster)}, {shown(step)} or "
                         f"{shown(fig / 'results-07-timing.json')} lacks what the "
                         f"performance table needs ({type(err).__name__}: {err}); run `make bench` and "
                         "`make reproduce` again") from None
    dates = sorted({str(d["date"]) for d in (render_d, sfa_d, cluster_d, step_d)})
    note = (f"From `make bench` on {' and '.join(dates)} (`build/bench/*.json`) and notebook 07 of the last "
            "`make reproduce`; ratios are measured side by side in one run. Re-run both to measure your machine.")
    texts[perf_path] = _replace(perf_doc, PERF_START, PERF_END, [note, ""] + rows, perf_path)
    return copies, texts


def _provenance(fig: Path) -> str:
    """One generated line: which commit and machine the figures come from (their provenance files,
    :func:`sfaloc.artefact.tables.provenance_record`; a commit only if every notebook ran at it)."""
    from sfaloc.artefact.plotting import provenance_sentence
    from sfaloc.artefact.tables import provenance_record

    return provenance_sentence(provenance_record(fig), code="`{}`")[:-1] + " (`figures/provenance-*.json`)."


if __name__ == "__main__":
    sys.exit(main())
