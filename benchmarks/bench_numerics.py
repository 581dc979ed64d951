"""What the numeric pins cost: representative fits of the paper profile, pinned against the machine's
own kernels (SFALOC_NUMERICS=native), in fresh processes, alternately.

    .venv/bin/python benchmarks/bench_numerics.py [--dataset paper] [--repeats 2] [--json build/bench/numerics.json]

Each run trains one method as the experiment does (sfaloc.localization.experiment.run_method, no
cache) on the paper profile's notebook 06 parameters: the Fourier model at the largest n and the
hierarchical network at n = 3 (the fits that take notebook 06's time). Prints the median seconds of
each and the ratio pinned / native, measured side by side in one run.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CASES = [("fourier-position", 9), ("hierarchical-position", 3)]

ONE = """
import sfaloc, sys, time, json
from sfaloc.localization.experiment import ModelParams, run_method
from sfaloc.profiles import notebook_section
from sfaloc.world.dataset import load_dataset
from sfaloc.numerics import effective
ds = load_dataset(sys.argv[1]); method, n = sys.argv[2], int(sys.argv[3])
sec = notebook_section("paper", "06-incremental")
params = ModelParams(**{k: v for k, v in sec.items() if k in ModelParams.__dataclass_fields__})
t = time.perf_counter(); run_method(method, ds, tuple(range(n)), n, params, use_cache=False)
print(json.dumps({"seconds": time.perf_counter() - t, "blas": effective()}))
"""


def once(dataset: str, method: str, n: int, native: bool) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("SFALOC_NUMERICS")}
    env["SFALOC_NUMERICS_NOTE_SHOWN"] = "1"
    if native:
        env["SFALOC_NUMERICS"] = "native"
        for k in ("OPENBLAS_CORETYPE", "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS",
                  "NPY_DISABLE_CPU_FEATURES"):
            env.pop(k, None)
    proc = subprocess.run([sys.executable, "-c", ONE, dataset, method, str(n)], env=env, capture_output=True,
                          text=True, check=False)
    if proc.returncode != 0:
        raise SystemExit(f"error: {method} n={n} failed:\n{proc.stderr[-2000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dataset", default="paper")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--json", type=Path)
    ap.add_argument("--md", type=Path, help="also write the table as Markdown (docs/numerics-cost.md)")
    a = ap.parse_args(argv)
    out = {"date": time.strftime("%Y-%m-%d"), "cases": []}
    lines = []

    def say(text):
        print(text, flush=True)
        lines.append(text)

    say("| fit | native s (median) | pinned s (median) | pinned / native | native kernels |")
    say("|---|---|---|---|---|")
    for method, n in CASES:
        t = {"native": [], "pinned": []}
        kernels = ""
        for _ in range(a.repeats):
            for key in ("native", "pinned"):
                r = once(a.dataset, method, n, key == "native")
                t[key].append(r["seconds"])
                if key == "native":
                    kernels = f"{r['blas']['blas_coretypes']} x {r['blas']['blas_threads']} threads"
        med = {k: statistics.median(v) for k, v in t.items()}
        ratio = med["pinned"] / med["native"]
        out["cases"].append({"method": method, "n": n, "native_s": t["native"], "pinned_s": t["pinned"],
                             "ratio": ratio, "native_kernels": kernels})
        say(f"| {method} n={n} | {med['native']:.1f} | {med['pinned']:.1f} | {ratio:.2f} | {kernels} |")
    from sfaloc import atomic
    from sfaloc.numerics import cpu_model

    if a.json:
        atomic.write_json(a.json, out)
    if a.md:
        head = (f"Measured by `benchmarks/bench_numerics.py` on {cpu_model()} ({a.repeats} paired runs of each fit, "
                "alternately, each in a fresh process; the paper profile's notebook 06 parameters, no cache).")
        atomic.write_text(a.md, head + "\n\n" + "\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
