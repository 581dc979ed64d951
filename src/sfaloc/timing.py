"""Training and per-frame execution time of both models (paper Sec. V's ARM argument).

    python -m sfaloc.timing --dataset quick --threads 1 --n-train 2 --frames 20

Runs in its own process because the BLAS thread count is fixed when numpy loads:
:func:`measure_in_subprocess` starts this module with ``OPENBLAS_NUM_THREADS`` (and friends)
set, so that single-threaded and 2-thread figures come from the same code side by side.
Prints one JSON object: training seconds of each model and the median per-frame seconds of each
localization stage (unwrap / features / SFA / regression) on omnidirectional images in memory.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

THREAD_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def measure(dataset: str, n_train: int, frames: int, repeats: int = 3, seed: int = 0,
            hierarchical: bool = True) -> dict:
    """Train both models on the first ``n_train`` recordings (position-ordered) and time them."""
    import cv2

    from .dataset import load_dataset
    from .experiment import ModelParams
    from .fourier import fourier_features
    from .pipeline import make_localizer
    from .regression import fit_regression
    from .reorder import build_sequence, gather
    from .sfa import TwoStepSFA

    threads = int(os.environ.get("OPENBLAS_NUM_THREADS", "0") or 0)
    if threads:
        cv2.setNumThreads(threads)
    ds = load_dataset(dataset)
    if not 1 <= n_train < len(ds.recordings):
        raise ValueError(f"n_train must be in 1..{len(ds.recordings) - 1} for dataset {dataset}, got {n_train}")
    p = ModelParams()
    train = ds.recordings[:n_train]
    test = ds.recordings[n_train]
    seq = build_sequence([r.odometry[:, :2] for r in train], "position", tolerance=p.tolerance)
    pos = np.concatenate(gather(seq, [r.poses[:, :2] for r in train]))
    omni = [test.omni(f) for f in np.linspace(0, len(test) - 1, min(frames, len(test))).astype(int)]
    out = {"threads": threads or None, "n_train": n_train, "n_train_images": int(len(pos)), "frames": len(omni),
           "omni_size": int(omni[0].shape[0])}

    t0 = time.perf_counter()
    feats = gather(seq, [fourier_features(r.panoramas) for r in train])
    t_feat = time.perf_counter() - t0
    t0 = time.perf_counter()
    model = TwoStepSFA(p.linear_dim, p.output_dim).fit(feats)
    t_fit = time.perf_counter() - t0
    reg = fit_regression(np.concatenate([model.transform(c) for c in feats]), pos)
    loc = make_localizer("fourier", model, reg, out["omni_size"])
    out["fourier"] = {"train_s": t_fit, "train_features_s": t_feat, "stages": loc.time_stages(omni, repeats)}

    if hierarchical:
        from .hierarchy import HierarchicalSFA, HierarchyConfig

        raw = gather(seq, [r.panoramas for r in train])
        t0 = time.perf_counter()
        hmodel = HierarchicalSFA(HierarchyConfig(output_dim=p.output_dim, noise_std=p.hier_noise), seed=seed).fit(raw)
        t_fit = time.perf_counter() - t0
        hreg = fit_regression(np.concatenate([hmodel.transform(c) for c in raw]), pos)
        hloc = make_localizer("hierarchical", hmodel, hreg, out["omni_size"])
        out["hierarchical"] = {"train_s": t_fit, "stages": hloc.time_stages(omni[: max(3, len(omni) // 4)], 1)}
    return out


def measure_in_subprocess(dataset: str, threads: int, n_train: int, frames: int, hierarchical: bool = True) -> dict:
    """:func:`measure` in a fresh process limited to ``threads`` BLAS/OpenCV threads."""
    env = dict(os.environ)
    for v in THREAD_VARS:
        env[v] = str(threads)
    cmd = [sys.executable, "-m", "sfaloc.timing", "--dataset", dataset, "--n-train", str(n_train),
           "--frames", str(frames)] + ([] if hierarchical else ["--no-hierarchical"])
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"timing run with {threads} thread(s) failed:\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m sfaloc.timing", description=__doc__.split("\n\n")[0])
    ap.add_argument("--dataset", required=True, help="dataset name under data/")
    ap.add_argument("--n-train", type=int, default=2, help="training recordings (position-ordered)")
    ap.add_argument("--frames", type=int, default=20, help="test images to time localization on")
    ap.add_argument("--no-hierarchical", action="store_true", help="time only the Fourier model")
    args = ap.parse_args(argv)
    try:
        res = measure(args.dataset, args.n_train, args.frames, hierarchical=not args.no_hierarchical)
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(json.dumps(res))
    return 0


if __name__ == "__main__":
    sys.exit(main())
