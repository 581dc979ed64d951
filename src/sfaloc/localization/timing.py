"""Training and per-frame execution time of both models (paper Sec. V's ARM argument).

    python -m sfaloc.localization.timing --dataset quick --threads 1 --n-train 2 --frames 20

Runs in its own process because the BLAS thread count is fixed when numpy loads:
:func:`measure_in_subprocess` starts this module with ``OPENBLAS_NUM_THREADS`` (and friends)
set, so that single-threaded and 2-thread figures come from the same code side by side.
Prints one JSON object (its last line): training seconds of each model, the median per-frame
seconds of each localization stage (unwrap / features / SFA / regression) on omnidirectional
images in memory, and for the Fourier model how far its robot path's positions are from the
experiment's on the whole test recording (:func:`sfaloc.localization.localizer.prediction_agreement`).
For the Fourier model the robot path (``stages``) and the composition of the library's per-frame
functions it replaces (``stages_reference``, :meth:`~sfaloc.localization.localizer.Localizer.reference_stages`)
are timed in alternating rounds in the same process, so their ratio is measured side by side;
``reference_agreement`` says how far apart their positions are. A table of both goes before the JSON.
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

    from sfaloc.world.dataset import load_dataset
    from sfaloc.localization.experiment import ModelParams, run_method
    from sfaloc.localization.localizer import make_localizer, prediction_agreement
    from sfaloc.localization.regression import fit_regression

    threads = int(os.environ.get("OPENBLAS_NUM_THREADS", "0") or 0)
    if threads:
        cv2.setNumThreads(threads)
    ds = load_dataset(dataset)
    if not 1 <= n_train < len(ds.recordings):
        raise ValueError(f"n_train must be in 1..{len(ds.recordings) - 1} for dataset {dataset}, got {n_train}")
    p = ModelParams()
    train, test = tuple(range(n_train)), ds.recordings[n_train]
    omni = [test.omni(f) for f in np.linspace(0, len(test) - 1, min(frames, len(test))).astype(int)]
    out = {"threads": threads or None, "n_train": n_train, "frames": len(omni), "omni_size": int(omni[0].shape[0])}
    kinds = ("fourier", "hierarchical") if hierarchical else ("fourier",)
    for kind in kinds:
        # The experiment's own training path (no cache: the training time is what is measured).
        res = run_method(f"{kind}-position", ds, train, test.index, params=p, seed=seed, use_cache=False)
        reg = fit_regression(res.train_outputs, res.train_positions)
        loc = make_localizer(kind, res.model, reg, out["omni_size"], p.n_rows, p.n_coeffs)
        if kind == "fourier":
            out[kind] = {"train_s": res.seconds, **time_both_paths(loc, omni, max(repeats, FOURIER_ROUNDS))}
            # its robot path samples the features' grid directly: how close is it to the experiment?
            test_omni = [test.omni(f) for f in range(len(test))]
            pred = loc.localize_many(test_omni)
            out[kind]["agreement"] = prediction_agreement(pred, res.pred, res.true)
            ref = np.array([dict(loc.reference_stages(o))["regression"] for o in test_omni])
            out[kind]["reference_agreement"] = {"max_diff_m": float(np.abs(pred - ref).max()), "frames": len(test_omni)}
            out[kind]["unwrap_floor"] = unwrap_floor(loc, omni)
        else:  # much slower per image: timed on a quarter of the images once
            out[kind] = {"train_s": res.seconds, "stages": loc.time_stages(omni[: max(3, len(omni) // 4)], 1)}
        out["n_train_images"] = int(len(res.train_positions))
    return out


#: Rounds of the Fourier model's timing (each: every image once on each path); cheap, and more
#: rounds steady the ratio on a machine shared with other work.
FOURIER_ROUNDS = 10


def time_both_paths(loc, omni_images, rounds: int) -> dict:
    """Median seconds per image of each stage of ``loc``'s path and of its reference path.

    ``rounds`` alternating rounds (the robot path over every image, then the reference path),
    each giving a per-stage median; returns the medians over the rounds as ``stages`` and
    ``stages_reference`` (dicts of :attr:`~sfaloc.localization.localizer.Localizer.STAGES` and
    ``total``), the median over the rounds of their totals' ratio (``ratio_to_reference``) and
    ``rounds``.
    """
    fast, ref = [], []
    for _ in range(int(rounds)):
        fast.append(loc.time_stages(omni_images, 1))
        ref.append(loc.time_stages(omni_images, 1, reference=True))

    def median(runs):
        return {k: float(np.median([r[k] for r in runs])) for k in runs[0]}

    return {"stages": median(fast), "stages_reference": median(ref), "rounds": int(rounds),
            "ratio_to_reference": float(np.median([f["total"] / r["total"] for f, r in zip(fast, ref)]))}


#: Bytes of frames cycled through to time a frame that is in no cache: more than any last-level
#: cache this code has met (32 MiB here), so each frame comes from memory, as a camera's does.
COLD_BYTES = 96 * 2**20


def unwrap_floor(loc, omni_images, rounds: int = 5) -> dict:
    """What the Fourier robot path's unwrap stage costs at least, as it is built, each part timed alone.

    The stage reads a fresh frame (a camera's is in no cache) and remaps its colour into the
    300 x 30 grid, then converts the 9 000 samples to grey. Timed here, medians of ``rounds``
    rounds: ``read_s``, reading one (R, R, 3) frame from memory in address order (copies of
    ``omni_images`` that together exceed :data:`COLD_BYTES`); ``remap_hot_s``, the colour remap of
    a frame already in cache; ``grey_hot_s``, the grey conversion of the samples; ``floor_s``, their
    sum: no unwrap on OpenCV's colour remap goes below it on this machine; and ``stage_cold_s``,
    the path's own unwrap stage on those frames from memory.
    """
    from sfaloc.localization.localizer import _prefetch

    fr = loc._frame  # the path's own buffers and parts (localizer._FourierFrame)
    n_copies = -(-COLD_BYTES // omni_images[0].nbytes)
    frames = [omni_images[i % len(omni_images)].copy() for i in range(n_copies)]

    def median_s(fn, imgs):
        ts = []
        for img in imgs:
            t = time.perf_counter()
            fn(img)
            ts.append(time.perf_counter() - t)
        return float(np.median(ts))

    def stage(img):
        next(iter(fr.stages(img)))  # the generator's first stage: the unwrap

    hot = [frames[0]] * 200
    parts = {"read_s": [], "remap_hot_s": [], "grey_hot_s": [], "stage_cold_s": []}
    for _ in range(int(rounds)):
        parts["read_s"].append(median_s(_prefetch, frames))
        parts["remap_hot_s"].append(median_s(fr.remap, hot))
        parts["grey_hot_s"].append(median_s(lambda img: fr.to_grey(), hot))
        parts["stage_cold_s"].append(median_s(stage, frames))
    out = {k: float(np.median(v)) for k, v in parts.items()}
    out["floor_s"] = out["read_s"] + out["remap_hot_s"] + out["grey_hot_s"]
    out["cold_frames"] = n_copies
    return out


def stage_table(res: dict) -> str:
    """The Fourier model's stage times of :func:`measure`'s result, both paths, in microseconds."""
    f = res["fourier"]
    names = list(f["stages"])
    lines = [f"{'us per frame':<28}" + "".join(f"{k:>12}" for k in names)]
    for label, key in (("robot path", "stages"), ("reference (library calls)", "stages_reference")):
        lines.append(f"{label:<28}" + "".join(f"{1e6 * f[key][k]:>12.1f}" for k in names))
    lines.append(f"robot path / reference: x{f['ratio_to_reference']:.2f} (median of {f['rounds']} alternating "
                 f"rounds, {res['frames']} frames, {res['threads'] or 'default'} thread(s)); positions at most "
                 f"{f['reference_agreement']['max_diff_m']:.1e} m apart on {f['reference_agreement']['frames']} test images")
    if f.get("unwrap_floor"):
        lines.append(floor_line(f["unwrap_floor"]))
    return "\n".join(lines)


def floor_line(fl: dict, sep: str = " ") -> str:
    """:func:`unwrap_floor`'s result in words (microseconds): the stage, its floor, the floor's
    three parts; ``sep`` between those (notebook 07 breaks them onto lines of their own)."""
    return (f"unwrap stage {1e6 * fl['stage_cold_s']:.1f} us on frames from memory;{sep}its floor on OpenCV's "
            f"colour remap {1e6 * fl['floor_s']:.1f} us ={sep}reading the frame {1e6 * fl['read_s']:.1f} + the remap "
            f"with the frame in cache {1e6 * fl['remap_hot_s']:.1f} + grey {1e6 * fl['grey_hot_s']:.1f} us "
            f"({fl['cold_frames']} frames cycled)")


def measure_in_subprocess(dataset: str, threads: int, n_train: int, frames: int, hierarchical: bool = True) -> dict:
    """:func:`measure` in a fresh process limited to ``threads`` BLAS/OpenCV threads."""
    env = dict(os.environ)
    for v in THREAD_VARS:
        env[v] = str(threads)
    # Times, not results: the thread count asked for, on the machine's own BLAS kernels (the
    # numeric pins, sfaloc.numerics, would hold every process at one thread); nothing this
    # process returns is a localization result.
    env["SFALOC_NUMERICS"] = "native"
    env["SFALOC_NUMERICS_NOTE_SHOWN"] = "1"
    cmd = [sys.executable, "-m", "sfaloc.localization.timing", "--dataset", dataset, "--n-train", str(n_train),
           "--frames", str(frames)] + ([] if hierarchical else ["--no-hierarchical"])
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"timing run with {threads} thread(s) failed:\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m sfaloc.localization.timing", description=__doc__.split("\n\n")[0])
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
    print(stage_table(res))
    print(json.dumps(res))
    return 0


if __name__ == "__main__":
    sys.exit(main())
