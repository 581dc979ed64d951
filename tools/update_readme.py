"""Fill the README's results and performance sections from generated files.

    .venv/bin/python tools/update_readme.py        (make readme, after make reproduce and make bench)

Replaces the text between ``<!-- results:start -->`` and ``<!-- results:end -->`` with the
generated tables (error per n, comparisons, timing ratios, claims) and copies the key figures
to ``docs/`` so that the README shows them in a fresh clone; and the text between
``<!-- perf:start -->`` and ``<!-- perf:end -->`` with the performance table, from the
benchmarks' JSON (``build/bench/``) and notebook 07's ``results-07-timing.json``. Nothing in
either section is typed.
"""
import json
import sys
from pathlib import Path

from sfaloc import atomic
from sfaloc.profiles import dataset_fields

ROOT = Path(__file__).resolve().parents[1]
FIG = ROOT / "figures"
DOCS = ROOT / "docs"
START, END = "<!-- results:start -->", "<!-- results:end -->"
TABLES = [
    ("table-06-error-per-n.md", "Mean localization error on the unseen condition (m), by number of training conditions n; std over condition orders"),
    ("table-06-comparisons.md", "Paired differences at the largest n over condition orders (diff_m = a - b, negative: a better; better: the method with the smaller mean error where the difference has the same sign in every order and exceeds twice its standard error, else no clear difference)"),
    ("table-07-timing-ratios.md", "Computation time, hierarchical vs Fourier model"),
    ("table-08-error-over-seeds.md", "The same experiment in other seeded worlds (notebook 08; smaller datasets, see there): mean, min and max over the worlds (m)"),
    ("table-08-differences-largest-n.md", "Differences between methods at the largest n across the seeded worlds (diff_m = a - b, negative: a better; better: the method with the smaller mean error where the difference has the same sign in every world and exceeds twice its standard error, notebook 06's rule, else no clear difference)"),
]
FIGURES = ["fig-06-error-vs-conditions.png", "fig-06-predicted-vs-true.png", "fig-01-dataset-overview.png"]


BENCH = ROOT / "build" / "bench"
PERF_START, PERF_END = "<!-- perf:start -->", "<!-- perf:end -->"


def _met(ok: bool, goal: str) -> str:
    return f"{goal}: {'met' if ok else '**not met**'}"


def performance_rows(render: dict, sfa: dict, timing: dict, paper_spp: int) -> list[str]:
    """The performance table (Markdown lines) from bench_render/bench_sfa JSON and notebook 07's results.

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
                f"{_met(min(tr) >= 2 and corr >= 0.9999, '2x faster')} |")
    floor = f["gram_float64_s"] + f["eigensolve_s"]
    rows.append(f"| the float64 floor of that training (two Gram products + one eigensolve, which MDP does too) | "
                f"{1e3 * floor:.1f} ms = {100 * floor / f['mdp_linear_train_s']:.0f} % of MDP's linear SFA: no exact "
                f"float64 method of this kind can be more than {f['bound_float64']:.2f}x faster here "
                f"(float32 Grams: {f['bound_float32']:.2f}x, at float32 accuracy) | — |")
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
    rows.append(f"| Fourier model, one omnidirectional image -> (x, y), {timing['threads']} thread (notebook 07, robot path) | "
                f"{1e3 * st['total']:.3f} ms (unwrap {1e3 * st['unwrap']:.3f}, features {1e3 * st['features']:.3f}, "
                f"SFA {1e3 * st['sfa']:.3f}, regression {1e3 * st['regression']:.3f}){agree} | "
                f"{_met(st['total'] <= 2e-4, '<= 0.2 ms median')} |")
    return rows


def _replace(text: str, start: str, end: str, body: list[str]) -> str:
    if start not in text or end not in text:
        raise SystemExit(f"error: README.md lacks the markers {start} ... {end}")
    head, rest = text.split(start, 1)
    _, tail = rest.split(end, 1)
    return head + "\n".join([start, ""] + body + ["", end]) + tail


def main() -> int:
    missing = [n for n, _ in TABLES if not (FIG / n).exists()] + [f for f in FIGURES if not (FIG / f).exists()]
    missing += [] if (FIG / "results-07-timing.json").exists() else ["results-07-timing.json"]
    if missing or not (FIG / "claims.md").exists():
        print(f"error: run `make reproduce` first; missing in figures/: {', '.join(missing) or 'claims.md'}", file=sys.stderr)
        return 2
    DOCS.mkdir(exist_ok=True)
    parts = [START, ""]
    for f in FIGURES:
        atomic.copy_file(FIG / f, DOCS / f)
    parts += [f"![error vs conditions](docs/{FIGURES[0]})", ""]
    for name, caption in TABLES:
        parts += [f"**{caption}** (`figures/{name}`)", "", (FIG / name).read_text().strip(), ""]
    claims = (FIG / "claims.md").read_text().strip().splitlines()
    parts += ["**The paper's claims and our verdicts** (`figures/claims.md`)", ""] + claims[2:] + [""]
    parts += [f"![predicted vs true](docs/{FIGURES[1]})", "", END]
    readme = (ROOT / "README.md").read_text()
    if START not in readme or END not in readme:
        print("error: README.md lacks the results markers", file=sys.stderr)
        return 2
    head, rest = readme.split(START, 1)
    _, tail = rest.split(END, 1)
    readme = head + "\n".join(parts) + tail
    render, sfa = BENCH / "render.json", BENCH / "sfa.json"
    if not render.exists() or not sfa.exists():
        print(f"error: run `make bench` first; missing {render if not render.exists() else sfa}", file=sys.stderr)
        return 2
    paper_spp = int(dataset_fields("paper")[1]["spp"])
    try:
        rows = performance_rows(json.loads(render.read_text()), json.loads(sfa.read_text()),
                                json.loads((FIG / "results-07-timing.json").read_text()), paper_spp)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    dates = sorted({json.loads(render.read_text())["date"], json.loads(sfa.read_text())["date"]})
    note = (f"From `make bench` on {' and '.join(dates)} (`build/bench/*.json`) and notebook 07 of the last "
            "`make reproduce`; ratios are measured side by side in one run. Re-run both to measure your machine.")
    readme = _replace(readme, PERF_START, PERF_END, [note, ""] + rows)
    atomic.write_text(ROOT / "README.md", readme)
    print("README.md results and performance sections updated from figures/ and build/bench/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
