"""Benchmark results as ``make bench`` writes them (``build/bench/render.json``, ``sfa.json``,
``cluster.json``, ``dataset_step.json``): the smallest files ``tools/update_readme.py`` accepts,
for the tests that fill a README."""
import json
from pathlib import Path


CLUSTER = {"date": "2026-12-16", "spp": 4, "block": 10, "identical": True, "two_over_one": 1.03,
           "runs": [{"way": "in-process, 2 threads", "threads": 2, "views_per_s": 2.4, "start_up_s": 1.4},
                    {"way": "1 local worker, 2 threads", "workers": 1, "threads": 2, "views_per_s": 2.2,
                     "start_up_s": 3.5},
                    {"way": "2 local workers, 1 thread each", "workers": 2, "threads": 1, "views_per_s": 2.3,
                     "start_up_s": 5.0}],
           "png_bytes": 109000.0, "client_s_per_view": 0.001, "scheduler_s_per_task": 0.003, "network_bytes_s": 125e6,
           "client_limit_views_per_s": 1000.0,
           "model": [{"machines": n, "views_per_s": 2.2 * n} for n in (1, 2, 4, 8, 16, 32, 64)]}


STEP = {"date": "2026-12-16", "baseline": "097d479", "head": "abc1234", "dirty": False, "conditions": 2, "poses": 279,
        "rounds": [{"baseline_s_per_view": 0.35, "this_tree_s_per_view": 0.31}], "speed_vs_baseline": 1.13}


def write_bench(bench: Path, spp: int = 4) -> None:
    """``render.json`` (a 300 px render at ``spp``, the paper profile's), ``sfa.json``,
    ``cluster.json`` and ``dataset_step.json`` in ``bench``."""
    (bench / "cluster.json").write_text(json.dumps(CLUSTER))
    (bench / "dataset_step.json").write_text(json.dumps(STEP))
    (bench / "render.json").write_text(json.dumps(
        {"date": "2026-12-16", "threads": 2, "renders": [{"resolution": 300, "spp": spp, "wall_s_per_frame": 0.7}],
         "unwrap_ms": 0.25, "unwrap_features_ms": 0.4, "distance_check": []}))
    models = [{"model": n, "train_ours": 0.05, "train_mdp": 0.06, "min_corr": 1.0}
              for n in ("linear 450->20", "quadratic 20->230->8", "two-step 450->20->Q->8")]
    (bench / "sfa.json").write_text(json.dumps(
        {"date": "2026-12-16", "shape": [2511, 450], "models": models, "floor": {
            "passes_s": 0.002, "products_s": 0.027, "cholesky_s": 0.001, "reduction_s": 0.004,
            "eigenpairs_s": 0.01, "floor_s": 0.044, "products_float32_s": 0.014, "mdp_linear_train_s": 0.05,
            "ceiling_float64": 1.14, "ceiling_float32": 1.61, "k": 20}}))
