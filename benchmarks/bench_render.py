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
  and resampling) versus two places 0.5 m apart (should be several times larger);
* where a paper-profile frame's time goes (``--breakdown``): scene sync and render set-up (a
  9 x 9 px render), path tracing, denoising, the PNG round trip through Blender's file, and the
  per-call set-up that rendering a block of views in one call saves;
* candidates for a faster frame, each timed paired against the frame as the dataset renders it
  (a block of views in one call), with the two fidelity measures: the mean absolute difference
  of the 600 x 60 RGB panorama to a high-sample reference render (64 spp, best denoiser; 0..255)
  and the heading-vs-place ratio above; and a third, the spread of a local change (how much of a
  car coming into view reaches the band more than 45 deg away from it). The candidates (render
  only the band the panorama reads, no denoising prefilter, adaptive sampling, 3 spp; and, in
  new renderers since Cycles reads some settings only when it first syncs a scene, 3 spp with
  blue-noise sampling and the fast GI approximation) are tried here and not adopted by the
  dataset unless they keep the measures (docs/performance.md). Beside them, measured the same
  way, the renderer before today's (version 3: the sky sampled as a lamp, the light tree, the
  ground below the band rendered): what version 4 changed;
* a frame's time by weather: overcast and fog, each paired against the clear light.
"""
from __future__ import annotations

import argparse
import contextlib
import math
import os
import time

# sfaloc before numpy: its import pins the numeric kernels (sfaloc.numerics), which numpy reads
# when it loads (bench_sfa.py says more)
from sfaloc import atomic

import numpy as np  # noqa: E402

from sfaloc.world.conditions import Condition
from sfaloc.localization.fourier import fourier_features
from sfaloc.world.dataset import profile_spec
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
    """(wall, cpu / threads) s per frame of ``frames`` views rendered as the dataset renders them:
    in one call (:meth:`Renderer.render_views`)."""
    r.render_view(0.0, 0.0, 0.0)  # warm-up: scene sync, shader compile
    poses = [(0.3 * i - 2.0, 0.2 * i, 0.7 * i) for i in range(frames)]
    t0, c0 = time.perf_counter(), time.process_time()
    r.render_views(poses)
    wall = (time.perf_counter() - t0) / frames
    cpu = (time.process_time() - c0) / frames / threads
    return wall, cpu


def distance_check(r: Renderer, maps) -> tuple[float, float]:
    """(mean feature distance of one place at two headings, of two places STEP apart)."""
    same, near = [], []
    for x, y in PLACES:
        f = [features(unwrap(r.render_view(x, y, h), maps)) for h in HEADINGS]
        g = features(unwrap(r.render_view(x + STEP, y, HEADINGS[0]), maps))
        same.append(np.linalg.norm(f[0] - f[1]))
        near.append(np.linalg.norm(f[0] - g))
    return float(np.mean(same)), float(np.mean(near))


# --- where a frame's time goes, and candidates for a faster one ------------------------------------

BLOCK_POSES = [(0.3 * i - 2.0, 0.2 * i, 0.7 * i) for i in range(6)]  # one block of a recording
BAND_MARGIN_DEG = 5.0  # the band candidate renders the panorama's band plus this on either side
PREVIOUS = "the renderer before today's (version 3: sky a lamp, light tree on, ground rendered)"


def _block_time(r: Renderer) -> float:
    """s per view of a block of views rendered in one call (what the dataset does)."""
    t0 = time.perf_counter()
    r.render_views(BLOCK_POSES)
    return (time.perf_counter() - t0) / len(BLOCK_POSES)


def _single_time(r: Renderer) -> float:
    """s per view of the same views, one render call each (the dataset before blocks)."""
    t0 = time.perf_counter()
    for p in BLOCK_POSES:
        r.render_view(*p)
    return (time.perf_counter() - t0) / len(BLOCK_POSES)


@contextlib.contextmanager
def _cycles(r: Renderer, **settings):
    """Cycles settings changed for the block, put back afterwards."""
    cy = r._sc.cycles
    saved = {k: getattr(cy, k) for k in settings}
    try:
        for k, v in settings.items():
            setattr(cy, k, v)
        yield
    finally:
        for k, v in saved.items():
            setattr(cy, k, v)


def _sky_shell(r: Renderer):
    """The band candidate: today's renderer already holds out the ground below the band
    (``sfaloc.world.render.cameras.make_ground_shell``); a second holdout shell of the same
    kind covers the sky above the panorama's top elevation plus BAND_MARGIN_DEG, so that only
    the band is path-traced. Hidden until used."""
    from sfaloc.world.render import make_holdout_shell
    from sfaloc.world.unwrap import ELEV_TOP_DEG

    ob = make_holdout_shell(r._bpy, r._sc, r._cam, "sky_shell", ELEV_TOP_DEG + BAND_MARGIN_DEG, 89.9, rings=16)
    ob.hide_render = True
    return ob


@contextlib.contextmanager
def _shown(ob):
    ob.hide_render = False
    try:
        yield
    finally:
        ob.hide_render = True


def breakdown(r: Renderer, rounds: int = 2) -> dict:
    """Where a frame's time goes (s per frame): see the module docstring."""
    best = lambda f: min(f() for _ in range(rounds))  # noqa: E731 - the least disturbed of a few runs
    block, single = best(lambda: _block_time(r)), best(lambda: _single_time(r))
    with _cycles(r, use_denoising=False):
        no_denoise = best(lambda: _block_time(r))
        size = r.resolution
        r.resolution = 9
        try:
            setup = best(lambda: _block_time(r))
        finally:
            r.resolution = size
    img = r.render_view(0.0, 0.0, 0.0)
    import cv2

    t0 = time.perf_counter()
    for _ in range(20):
        path = os.path.join(r._tmpdir, "png.png")
        cv2.imwrite(path, img, [cv2.IMWRITE_PNG_COMPRESSION, 0])
        cv2.imread(path, cv2.IMREAD_COLOR)
        os.remove(path)
    png = (time.perf_counter() - t0) / 20
    return {"frame_one_call_each_s": single, "frame_block_s": block, "setup_s": setup,
            "path_tracing_s": no_denoise - setup, "denoising_s": block - no_denoise, "png_round_trip_s": png,
            "per_call_setup_saved_s": single - block}


#: Poses that see make_scene(0)'s car (a transient object) 5-12 m away; the spread is their mean
SPREAD_POSES = [(-7.0, 4.0, 0.0), (-3.0, 2.0, 0.4), (2.0, -3.0, 1.9)]
SPREAD_AWAY_DEG = 45.0  # the spread is measured this far and more in azimuth from the car


def spread(r: Renderer) -> float:
    """Mean |difference| (0..255) of the band the panorama reads, more than SPREAD_AWAY_DEG in
    azimuth away from the car, between the view with the car and without it, over SPREAD_POSES:
    how far a local change reaches (through the denoiser, and through the noise of the paths
    that meet the car; its light and shadow hardly reach there). Lower is better; ``r``'s
    condition is put back."""
    import dataclasses

    from sfaloc.world.unwrap import ELEV_BOTTOM_DEG, ELEV_TOP_DEG, pixel_directions

    cond = r.condition
    car = r.scene.by_name("car").position
    el, az = pixel_directions(r.resolution)
    diffs = []
    try:
        for x, y, yaw in SPREAD_POSES:
            off = np.degrees(np.abs(np.angle(np.exp(1j * (az + yaw - math.atan2(car[1] - y, car[0] - x))))))
            with np.errstate(invalid="ignore"):
                away = (el >= ELEV_BOTTOM_DEG) & (el <= ELEV_TOP_DEG) & (off > SPREAD_AWAY_DEG)
            views = []
            for present in ((), ("car",)):
                r.apply_condition(dataclasses.replace(cond, present=present))
                views.append(r.render_view(x, y, yaw).astype(float))
            diffs.append(float(np.abs(views[1] - views[0])[away].mean()))
    finally:
        r.apply_condition(cond)
    return float(np.mean(diffs))


WEATHER = {"overcast": {"overcast": 1.0}, "fog": {"fog": 1.0}}  # each timed against the bench's clear light


def weather(r: Renderer, rounds: int = 2) -> dict:
    """s per frame of a block under the bench's (clear) condition and under each of WEATHER,
    alternately in ``rounds`` rounds (medians; the ratio is of each round's pair); ``r``'s
    condition is put back."""
    import dataclasses

    cond = r.condition
    times = {"clear": []} | {k: [] for k in WEATHER}
    ratios = {k: [] for k in WEATHER}
    try:
        for _ in range(rounds):
            for name, change in [("clear", {})] + list(WEATHER.items()):
                r.apply_condition(dataclasses.replace(cond, **change))
                r.render_views(BLOCK_POSES[:1])  # the new condition's first sync
                times[name].append(_block_time(r))
            for name in WEATHER:
                ratios[name].append(times[name][-1] / times["clear"][-1])
    finally:
        r.apply_condition(cond)
    return {"s_per_frame": {k: float(np.median(v)) for k, v in times.items()},
            "vs_clear": {k: float(np.median(v)) for k, v in ratios.items()}}


def _fidelity(r: Renderer, maps, refs) -> dict:
    """The fidelity measures of ``r``'s frame: MAD of the panorama to ``refs``, the heading/place
    ratio, and the spread of a local change."""
    views = r.render_views([(x, y, HEADINGS[0]) for x, y in PLACES])
    mad = float(np.mean([np.abs(unwrap(v, maps) - ref).mean() for v, ref in zip(views, refs)]))
    same, near = distance_check(r, maps)
    return {"mad_to_reference": mad, "ratio": near / same, "spread": spread(r)}


def reference(r: Renderer, maps) -> list[np.ndarray]:
    """The high-sample reference panoramas (64 spp, best denoiser) of PLACES, float."""
    with _cycles(r, samples=64, denoising_quality="HIGH", denoising_prefilter="ACCURATE"):
        return [unwrap(v, maps).astype(float) for v in r.render_views([(x, y, HEADINGS[0]) for x, y in PLACES])]


def candidates(r: Renderer, maps, refs, rounds: int = 2) -> list[dict]:
    """Each candidate: s/frame paired against today's block, and the fidelity measures."""
    def fidelity() -> dict:
        return _fidelity(r, maps, refs)

    shell = _sky_shell(r)
    band = lambda: _shown(shell)  # noqa: E731
    trials = [("today: a block of views in one call", []),
              ("band only (sky and low ground stored black)", [band]),
              ("no denoising prefilter", [lambda: _cycles(r, denoising_prefilter="NONE")]),
              ("adaptive sampling (threshold 0.05)", [lambda: _cycles(r, use_adaptive_sampling=True,
                                                                      adaptive_threshold=0.05, adaptive_min_samples=2)]),
              (f"{r.spp - 1} spp", [lambda: _cycles(r, samples=r.spp - 1)])]

    @contextlib.contextmanager
    def applied(changes):
        with contextlib.ExitStack() as stack:
            for change in changes:
                stack.enter_context(change())
            yield

    out = []
    for name, changes in trials:
        ratios, times = [], []
        for _ in range(rounds):
            base = _block_time(r)
            with applied(changes):
                t = _block_time(r)
            ratios.append(base / t)
            times.append(t)
        with applied(changes):
            fid = fidelity()
        # the previous renderer is no candidate: make readme judges today's frame against it
        out.append({**_report(name, times, ratios, fid), "previous": name == PREVIOUS})
    return out


def _report(name: str, times, ratios, fid: dict) -> dict:
    row = {"candidate": name, "s_per_frame": float(np.median(times)), "speed_vs_today": float(np.median(ratios)), **fid}
    print(f"  {name:<58}{row['s_per_frame']:>7.3f} s/frame  x{row['speed_vs_today']:.2f}  MAD to reference "
          f"{fid['mad_to_reference']:.3f}  heading/place ratio {fid['ratio']:.2f}  spread {fid['spread']:.3f}", flush=True)
    return row


def _version_3_light(r: Renderer) -> None:
    """The light of RENDER_VERSION 3 on a new renderer of today's: the sky sampled as a lamp
    (a 64 x 32 importance map), the light tree on, the ground below the band rendered, and the
    surfaces' emission (the fog's haze) sampled as lamps."""
    w = r._sc.world.cycles
    w.sampling_method, w.sample_map_resolution = "MANUAL", 64
    r._sc.cycles.use_light_tree = True
    r._bpy.data.objects["ground_shell"].hide_render = True
    for m in r._bpy.data.materials:
        m.cycles.emission_sampling = "AUTO"


#: Candidates that Cycles reads only when it first syncs a scene (the world's sampling), and the
#: sampling-pattern and GI settings, measured the same safe way: each is set on a new Renderer
#: before its first render, and timed against a new Renderer of today's frame, alternately (bpy has
#: one scene per process). The last row is no candidate but the renderer before today's
#: (version 3), measured the same way: what version 4 changed, in speed and fidelity.
FRESH = [
    ("3 spp with blue-noise sampling", [lambda r: setattr(r._sc.cycles, "sampling_pattern", "BLUE_NOISE"),
                                        lambda r: setattr(r._sc.cycles, "samples", r.spp - 1)]),
    ("fast GI approximation (ambient occlusion replaces the bounce)", [lambda r: setattr(r._sc.cycles, "use_fast_gi", True)]),
    (PREVIOUS, [_version_3_light]),
]


def fresh_candidates(make, maps, refs, rounds: int = 2) -> list[dict]:
    """:data:`FRESH`, each paired against today's frame in new renderers; ``make()`` -> a
    Renderer with the bench's condition applied (not yet rendered)."""
    def timed(changes):
        with make() as r:
            for change in changes:
                change(r)
            r.render_views(BLOCK_POSES[:1])  # the first sync
            t = min(_block_time(r) for _ in range(2))
            return t, (_fidelity(r, maps, refs) if changes else None)

    out = []
    for name, changes in FRESH:
        ratios, times = [], []
        for _ in range(rounds):
            base, _ = timed([])
            t, fid = timed(changes)
            ratios.append(base / t)
            times.append(t)
        # the previous renderer is no candidate: make readme judges today's frame against it
        out.append({**_report(name, times, ratios, fid), "previous": name == PREVIOUS})
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=4, help="timed frames per setting")
    ap.add_argument("--spp", type=int, nargs="+", default=[4, 6, 8], help="paper-setting spp to compare (include params/paper.yaml's spp: make readme reports it)")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--no-check", action="store_true", help="skip the Fourier distance check")
    ap.add_argument("--no-candidates", action="store_true",
                    help="skip the frame's breakdown and the candidates for a faster frame (~2 min)")
    ap.add_argument("--json", help="also write the figures to this JSON file (make bench: build/bench/render.json)")
    a = ap.parse_args()

    scene = make_scene(0)
    cond = Condition(light_energy=5.0, light_y=-4.0, red=0.8)
    print(f"load average at start: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; "
          f"threads={a.threads}, frames={a.frames}")
    print(f"{'setting':<22}{'s/frame (wall)':>16}{'frames/s':>10}{'s/frame (cpu/threads)':>24}")
    settings = [("quick 150px", 150, 2), ("quick 150px", 150, 4)] + [("paper 300px", 300, s) for s in a.spp]
    checks, renders = {}, []
    split, trials, weathers = None, [], None
    paper_spp = profile_spec("paper")[1].spp
    if paper_spp not in a.spp:
        a.spp.append(paper_spp)
    for name, res, spp in settings:
        with Renderer(scene, resolution=res, spp=spp, threads=a.threads, seed=SEED,
                      camera_height=CAMERA_HEIGHT) as r:
            r.apply_condition(cond)
            wall, cpu = time_renders(r, a.frames, a.threads)
            print(f"{name + f' {spp} spp':<22}{wall:>16.3f}{1 / wall:>10.2f}{cpu:>24.3f}", flush=True)
            renders.append({"resolution": res, "spp": spp, "wall_s_per_frame": wall, "cpu_s_per_frame": cpu})
            if res == 300 and not a.no_check:
                checks[spp] = distance_check(r, make_unwrap_maps(300))
            if res == 300 and spp == paper_spp and not a.no_candidates:
                split = breakdown(r)
                print(f"where a paper frame's time goes ({paper_spp} spp, s/frame): one render call per view "
                      f"{split['frame_one_call_each_s']:.3f}, a block of {len(BLOCK_POSES)} in one call "
                      f"{split['frame_block_s']:.3f} (x{split['frame_one_call_each_s'] / split['frame_block_s']:.2f}); "
                      f"of a block's frame: scene sync + set-up {split['setup_s']:.3f}, path tracing "
                      f"{split['path_tracing_s']:.3f}, denoising {split['denoising_s']:.3f}, PNG round trip "
                      f"{split['png_round_trip_s']:.4f}", flush=True)
                print("candidates for a faster frame (paired against today's block; fidelity: MAD of the panorama "
                      "to a 64-spp reference, lower is better; heading/place ratio, higher is better; spread of a local change, "
                      "lower is better):", flush=True)
                refs = reference(r, make_unwrap_maps(300))
                trials = candidates(r, make_unwrap_maps(300), refs)
                weathers = weather(r)
                print("frame time by weather (paired against the clear light): "
                      + ", ".join(f"{k} x{v:.2f}" for k, v in weathers["vs_clear"].items()), flush=True)
    if trials:
        def make():
            r = Renderer(scene, resolution=300, spp=paper_spp, threads=a.threads, seed=SEED,
                         camera_height=CAMERA_HEIGHT)
            r.apply_condition(cond)
            return r
        trials += fresh_candidates(make, make_unwrap_maps(300), refs)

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
            "distance_check": [{"spp": spp, "same_place": same, "neighbour": near} for spp, (same, near) in checks.items()],
            "paper_spp": paper_spp, "breakdown": split, "candidates": trials,
            "weather": weathers})
        print(f"results -> {a.json}")


if __name__ == "__main__":
    main()
