"""Which numeric settings change an SFA fit, and do the project's pins hold? Measured, not guessed.

    .venv/bin/python tools/numerics_probe.py fit        one representative fit: SHA-256 of its outputs
    .venv/bin/python tools/numerics_probe.py sources    the fit under many environments, native and pinned

``fit`` trains, on seeded synthetic data of the experiment's sizes, the three kinds of model the
results come from and prints one JSON line: the SHA-256 of each model's outputs (bytes), the
numeric configuration it ran with (:func:`sfaloc.numerics.describe`) and the fit's seconds:

* linear SFA 450 -> 20 and the paper's two-step SFA (linear 450 -> 20, quadratic 20 -> 8) on
  9 x 279 samples of 450 correlated non-negative features (the Fourier model's input: a slow
  2-D position seen through smooth non-linear maps, plus a fast distractor and noise);
* a small hierarchical network (3 layers) on 9 x 60 grey 12 x 96 panoramas of a wrapped world;
* unwrap / grey / resize of one seeded colour image by OpenCV (what the features are made from).

``sources`` runs ``fit`` in fresh processes: first with the pins off (``SFALOC_NUMERICS=native``)
under other BLAS kernel families, thread counts and numpy SIMD levels, to show which of them
change bits; then with the pins on under the same user environments, which must all give the
bytes of the pinned default. It prints a Markdown table (docs/numerics.md quotes one) and the
paired time of the fit with and without the pins. Exit 1 if a pinned run differs.
"""
from __future__ import annotations

import sfaloc  # first: pins the numeric configuration before numpy loads (sfaloc.numerics)

import argparse
import hashlib
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _fourier_like(rng, n_chunks=9, n=279, d=450):
    """``n_chunks`` sequences (n, d): a slow 2-D loop position through smooth maps, a fast
    per-frame distractor (the condition), noise; non-negative like Fourier magnitudes."""
    import numpy as np

    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    pos = np.stack([np.cos(t), np.sin(2 * t)], 1)
    freqs = rng.normal(0, 1.5, (2, d))
    phase = rng.uniform(0, 2 * np.pi, d)
    gain = rng.gamma(2.0, 1.0, d)
    chunks = []
    for _ in range(n_chunks):
        fast = rng.standard_normal((n, 1)) * rng.uniform(0.2, 1.0, d)
        x = gain * (1.2 + np.sin(pos @ freqs + phase)) + 0.3 * fast + 0.05 * rng.standard_normal((n, d))
        chunks.append(np.abs(x))
    return chunks


def _panoramas(rng, n_chunks=9, n=60, h=12, w=96):
    import numpy as np
    from scipy.ndimage import gaussian_filter

    world = gaussian_filter(rng.standard_normal((h, 400)), 2.0, mode="wrap")
    s = np.sin(np.linspace(0, np.pi, n))
    off = np.round(s * 300).astype(int)
    base = np.stack([np.roll(world, -o, axis=1)[:, :w] for o in off])
    return [np.clip((base + 0.3 * rng.standard_normal((n, 1, 1))) * 40 + 128, 0, 255).astype(np.uint8)
            for _ in range(n_chunks)]


def fit() -> dict:
    """One representative fit of each kind; the SHA-256 of every output (bytes) and the time."""
    import numpy as np

    from sfaloc.numerics import describe
    from sfaloc.sfa import LinearSFA, TwoStepSFA
    from sfaloc.sfa.hierarchy import HierarchicalSFA, HierarchyConfig
    from sfaloc.world.unwrap import make_unwrap_maps, to_grey, unwrap

    def digest(a):
        return hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()[:16]

    rng = np.random.default_rng(2019)
    chunks = _fourier_like(rng)
    pans = _panoramas(rng)
    omni = rng.integers(0, 256, (120, 120, 3), dtype=np.uint8)
    t0 = time.perf_counter()
    out = {"linear": digest(LinearSFA(20).fit(chunks).transform(chunks[0])),
           "two_step": digest(TwoStepSFA(20, 8).fit(chunks).transform(chunks[0]))}
    cfg = HierarchyConfig(image_shape=(12, 96), fields=((4, 16), (3, 4), (2, 3)), strides=((2, 8), (2, 4), (2, 3)),
                          hidden_dim=8, node_dim=8, output_dim=4)
    out["hierarchical"] = digest(HierarchicalSFA(cfg, seed=0).fit(pans).transform(pans[0]))
    seconds = time.perf_counter() - t0
    pano = unwrap(to_grey(omni), make_unwrap_maps(120, pano_width=240, pano_height=24))
    import cv2

    out["opencv"] = digest(np.concatenate([pano.ravel(), cv2.resize(pano, (120, 12), interpolation=cv2.INTER_AREA).ravel()]))
    return {"outputs": out, "seconds": seconds, "config": describe()}


#: (label, the user's environment) for ``sources``: kernel families, thread counts, SIMD levels.
USER_ENVS = [
    ("default", {}),
    ("Haswell kernels", {"OPENBLAS_CORETYPE": "Haswell"}),
    ("Sandybridge kernels", {"OPENBLAS_CORETYPE": "Sandybridge"}),
    ("Zen kernels", {"OPENBLAS_CORETYPE": "Zen"}),
    ("1 BLAS thread", {"OPENBLAS_NUM_THREADS": "1"}),
    ("2 BLAS threads", {"OPENBLAS_NUM_THREADS": "2"}),
    ("L2 size 512 KiB", {"OPENBLAS_L2_SIZE": "524288"}),
    ("numpy without AVX2/FMA3", {"NPY_DISABLE_CPU_FEATURES": "AVX2 FMA3"}),
    ("Sandybridge, 1 thread, no AVX2", {"OPENBLAS_CORETYPE": "Sandybridge", "OPENBLAS_NUM_THREADS": "1",
                                        "NPY_DISABLE_CPU_FEATURES": "AVX2 FMA3 AVX512F"}),
]
#: variables that decide the kernels: removed from the inherited environment before each run
CONTROLLED = ("OPENBLAS_CORETYPE", "OPENBLAS_NUM_THREADS", "OPENBLAS_L2_SIZE", "OMP_NUM_THREADS",
              "MKL_NUM_THREADS", "NPY_DISABLE_CPU_FEATURES", "SFALOC_NUMERICS", "SFALOC_NUMERICS_NOTE_SHOWN")


def run_fit(user_env: dict, native: bool) -> dict:
    """``fit`` in a fresh process under ``user_env`` (pins off if ``native``)."""
    env = {k: v for k, v in os.environ.items() if k not in CONTROLLED}
    env.update(user_env)
    if native:
        env["SFALOC_NUMERICS"] = "native"
    env["SFALOC_NUMERICS_NOTE_SHOWN"] = "1"
    proc = subprocess.run([sys.executable, str(Path(__file__).resolve()), "fit"], env=env, capture_output=True,
                          text=True, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"fit under {user_env} failed:\n{proc.stderr[-2000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def sources(repeats: int = 3, out: Path | None = None) -> int:
    kinds = ["linear", "two_step", "hierarchical", "opencv"]
    lines = []

    def say(text=""):
        print(text)
        lines.append(text)

    rows, ref = [], {}
    for native in (True, False):
        for label, user in USER_ENVS:
            r = run_fit(user, native)
            key = "native" if native else "pinned"
            ref.setdefault(key, r["outputs"])
            same = {k: r["outputs"][k] == ref[key][k] for k in kinds}
            blas = ", ".join(f"{b['library'].split('-')[0]} {b['coretype']}/{b['threads']}t" for b in r["config"]["blas"])
            rows.append((key, label, blas, "AVX2" in r["config"]["numpy_simd"], same))
    first = run_fit({}, False)["config"]
    say(f"Measured by `tools/numerics_probe.py sources` on {first['cpu']} ({first['platform']}, numpy "
        f"{first['numpy']}, scipy {first['scipy']}): the fit's outputs compared with those of the default "
        "environment, pins off (native) and on (pinned).")
    say()
    say("| pins | user's environment | BLAS kernels / threads (each library) | numpy AVX2 loops | "
        + " | ".join(f"{k} = default" for k in kinds) + " |")
    say("|---|---|---|---|" + "---|" * len(kinds))
    for key, label, blas, avx2, same in rows:
        say(f"| {key} | {label} | {blas} | {'yes' if avx2 else 'no'} | "
            + " | ".join("same" if same[k] else "**differs**" for k in kinds) + " |")
    # paired time of the fit: pinned vs native (default environment), alternately
    t = {"native": [], "pinned": []}
    for _ in range(repeats):
        for key in ("native", "pinned"):
            t[key].append(run_fit({}, key == "native")["seconds"])
    med = {k: sorted(v)[len(v) // 2] for k, v in t.items()}
    say()
    say(f"The fit's time, median of {repeats} paired runs: native {med['native']:.2f} s, pinned {med['pinned']:.2f} s "
        f"(pinned / native = {med['pinned'] / med['native']:.2f}).")
    if out is not None:
        from sfaloc import atomic

        atomic.write_text(out, "\n".join(lines) + "\n")
    bad = [r for r in rows if r[0] == "pinned" and not all(r[4].values())]
    if bad:
        print(f"error: {len(bad)} pinned run(s) differ from the pinned default", file=sys.stderr)
        return 1
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", choices=("fit", "sources"))
    ap.add_argument("--repeats", type=int, default=3, help="paired timing runs for sources (default 3)")
    ap.add_argument("--out", type=Path, help="sources: also write the Markdown here (docs/numerics-sources.md)")
    a = ap.parse_args(argv)
    if a.what == "fit":
        print(json.dumps(fit(), sort_keys=True))
        return 0
    return sources(a.repeats, a.out)


if __name__ == "__main__":
    sys.exit(main())
