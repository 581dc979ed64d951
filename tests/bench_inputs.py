"""Benchmark results as ``make bench`` writes them (``build/bench/render.json``, ``sfa.json``): the
smallest files ``tools/update_readme.py`` accepts, for the tests that fill a README."""
import json
from pathlib import Path


def write_bench(bench: Path, spp: int = 4) -> None:
    """``render.json`` (a 300 px render at ``spp``, the paper profile's) and ``sfa.json`` in ``bench``."""
    (bench / "render.json").write_text(json.dumps(
        {"date": "2026-12-16", "threads": 2, "renders": [{"resolution": 300, "spp": spp, "wall_s_per_frame": 0.7}],
         "unwrap_ms": 0.25, "unwrap_features_ms": 0.4, "distance_check": []}))
    models = [{"model": n, "train_ours": 0.05, "train_mdp": 0.06, "min_corr": 1.0}
              for n in ("linear 450->20", "quadratic 20->230->8", "two-step 450->20->Q->8")]
    (bench / "sfa.json").write_text(json.dumps(
        {"date": "2026-12-16", "shape": [2511, 450], "models": models, "floor": {
            "gram_float64_s": 0.035, "eigensolve_s": 0.014, "mdp_linear_train_s": 0.06,
            "bound_float64": 1.7, "bound_float32": 3.2}}))
