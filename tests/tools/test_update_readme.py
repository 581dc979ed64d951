"""The README's performance table is computed from benchmark and timing results, goals included."""
import pytest
from bench_inputs import CLUSTER, STEP  # tests/bench_inputs.py
from tools_loader import load_tool  # tests/tools_loader.py

update_readme = load_tool("update_readme")


def inputs(ours_s=0.05, fourier_total_s=1.9e-4):
    render = {"threads": 2, "renders": [{"resolution": 300, "spp": 4, "wall_s_per_frame": 0.7},
                                        {"resolution": 300, "spp": 6, "wall_s_per_frame": 1.2},
                                        {"resolution": 150, "spp": 2, "wall_s_per_frame": 0.1}],
              "unwrap_ms": 0.25, "unwrap_features_ms": 0.4,
              "distance_check": [{"spp": 4, "same_place": 1200.0, "neighbour": 6000.0},
                                 {"spp": 6, "same_place": 1000.0, "neighbour": 6000.0}]}
    models = [{"model": name, "train_ours": ours_s, "train_mdp": 0.06, "min_corr": 1.0, "train_sk": 0.4}
              for name in ("linear 450->20", "quadratic 20->230->8", "two-step 450->20->Q->8")]
    sfa = {"shape": [2511, 450], "models": models, "sklearn_sfa": True,
           "floor": {"passes_s": 0.002, "products_s": 0.027, "cholesky_s": 0.001, "reduction_s": 0.004,
                     "eigenpairs_s": 0.01, "floor_s": 0.044, "products_float32_s": 0.014, "mdp_linear_train_s": 0.05,
                     "ceiling_float64": 1.14, "ceiling_float32": 1.61, "k": 20},
           "hierarchy": {"n_panoramas": 2511, "train_s": 32.0, "peak_rss_gib": 0.5, "exec_ms_per_frame": 1.7}}
    stages = {"unwrap": 1e-4, "features": 4e-5, "sfa": 3e-5, "regression": 6e-6}
    stages["total"] = fourier_total_s
    timing = {"threads": 1, "runs": {"1": {"fourier": {"stages": stages}, "hierarchical": {"stages": {"total": 0.04}}}}}
    return render, sfa, timing


def row(rows, start):
    return next(r for r in rows if r.startswith(f"| {start}"))


def test_goals_are_judged_from_the_numbers():
    rows = update_readme.performance_rows(*inputs(), paper_spp=4)
    assert "<= 1 s/frame: met" in row(rows, "rendering, paper profile (300 x 300, 4 spp")
    assert "1.20x / 1.20x / 1.20x" in row(rows, "our SFA vs MDP") and ">= 1.05x MDP in all three: met" in row(rows, "our SFA vs MDP")
    slow = row(update_readme.performance_rows(*inputs(ours_s=0.058), paper_spp=4), "our SFA vs MDP")
    assert "1.03x / 1.03x / 1.03x" in slow and ">= 1.05x MDP in all three: **not met**" in slow
    assert "0.190 ms" in row(rows, "Fourier model") and "<= 0.2 ms median: met" in row(rows, "Fourier model")
    assert "ratio 5.0" in row(rows, "Fourier features at 4 spp")
    rows = update_readme.performance_rows(*inputs(ours_s=0.02, fourier_total_s=2.5e-4), paper_spp=6)
    assert "<= 1 s/frame: **not met**" in row(rows, "rendering, paper profile (300 x 300, 6 spp")
    assert "ratio 6.0" in row(rows, "Fourier features at 6 spp")
    assert ">= 1.05x MDP in all three: met" in row(rows, "our SFA vs MDP")
    assert "<= 0.2 ms median: **not met**" in row(rows, "Fourier model")
    assert "library's per-frame functions" not in row(rows, "Fourier model")  # a run that timed the robot path alone
    render, sfa, timing = inputs()
    fourier = timing["runs"]["1"]["fourier"]
    fourier.update(stages_reference={**fourier["stages"], "total": 3.8e-4}, ratio_to_reference=0.5)
    rows = update_readme.performance_rows(render, sfa, timing, paper_spp=4)
    assert "0.190 ms" in row(rows, "Fourier model")
    assert "library's per-frame functions 0.380 ms (x0.50, alternating rounds)" in row(rows, "Fourier model")
    assert not any(r.startswith("| the robot path's unwrap stage") for r in rows)  # a run that did not time its floor
    fourier["unwrap_floor"] = {"read_s": 2e-5, "remap_hot_s": 4.4e-5, "grey_hot_s": 5e-6, "floor_s": 6.9e-5,
                               "stage_cold_s": 7.2e-5, "cold_frames": 373}
    floor = row(update_readme.performance_rows(render, sfa, timing, paper_spp=4), "the robot path's unwrap stage")
    assert "20.0 / 44.0 / 5.0 us: a floor of 69.0 us" in floor and "the stage itself 72.0 us" in floor
    assert "frame <= 40 us: **not met**" in floor
    fourier["stages"]["total"] = 3.9e-5
    floor = row(update_readme.performance_rows(render, sfa, timing, paper_spp=4), "the robot path's unwrap stage")
    assert "frame <= 40 us: met" in floor


def test_a_paper_spp_the_benchmark_did_not_render_is_an_error():
    with pytest.raises(ValueError, match="no 300 px render at 8 spp"):
        update_readme.performance_rows(*inputs(), paper_spp=8)


def test_comparison_captions_explain_the_better_column():
    captions = dict(update_readme.TABLES)
    for name in ("table-06-comparisons.md", "table-08-differences-largest-n.md"):
        assert "better: the method whose interval lies on its side of zero" in captions[name]
        assert "95 % t interval" in captions[name] and "not distinguishable" in captions[name]
        assert "clear" not in captions[name]


def test_the_frame_and_the_cluster_rows_judge_their_goals_from_the_numbers():
    today = {"candidate": "today: a block of views in one call", "speed_vs_today": 1.0, "mad_to_reference": 2.0,
             "ratio": 5.0}
    render = {"breakdown": {"frame_one_call_each_s": 0.6, "frame_block_s": 0.5, "setup_s": 0.01,
                            "path_tracing_s": 0.4, "denoising_s": 0.06, "png_round_trip_s": 0.003},
              "candidates": [today,
                             {"candidate": "band only", "speed_vs_today": 1.3, "mad_to_reference": 2.05, "ratio": 5.0},
                             {"candidate": "same pixels", "speed_vs_today": 0.9, "mad_to_reference": 2.005,
                              "ratio": 4.99}]}
    rows = update_readme.frame_rows(render)
    assert not any("spread" in r for r in rows)  # a JSON of before the spread measure
    today["spread"], render["candidates"][1]["spread"] = 0.06, 0.09
    assert "ratio 5.00 (5.00), spread of a local change 0.090 (0.060) |" in row(
        update_readme.frame_rows(render), "candidate for a faster frame: band only")
    rows = update_readme.frame_rows(render)
    assert "0.60 vs 0.50 s/frame (x1.20)" in rows[0] and rows[0].endswith("| — |")  # the goal is the step's row
    assert "fidelity kept (within 0.5 %): **no**" in row(rows, "candidate for a faster frame: band only")
    assert "fidelity kept (within 0.5 %): yes" in row(rows, "candidate for a faster frame: same pixels")
    assert not any("today:" in r for r in rows)
    # the spread counts: a candidate that spreads a change further does not keep the fidelity
    render["candidates"][2]["spread"] = 0.07
    assert "fidelity kept (within 0.5 %): **no**" in row(update_readme.frame_rows(render), "candidate for a faster frame: same pixels")
    # the previous renderer: today's frame judged against it, measure by measure; the weather row
    previous = {"candidate": "the renderer before today's (version 3)", "speed_vs_today": 0.8,
                "mad_to_reference": 2.1, "ratio": 4.9, "spread": 0.05, "previous": True}
    render = {**render, "candidates": [today, previous],
              "weather": {"s_per_frame": {"clear": 0.3, "overcast": 0.28, "fog": 0.5}, "vs_clear": {"overcast": 0.93, "fog": 1.6}}}
    rows = update_readme.frame_rows(render)
    prev = row(rows, "today's frame against the renderer before today's")
    assert "today x1.25 faster" in prev and "MAD kept, heading/place ratio kept, spread **worse**" in prev
    assert "overcast x0.93, fog x1.60 | fog <= 1.5x clear: **not met** |" in row(rows, "paper frame by weather")
    assert update_readme.frame_rows({"renders": []}) == []  # bench_render --no-candidates
    step = {**STEP, "rounds": [{"baseline_s_per_view": 0.36, "this_tree_s_per_view": 0.30},
                               {"baseline_s_per_view": 0.34, "this_tree_s_per_view": 0.32},
                               {"baseline_s_per_view": 0.35, "this_tree_s_per_view": 0.31}], "speed_vs_baseline": 1.13}
    (step_row,) = update_readme.step_rows(step)
    assert "2 recordings x 279 views" in step_row and "the code of 097d479" in step_row and "3 pairs" in step_row
    assert "0.350 vs 0.310 s/view (x1.13)" in step_row and ">= 1.5x faster at equal fidelity: **not met**" in step_row
    # fast enough is half the goal: the fidelity comes from the render JSON's previous-renderer row
    fast = {**step, "speed_vs_baseline": 1.6}
    assert "equal fidelity: **not met** (fast enough; the fidelity not measured" in update_readme.step_rows(fast)[0]
    assert "equal fidelity: **not met** (fast enough; spread worse than the renderer before today's" in \
        update_readme.step_rows(fast, render)[0]  # today's spread 0.06 against version 3's 0.05
    kept = {**render, "candidates": [today, {**previous, "spread": 0.07}]}
    assert update_readme.step_rows(fast, kept)[0].endswith("equal fidelity: met |")
    assert "equal fidelity: **not met** |" in update_readme.step_rows(step, kept)[0]  # x1.13: too slow
    assert "vs abc1234 + renderer-v3.patch," in update_readme.step_rows({**step, "patch": "renderer-v3.patch"})[0]
    rows = update_readme.performance_rows(*inputs(), paper_spp=4, step=step)
    assert row(rows, "the frame as the dataset step renders it") == step_row
    rows = update_readme.cluster_rows(CLUSTER)
    assert "2.40 / 2.20 / 2.30; 2 workers / 1 worker x1.03" in rows[0] and "byte-identical: met" in rows[0]
    assert "N = 2: 4, 8: 18, 32: 70 views/s" in rows[1] and "caps it at 1000 views/s" in rows[1]
    assert "byte-identical: **not met**" in update_readme.cluster_rows({**CLUSTER, "identical": False})[0]
