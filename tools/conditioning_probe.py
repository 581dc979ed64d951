"""How far does a result move when its input moves in the last bits? A fit's conditioning, measured.

    .venv/bin/python tools/conditioning_probe.py --dataset paper [--n 1 3] [--methods ...] [--json FILE]
    .venv/bin/python tools/conditioning_probe.py ... --dump pinned.npz; SFALOC_NUMERICS=native OPENBLAS_CORETYPE=Sandybridge \\
        .venv/bin/python tools/conditioning_probe.py ... --dump other.npz
    .venv/bin/python tools/conditioning_probe.py --compare-dumps pinned.npz other.npz --out docs/conditioning-paper-kernels.md

Other CPUs and BLAS builds round differently, which perturbs every number by about 1e-16 of
itself; an ill-conditioned fit turns that into a different answer. This tool trains each method
as the experiment does (:func:`sfaloc.localization.experiment.run_method`, no cache) twice on the
same recordings: once on the features as float64, once on the same features times
``1 + eps * N(0, 1)`` (``eps`` = 1e-12 by default, seeded), and reports how far the answers on the
unseen condition moved (median and maximum distance, metres) and how far the mean error moved.
A well-conditioned fit moves by about eps times the scale of the answers; one that moves by
centimetres decides its published digits by rounding.

The first training orders of notebook 06 are used: train on conditions 0 .. n-1, test on n.
"""
from __future__ import annotations

import sfaloc  # noqa: F401  (the numeric pins first)

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from sfaloc import atomic
from sfaloc.localization import experiment
from sfaloc.localization.experiment import ModelParams, run_method
from sfaloc.profiles import notebook_section
from sfaloc.world.dataset import load_dataset

DEFAULT_METHODS = ("fourier-position", "hierarchical-position", "hierarchical-position+codebook")
DUMP: dict | None = None


def _perturbed_inputs(original, eps: float, seed: int):
    """``model_inputs`` as float64, each array times ``1 + eps * N(0, 1)`` (eps 0: unchanged)."""
    def model_inputs(ds, kind, params):
        feats = original(ds, kind, params)
        rng = np.random.default_rng(seed)
        out = []
        for f in feats:
            x = np.asarray(f, dtype=np.float64)
            out.append(x * (1.0 + eps * rng.standard_normal(x.shape)) if eps else x)
        return out
    return model_inputs


def probe(ds, method: str, n: int, params: ModelParams, eps: float, seed: int = 0) -> dict:
    """Train ``method`` on conditions 0..n-1 of ``ds``, test on n, with and without the perturbation."""
    original = experiment.model_inputs
    base, readout = method.split("+") if "+" in method else (method, "linear")
    params = experiment.replace(params, readout=readout)
    preds = []
    try:
        for e in (0.0, eps):
            experiment.model_inputs = _perturbed_inputs(original, e, seed)
            preds.append(run_method(base, ds, tuple(range(n)), n, params, seed=0, use_cache=False))
    finally:
        experiment.model_inputs = original
    a, b = preds
    if DUMP is not None:  # the unperturbed answers, to compare runs under other kernels (--dump)
        DUMP[f"{method} n={n}"] = a.pred
    moved = np.linalg.norm(a.pred - b.pred, axis=1)
    return {"method": method, "n": n, "eps": eps, "mean_error_m": float(a.errors.mean()),
            "mean_error_moved_m": float(abs(b.errors.mean() - a.errors.mean())),
            "median_answer_moved_m": float(np.median(moved)), "max_answer_moved_m": float(moved.max())}


def compare_dumps(a_path: Path, b_path: Path, out: Path | None) -> int:
    """How far the answers of two ``--dump`` runs (e.g. pinned, and the pins off with other
    kernels) are apart, per method: the cross-kernel counterpart of the perturbation above."""
    a, b = np.load(a_path), np.load(b_path)
    lines = [f"Answers of `{a_path.name}` against `{b_path.name}` (`tools/conditioning_probe.py --dump`, then "
             "`--compare-dumps`): the same fits on the same data, the second run under other numeric kernels.", "",
             "| fit | median distance (m) | max distance (m) | bit for bit |", "|---|---|---|---|"]
    for k in sorted(set(a.files) & set(b.files)):
        d = np.linalg.norm(a[k] - b[k], axis=1)
        lines.append(f"| {k} | {np.median(d):.2e} | {d.max():.2e} | {'yes' if np.array_equal(a[k], b[k]) else 'no'} |")
    print("\n".join(lines))
    if out is not None:
        atomic.write_text(out, "\n".join(lines) + "\n")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dataset", default="paper", help="a rendered dataset under data/ (default paper)")
    ap.add_argument("--profile", default="paper", help="whose notebook 06 model parameters to use (default paper)")
    ap.add_argument("--n", type=int, nargs="+", default=[1, 3], help="training conditions (default 1 3)")
    ap.add_argument("--methods", nargs="+", default=list(DEFAULT_METHODS))
    ap.add_argument("--eps", type=float, default=1e-12, help="relative perturbation (default 1e-12)")
    ap.add_argument("--interleave", action="store_true", help="train on even, test on odd frames (ModelParams.interleave)")
    ap.add_argument("--ridge", type=float, default=None,
                    help="the ridge of underdetermined fits (sfaloc.sfa.linear.UNDERDETERMINED_RIDGE; "
                         "0: none, the solver before it had one); default: the package's")
    ap.add_argument("--compare-ridge", action="store_true", help="every method without the ridge, then with the package's")
    ap.add_argument("--dump", type=Path, help="write the unperturbed answers (npz), to compare runs under other kernels")
    ap.add_argument("--json", type=Path, help="also write the rows here")
    ap.add_argument("--out", type=Path, help="also write the Markdown table here (docs/conditioning-*.md)")
    ap.add_argument("--compare-dumps", nargs=2, type=Path, metavar=("A", "B"),
                    help="compare the answers of two --dump files instead of training (Markdown to --out)")
    a = ap.parse_args(argv)
    if a.compare_dumps:
        return compare_dumps(*a.compare_dumps, a.out)
    global DUMP
    if a.dump:
        DUMP = {}
    ds = load_dataset(a.dataset)
    sec = notebook_section(a.profile, "06-incremental")
    params = ModelParams(**{k: v for k, v in sec.items() if k in ModelParams.__dataclass_fields__})
    if a.interleave:
        params = experiment.replace(params, interleave=True)
    import sfaloc.sfa.linear as linear

    rows, lines = [], []
    ridges = [None] if a.ridge is None else [a.ridge]
    if a.compare_ridge:
        ridges = [0.0, linear.UNDERDETERMINED_RIDGE]
    default_ridge = linear.UNDERDETERMINED_RIDGE

    def say(text):
        print(text, flush=True)
        lines.append(text)

    say(f"| ridge | method | n | mean error (m) | mean error moved (m) | median answer moved (m) | max answer moved (m) |")
    say("|---|---|---|---|---|---|---|")
    for ridge in ridges:
        linear.UNDERDETERMINED_RIDGE = default_ridge if ridge is None else ridge
        for n in a.n:
            for m in a.methods:
                r = {**probe(ds, m, n, params, a.eps), "ridge": linear.UNDERDETERMINED_RIDGE}
                rows.append(r)
                say(f"| {r['ridge']:g} | {m} | {n} | {r['mean_error_m']:.3f} | {r['mean_error_moved_m']:.2e} | "
                    f"{r['median_answer_moved_m']:.2e} | {r['max_answer_moved_m']:.2e} |")
    linear.UNDERDETERMINED_RIDGE = default_ridge
    if a.dump:
        atomic.write_npz(a.dump, **{k.replace(" ", "_").replace("=", ""): v for k, v in DUMP.items()})
    if a.json:
        atomic.write_json(a.json, {"dataset": a.dataset, "eps": a.eps, "interleave": a.interleave, "rows": rows})
    if a.out:
        head = (f"Measured by `tools/conditioning_probe.py` on dataset `{a.dataset}` (profile `{a.profile}`'s "
                f"notebook 06 parameters{', interleaved frames' if a.interleave else ''}): each method trained on "
                f"conditions 0 .. n-1 and tested on n, once on the features and once on the features times "
                f"1 + {a.eps:g} N(0, 1); ridge 0 is the solver without the regularisation of underdetermined "
                "fits, the other the package's.")
        atomic.write_text(a.out, head + "\n\n" + "\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
