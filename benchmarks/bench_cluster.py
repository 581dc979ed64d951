"""Rendering a dataset on a Dask cluster: views per second in-process, with one and with two local
workers, and what N machines would give.

    .venv/bin/python benchmarks/bench_cluster.py [--views 24] [--json build/bench/cluster.json]

Renders one small paper-resolution dataset (2 recordings x ``--views`` views at 300 px and the
paper profile's spp) three ways, each into a fresh temporary folder, and checks that the three
are byte-identical:

* in this process, Blender with 2 threads (the default of ``python -m sfaloc.world.dataset``);
* ``--workers 1``: a LocalCluster of one worker process, Blender with 2 threads;
* ``--workers 2``: two worker processes, Blender with 1 thread each.

Each way renders the dataset twice, with ``--views`` and with ``--views-small`` views per
recording: the whole command's time (cluster start, scene build and first-render set-up in each
worker, the render, the assembly) and, from the difference, the views per second once running,
which is what the paper's 2 790 views see. It then measures
what the model of N machines needs: the client's work per view (checksum, PNG write, journal),
the bytes a view sends back, and the scheduler's cost per task (empty tasks on the local
cluster), and prints the views per second the model predicts for N machines, each as fast as
this one with one worker.
"""
from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
from pathlib import Path

# sfaloc before numpy: its import pins the numeric kernels (sfaloc.numerics), which numpy reads
# when it loads (bench_sfa.py says more)
from sfaloc import atomic

import numpy as np  # noqa: E402

from sfaloc.world.dataset import DatasetSpec, generate_dataset, profile_spec
from sfaloc.world.dataset.views import BLOCK
from sfaloc.world.dataset.generate import store_view

NETWORK_BYTES_S = 125e6  # the model's network: 1 Gbit/s to the client, our assumption (stated in the output)


def _files(folder: Path) -> dict:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def _client_s_per_view(folder: Path, n: int) -> float:
    """The client's work per view when a worker sends the PNG back: checksum, atomic write, journal."""
    pngs = sorted((folder / "omni" / "c00").glob("f*.png"))[:n]
    data = [p.read_bytes() for p in pngs]
    with tempfile.TemporaryDirectory() as tmp:
        target = Path(tmp)
        t0 = time.perf_counter()
        for f, d in enumerate(data):
            store_view(target, f, d)
        return (time.perf_counter() - t0) / len(data)


def _scheduler_s_per_task(n: int = 200) -> float:
    import distributed

    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0") as cl, \
            distributed.Client(cl) as client:
        client.gather(client.map(abs, range(20), pure=False))  # warm-up
        t0 = time.perf_counter()
        client.gather(client.map(abs, range(n), pure=False))
        return (time.perf_counter() - t0) / n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--views", type=int, default=24, help="views per recording (2 recordings)")
    ap.add_argument("--views-small", type=int, default=4, help="views per recording of the second, small render")
    ap.add_argument("--json", help="also write the figures to this JSON file (make bench: build/bench/cluster.json)")
    a = ap.parse_args()
    paper = profile_spec("paper")[1]
    spec = DatasetSpec(seed=0, n_conditions=2, n_poses=a.views, resolution=paper.resolution, spp=paper.spp)
    n_views = spec.n_conditions * spec.n_poses
    print(f"load average at start: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; {n_views} views at "
          f"{spec.resolution} px, {spec.spp} spp, tasks of {BLOCK} views", flush=True)
    ways = [("in-process, 2 threads", dict(threads=2)),
            ("1 local worker, 2 threads", dict(workers=1, threads=2)),
            ("2 local workers, 1 thread each", dict(workers=2, threads=1))]
    runs, files = [], []
    small = DatasetSpec(**{**spec.to_dict(), "n_poses": a.views_small})
    n_small = small.n_conditions * small.n_poses
    root = Path(tempfile.mkdtemp(prefix="bench-cluster-"))
    try:
        for i, (name, kw) in enumerate(ways):
            walls = []
            for j, s in enumerate((spec, small)):
                t0 = time.perf_counter()
                path = generate_dataset("bench", s, root=root / f"{i}-{j}", show_progress=False, **kw)
                walls.append(time.perf_counter() - t0)
                if j == 0:
                    files.append(_files(path))
            running = (n_views - n_small) / (walls[0] - walls[1])
            start = walls[1] - n_small / running
            runs.append({"way": name, **kw, "wall_s": walls[0], "views_per_s": running, "start_up_s": start})
            print(f"  {name:<34}{walls[0]:>7.1f} s for {n_views} views; once running {running:.2f} views/s, "
                  f"start-up {start:.1f} s", flush=True)
        identical = all(f == files[0] for f in files[1:])
        sizes = [len(v) for k, v in files[0].items() if k.startswith("omni/") and k.endswith(".png")]
        client_s = _client_s_per_view(root / "0-0" / "bench", min(20, spec.n_poses))
    finally:
        shutil.rmtree(root, ignore_errors=True)
    task_s = _scheduler_s_per_task()
    png_bytes = float(np.mean(sizes))
    one = runs[1]["views_per_s"]
    ratio = runs[2]["views_per_s"] / runs[1]["views_per_s"]
    print(f"the three renders byte-identical: {identical}; views/s once running, 2 workers / 1 worker: x{ratio:.2f}")
    print(f"per view: {png_bytes / 1e3:.0f} kB of PNG sent back, {1e3 * client_s:.1f} ms of client work; "
          f"{1e3 * task_s:.1f} ms of scheduling per task ({BLOCK} views)")
    limit = min(1 / client_s, NETWORK_BYTES_S / png_bytes)
    model = [{"machines": n, "views_per_s": min(n * one, limit)} for n in (1, 2, 4, 8, 16, 32, 64)]
    print(f"model, N machines each rendering {one:.2f} views/s (one worker, as here), the client limited to "
          f"{limit:.0f} views/s (its work per view, or {NETWORK_BYTES_S / 1e6:.0f} MB/s of network): "
          + ", ".join(f"N={m['machines']}: {m['views_per_s']:.1f}" for m in model) + " views/s")
    if a.json:
        atomic.write_json(a.json, {
            "date": time.strftime("%Y-%m-%d"), "n_views": n_views, "resolution": spec.resolution, "spp": spec.spp,
            "block": BLOCK, "n_views_small": n_small, "runs": runs, "identical": identical, "two_over_one": ratio, "png_bytes": png_bytes,
            "client_s_per_view": client_s, "scheduler_s_per_task": task_s, "network_bytes_s": NETWORK_BYTES_S,
            "client_limit_views_per_s": limit, "model": model})
        print(f"results -> {a.json}")


if __name__ == "__main__":
    main()
