"""Golden renders: a few tiny views that guard the renderer's hand-kept ``RENDER_VERSION``.

    .venv/bin/python tools/golden_render.py            compare today's renders with the goldens
    .venv/bin/python tools/golden_render.py --write    (re)write the goldens of this RENDER_VERSION

The goldens of version N live in ``tests/world/golden/vN/``: one small PNG per case (see
``CASES``: every kind of scene object and each kind of condition is seen at least once) and
``golden.json`` with each PNG's SHA-256, the RENDER_VERSION, the bpy version and the machine
they were made on (CPU model and flags from /proc/cpuinfo, OS and architecture). On that
machine (and bpy) a render must equal its golden pixel for pixel; elsewhere (other CPU
instruction sets give slightly different floating point in Cycles and OpenImageDenoise) it
must stay within ``TOLERANCE``. ``tests/world/test_golden_render.py`` runs the comparison;
``--write`` writes each file atomically (temporary file + rename), the JSON last, and removes
the goldens of other versions (git keeps them).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from sfaloc import atomic  # before numpy: the project's numeric pins (sfaloc.numerics)

import numpy as np

from sfaloc.numerics import describe_cpu
from sfaloc.paths import shown
from sfaloc.process import ArgumentParser
from sfaloc.world.conditions import Condition
from sfaloc.world.dataset.store import read_png, write_png
from sfaloc.world.render import RENDER_VERSION, Renderer
from sfaloc.world.scene import make_scene

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "tests" / "world" / "golden"
COMMAND = ".venv/bin/python tools/golden_render.py --write"

RESOLUTION, SPP, SEED, CAMERA_HEIGHT, TOP_PX = 72, 1, 0, 0.4, 48
#: The transient objects of make_scene(0) (a car, two bicycles, two bins, a pool, a person).
TRANSIENTS = ("bicycle0", "bicycle1", "bin0", "bin1", "car", "person", "pool")
#: (name, condition, pose (x, y, yaw) or "top"): the garden of make_scene(0); the views see
#: houses, sheds, walls, hedges, trees, the fence, the path, boxes, rocks and the bench, and the
#: transient objects: the car from beyond the fence ("wet"), the bicycles ("present"), the bins
#: from behind the shed ("leafless"), the pool ("auto_low_sun") and the person ("budding") close
#: by, all of them from above ("present_top"); the long meadow beyond the lawn's east edge
#: ("meadow_long", added after the goldens of version 2 were made: the other cases stayed exact).
CASES = [
    ("default", Condition(), (0.0, 0.0, 0.0)),
    ("overcast", Condition(overcast=1.0), (3.0, -2.0, 1.0)),
    ("fog", Condition(fog=1.0), (-4.0, 3.5, 2.5)),
    ("autumn", Condition(season_colour=1.0, light_y=7.0), (5.0, 5.0, -1.2)),
    ("snow", Condition(snow=1.0, red=0.6), (-6.0, -5.5, 0.4)),
    ("moved", Condition(objects_seed=3), (-3.8, -6.9, 0.8)),
    ("low_red_sun", Condition(sun_elevation_deg=15.0, sun_azimuth_deg=-90.0, red=0.5, light_energy=8.0),
     (6.0, 6.5, -2.0)),
    ("top", Condition(objects_seed=3), "top"),
    ("wet", Condition(wetness=1.0, overcast=0.7, present=("car",)), (-9.2, 2.5, 0.0)),
    ("leafless", Condition(leaf_cover=0.0, season_colour=0.8, snow=0.4, present=("bin0", "bin1")),
     (15.59, 14.79, 2.2)),  # behind the bins; moved with the shed by world v3 (RENDER_VERSION 4)
    ("present", Condition(present=TRANSIENTS), (-7.4, 1.2, 0.0)),
    ("auto_low_sun", Condition(light_energy=3.5, sun_elevation_deg=6.0, sun_azimuth_deg=220.0, overcast=1.0,
                               leaf_cover=0.3, present=("person", "pool"), auto_exposure=True), (6.9, -3.0, 1.0)),
    ("budding", Condition(light_energy=6.5, sun_elevation_deg=40.0, sun_azimuth_deg=250.0, season_colour=0.3,
                          leaf_cover=0.5, wetness=0.4, present=("person",)), (1.0, 7.0, -0.5)),
    ("present_top", Condition(present=TRANSIENTS, light_y=-2.0), "top"),
    ("meadow_long", Condition(grass_length=1.0, season_colour=0.2), (6.6, -1.5, 0.3)),
]

#: Off the goldens' machine: the largest mean |difference| (grey levels, over all pixels and
#: channels) and the largest 99th percentile of the per-pixel difference (max over channels) that
#: a case may show. Chosen from measurements on these cases (RENDER_VERSION 1), measured again for
#: version 2 (2026-12-16): moving the camera by 1e-5 m / 1e-5 rad, a stand-in for another CPU's
#: floating point, gives at most mean 0.12, p99 2 (1e-4: 0.35, 7; threads and reruns: identical);
#: the lawn and meadow 2 / 4 / 6 levels greener give mean 0.26 / 0.52 / 0.77 in the default view
#: (v1: a 10 % greener lawn and meadow up to 1.7), repainting one box p99 13 in the view that sees
#: it (v1). The mean catches a change spread over the image, the percentile one confined to an
#: object. Measured again for version 4 (2026-12-24), whose ground below the band is not rendered
#: (a fifth of the default view was grass there): the camera moved by 1e-5 gives at most mean
#: 0.126, p99 2 (1e-4: 0.31, 6.2); the grass 2 / 4 / 6 levels greener mean 0.13 / 0.27 / 0.40.
#: So the mean's bound is now 0.2, between the stand-in for another CPU and a lawn 4 levels
#: greener (a change of 1e-4 m is no longer told from such a lawn by the mean; the percentile
#: still lets it pass).
TOLERANCE = {"mean": 0.2, "p99": 8.0}


def golden_dir(version: int = RENDER_VERSION) -> Path:
    return GOLDEN / f"v{int(version)}"


def machine() -> dict:
    """The CPU model and a hash of its flags (/proc/cpuinfo), OS and architecture."""
    return describe_cpu()


def bpy_version() -> str:
    import bpy

    return bpy.app.version_string


def render_cases(scene=None, threads: int = 2) -> dict[str, np.ndarray]:
    """Today's render of every case (uint8 RGB), in ``CASES`` order."""
    out = {}
    with Renderer(scene if scene is not None else make_scene(0), resolution=RESOLUTION, spp=SPP,
                  seed=SEED, camera_height=CAMERA_HEIGHT, threads=threads) as r:
        for name, cond, pose in CASES:
            r.apply_condition(cond)
            out[name] = r.render_top_view(TOP_PX)[0] if pose == "top" else r.render_view(*pose)
    return out


def differences(a: np.ndarray, b: np.ndarray) -> dict:
    """Mean |a - b| over all values, and the 99th percentile and max of the per-pixel |a - b|."""
    d = np.abs(a.astype(np.int16) - b.astype(np.int16))
    per_pixel = d.max(axis=-1)
    return {"mean": float(d.mean()), "p99": float(np.percentile(per_pixel, 99)), "max": int(per_pixel.max())}


def within(diff: dict, tolerance: dict = TOLERANCE) -> bool:
    return diff["mean"] <= tolerance["mean"] and diff["p99"] <= tolerance["p99"]


class GoldenError(AssertionError):
    """The goldens are missing or damaged, or today's renders differ from them."""


def _fail(what: str) -> GoldenError:
    return GoldenError(f"{what}\nrendered pixels changed without a RENDER_VERSION bump: if intended, bump "
                       f"RENDER_VERSION in src/sfaloc/world/render/__init__.py and run `{COMMAND}` to write "
                       "new goldens")


def _damaged(what: str) -> GoldenError:
    """The goldens' files themselves are broken (not the renderer): the advice is to restore them."""
    return GoldenError(f"{what}\nthe goldens are damaged, not the renders: restore them with `git checkout "
                       f"{shown(GOLDEN)}` (no RENDER_VERSION bump: that is for a change of the rendered pixels)")


def load_goldens(version: int = RENDER_VERSION) -> tuple[dict, dict[str, np.ndarray]]:
    """The golden record and images of ``version``. GoldenError: with the bump advice when this
    version has no goldens (a bump without ``--write``), with the restore advice when its files
    are damaged (a golden.json missing or of another shape, a PNG missing or not matching its
    checksum), with both when its cases are not ``CASES`` (an edited list, or a damaged record)."""
    folder = golden_dir(version)
    record_file = folder / "golden.json"
    if not folder.is_dir():
        raise _fail(f"no goldens for RENDER_VERSION {version} ({shown(folder)} is missing).")
    record = atomic.read_json(record_file, dict)
    if record is None:
        raise _damaged(f"{shown(record_file)} is missing, not JSON or not an object.")
    if record.get("render_version") != version:
        raise _damaged(f"{shown(record_file)} records RENDER_VERSION {record.get('render_version')!r}, not {version}.")
    wanted = [name for name, _, _ in CASES]
    entries = record.get("images")
    if not isinstance(entries, dict) or not all(isinstance(e, dict) and isinstance(e.get("sha256"), str)
                                                for e in entries.values()):
        raise _damaged(f"{shown(record_file)} has no valid 'images' record (name -> sha256).")
    if sorted(entries) != sorted(f"{n}.png" for n in wanted):
        raise GoldenError(f"the goldens of version {version} hold other cases than tools/golden_render.py's CASES: "
                          f"if you changed CASES, run `{COMMAND}` (the other cases must stay exact); if not, the "
                          f"goldens are damaged: restore them with `git checkout {shown(GOLDEN)}`")
    images = {}
    for name in wanted:
        png = folder / f"{name}.png"
        if not png.is_file() or atomic.sha256(png) != entries[f"{name}.png"]["sha256"]:
            raise _damaged(f"golden {shown(png)} is missing or does not match its SHA-256 in golden.json.")
        images[name] = read_png(png)
    return record, images


def compare(renders: dict[str, np.ndarray], version: int = RENDER_VERSION) -> tuple[str, list[str]]:
    """Compare renders with the goldens: ("exact" | "tolerance", one line per differing case).
    Raises GoldenError if the goldens are missing or damaged."""
    record, goldens = load_goldens(version)
    same_machine = record.get("machine") == machine() and record.get("bpy") == bpy_version()
    mode = "exact" if same_machine else "tolerance"
    bad = []
    for name, img in renders.items():
        ref = goldens[name]
        if img.shape != ref.shape:
            bad.append(f"{name}: shape {img.shape}, golden {ref.shape}")
            continue
        if same_machine and np.array_equal(img, ref):
            continue
        diff = differences(img, ref)
        if same_machine or not within(diff):
            bad.append(f"{name}: mean |diff| {diff['mean']:.3f}, p99 {diff['p99']:.1f}, max {diff['max']} "
                       f"({mode}; tolerance off the goldens' machine: mean {TOLERANCE['mean']}, "
                       f"p99 {TOLERANCE['p99']})")
    return mode, bad


def check(renders: dict[str, np.ndarray] | None = None) -> str:
    """Raise GoldenError (with what to do) unless today's renders match the goldens; else the mode.
    Damaged goldens are found before anything is rendered."""
    load_goldens()
    mode, bad = compare(render_cases() if renders is None else renders)
    if bad:
        record = atomic.read_json(golden_dir() / "golden.json") or {}
        where = ("on the goldens' machine, so pixels must be identical" if mode == "exact" else
                 f"goldens made on {record.get('machine')} with bpy {record.get('bpy')}; here {machine()} with "
                 f"bpy {bpy_version()}")
        raise _fail(f"{len(bad)} of {len(CASES)} golden renders differ ({where}):\n  " + "\n  ".join(bad))
    return mode


def write(renders: dict[str, np.ndarray] | None = None) -> Path:
    """Write the goldens of this RENDER_VERSION (PNGs, then golden.json); remove other versions'."""
    renders = render_cases() if renders is None else renders
    folder = golden_dir()
    folder.mkdir(parents=True, exist_ok=True)
    images = {}
    for name, cond, pose in CASES:
        png = folder / f"{name}.png"
        digest = write_png(png, renders[name], compression=9)  # small goldens in git
        images[png.name] = {"sha256": digest, "condition": cond.to_dict(),
                            "pose": pose if pose == "top" else list(pose)}
    for stale in folder.glob("*.png"):
        if stale.name not in images:
            stale.unlink()
    atomic.write_json(folder / "golden.json", {
        "render_version": RENDER_VERSION, "bpy": bpy_version(), "machine": machine(),
        "settings": {"resolution": RESOLUTION, "spp": SPP, "seed": SEED, "camera_height": CAMERA_HEIGHT,
                     "top_px": TOP_PX, "scene": "make_scene(0)"},
        "images": images})
    for other in GOLDEN.glob("v*"):
        if other.is_dir() and other != folder:
            for f in other.iterdir():
                f.unlink()
            other.rmdir()
    return folder


def main(argv: list[str] | None = None) -> int:
    ap = ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--write", action="store_true", help="write the goldens of this RENDER_VERSION")
    a = ap.parse_args(argv)
    if a.write:
        folder = write()
        size = sum(f.stat().st_size for f in folder.iterdir())
        print(f"goldens of RENDER_VERSION {RENDER_VERSION} -> {shown(folder)} ({len(CASES)} images, "
              f"{size / 1024:.0f} KiB); commit them with the version bump")
        return 0
    try:
        mode = check()
    except GoldenError as e:
        print(e, file=sys.stderr)
        return 1
    print(f"all {len(CASES)} golden renders of RENDER_VERSION {RENDER_VERSION} match ({mode})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
