"""Rendering and unwrapping throughput, and whether the paper-profile spp is good enough.

    .venv/bin/python benchmarks/bench_render.py [--frames 4] [--spp 4 6 8] [--threads 2]

Prints, side by side in one run:

* rendering time per frame (wall, and CPU time / threads, which is less sensitive to other
  processes on a shared machine) for the quick setting (150 px, 2 and 4 spp) and the paper
  setting (300 px, each ``--spp``), Cycles on the CPU with ``--threads`` threads;
* unwrap time per frame (300 px -> 600 x 60);
* the Fourier-magnitude distance check for each paper spp, on the Fourier model's 450 features
  (:func:`sfaloc.localization.fourier.fourier_features` of the grey panorama): the distance
  between one place seen at two headings (should be ~0: orientation invariance, only render noise
  and resampling) versus two places 0.5 m apart (should be several times larger).
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np

from sfaloc import atomic
from sfaloc.world.conditions import Condition
from sfaloc.localization.fourier import fourier_features
from sfaloc.world.render import Renderer
from sfaloc.world.scene import make_scene
from sfaloc.world.unwrap import make_unwrap_maps, to_grey, unwrap

PLACES = [(0.0, 0.0), (3.0, -2.0), (-4.5, 4.0), (5.0, 5.5)]  # where the distance check looks
HEADINGS = (0.3, 2.2)  # radians: the same place at two headings
STEP = 0.5  # m between the two places
SEED, CAMERA_HEIGHT = 0, 0.4  # Cycles seed and camera height (m) of the paper's dataset


def features(pano_rgb: np.ndarray) -> np.ndarray:
    """The Fourier model's 450 features of a colour panorama, grey first as in the dataset."""
    return fourier_features(to_grey(pano_rgb))[0]


def time_renders(r: Renderer, frames: int, threads: int) -> tuple[float, float]:
    r.render_view(0.0, 0.0, 0.0)  # warm-up: scene sync, shader compile
    t0, c0 = time.perf_counter(), time.process_time()
    for i in range(frames):
        r.render_view(0.3 * i - 2.0, 0.2 * i, 0.7 * i)
    wall = (time.perf_counter() - t0) / frames
    cpu = (time.process_time() - c0) / frames / threads
    return wall, cpu


def distance_check(r: Renderer, maps) -> tuple[float, float]:
    same, near = [], []
    for x, y in PLACES:
        f = [features(unwrap(r.render_view(x, y, h), maps)) for h in HEADINGS]
        g = features(unwrap(r.render_view(x + STEP, y, HEADINGS[0]), maps))
        same.append(np.linalg.norm(f[0] - f[1]))
        near.append(np.linalg.norm(f[0] - g))
    return float(np.mean(same)), float(np.mean(near))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=4, help="timed frames per setting")
    ap.add_argument("--spp", type=int, nargs="+", default=[4, 6, 8], help="paper-setting spp to compare (include params/paper.yaml's spp: make readme reports it)")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--no-check", action="store_true", help="skip the Fourier distance check")
    ap.add_argument("--json", help="also write the figures to this JSON file (make bench: build/bench/render.json)")
    a = ap.parse_args()

    scene = make_scene(0)
    cond = Condition(light_energy=5.0, light_y=-4.0, red=0.8)
    print(f"load average at start: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; "
          f"threads={a.threads}, frames={a.frames}")
    print(f"{'setting':<22}{'s/frame (wall)':>16}{'frames/s':>10}{'s/frame (cpu/threads)':>24}")
    settings = [("quick 150px", 150, 2), ("quick 150px", 150, 4)] + [("paper 300px", 300, s) for s in a.spp]
    checks, renders = {}, []
    for name, res, spp in settings:
        with Renderer(scene, resolution=res, spp=spp, threads=a.threads, seed=SEED,
                      camera_height=CAMERA_HEIGHT) as r:
            r.apply_condition(cond)
            wall, cpu = time_renders(r, a.frames, a.threads)
            print(f"{name + f' {spp} spp':<22}{wall:>16.3f}{1 / wall:>10.2f}{cpu:>24.3f}", flush=True)
            renders.append({"resolution": res, "spp": spp, "wall_s_per_frame": wall, "cpu_s_per_frame": cpu})
            if res == 300 and not a.no_check:
                checks[spp] = distance_check(r, make_unwrap_maps(300))

    maps = make_unwrap_maps(300)
    img = np.random.default_rng(0).integers(0, 256, (300, 300, 3), dtype=np.uint8)
    unwrap(img, maps)
    n = 500
    t0 = time.perf_counter()
    for _ in range(n):
        unwrap(img, maps)
    t_unwrap = (time.perf_counter() - t0) / n
    t0 = time.perf_counter()
    for _ in range(n):
        features(unwrap(img, maps))
    t_feat = (time.perf_counter() - t0) / n
    print(f"unwrap 300px -> 600x60 RGB: {t_unwrap * 1e3:.3f} ms/frame; "
          f"+ grey, 300x30, |rfft|[:15]: {t_feat * 1e3:.3f} ms/frame")

    if checks:
        print(f"Fourier distance check ({len(PLACES)} places, headings {HEADINGS} rad, neighbour "
              f"{STEP} m away; mean Euclidean distance of the 450 features):")
        for spp, (same, near) in checks.items():
            print(f"  {spp:>3} spp: same place, two headings {same:8.1f} | two places {STEP} m apart "
                  f"{near:8.1f} | ratio {near / same:5.1f}")
    if a.json:
        atomic.write_json(a.json, {
            "date": time.strftime("%Y-%m-%d"), "threads": a.threads, "frames": a.frames, "renders": renders,
            "unwrap_ms": 1e3 * t_unwrap, "unwrap_features_ms": 1e3 * t_feat,
            "distance_check": [{"spp": spp, "same_place": same, "neighbour": near} for spp, (same, near) in checks.items()]})
        print(f"results -> {a.json}")


if __name__ == "__main__":
    main()
