"""Re-render a sample of every dataset's views with today's renderer and compare them byte for byte.

    .venv/bin/python tools/check_renders.py [--data DIR] [--per-recording 2] [--dataset NAME ...]

For a change meant to alter no pixel (a refactor of the renderer, a cheaper shader graph): the
golden renders (``tests/world/test_golden_render.py``) check tiny views of a few conditions; this
checks the datasets themselves, e.g. those a ``make reproduce`` left in ``data/``, over all their
conditions. For every dataset folder (one with a ``spec.json``) of the data folder (default
``data/``, or ``SFALOC_DATA``) it rebuilds the dataset's plan from its spec, re-renders
``--per-recording`` views of each recording (spread evenly over its route; views not on disk are
left out) and compares their PNG bytes with the stored files.

Byte equality holds on the machine (and bpy) that rendered the data; a dataset of another
renderer version is reported and not compared (it cannot be equal by design), and so is a
sampled view that is missing or damaged on disk (not in the journal, or its checksum differs).
Exit status: 0 every compared view is equal, 1 some differ (each is listed), 2 bad input (no such
folder, no dataset in it, an unknown dataset name, a count below 1) or nothing to compare.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from sfaloc import atomic
from sfaloc.paths import DATA, shown
from sfaloc.process import ArgumentParser, exit_on_sigterm


def datasets(data: Path, names: list[str] | None) -> list[Path]:
    """The dataset folders of ``data`` (those with a spec.json), or those named; ValueError with
    what is there when one is missing."""
    found = sorted(p for p in data.iterdir() if (p / "spec.json").is_file()) if data.is_dir() else []
    if not names:
        return found
    by_name = {p.name: p for p in found}
    unknown = [n for n in names if n not in by_name]
    if unknown:
        raise ValueError(f"no dataset {', '.join(unknown)} in {shown(data)}; there: "
                         f"{', '.join(by_name) or 'none'}")
    return [by_name[n] for n in names]


def sample(n_frames: int, per: int) -> list[int]:
    """``per`` frame numbers spread evenly over 0 .. n_frames - 1 (all of them when fewer)."""
    if per >= n_frames:
        return list(range(n_frames))
    return sorted({round(i * (n_frames - 1) / max(1, per - 1)) for i in range(per)})


def check_dataset(folder: Path, per: int, threads: int = 2) -> tuple[int, list[str], int, str | None]:
    """(views compared, the differing ones as 'cNN/fNNN.png', sampled views missing or damaged on
    disk (not compared), or a reason nothing was compared)."""
    from sfaloc.world.dataset.spec import DatasetSpec, make_plan, recorded_identity, render_version
    from sfaloc.world.dataset.store import valid_frames
    from sfaloc.world.dataset.views import render_frames, spec_renderer

    ident = recorded_identity(atomic.read_json(folder / "spec.json"))
    if not ident or "spec" not in ident:
        return 0, [], 0, "its spec.json is unreadable"
    if ident.get("render_version") != render_version():
        return 0, [], 0, (f"rendered by renderer version {ident.get('render_version')}, today's is "
                          f"{render_version()}: not comparable")
    spec = DatasetSpec.from_dict(ident["spec"])
    scene, routes, conditions, _ = make_plan(spec)
    compared, differ, absent = 0, [], 0
    with spec_renderer(spec, scene, threads) as r:
        for c, (route, cond) in enumerate(zip(routes, conditions)):
            omni = folder / "omni" / f"c{c:02d}"
            on_disk = valid_frames(omni) if omni.is_dir() else {}  # journaled, checksum intact
            wanted = sample(len(route.poses), per)
            frames = [f for f in wanted if f"f{f:03d}.png" in on_disk]
            absent += len(wanted) - len(frames)
            for f, data in render_frames(r, c, cond, route, frames) if frames else []:
                compared += 1
                if (omni / f"f{f:03d}.png").read_bytes() != data:
                    differ.append(f"c{c:02d}/f{f:03d}.png")
    return compared, differ, absent, None


def main(argv: list[str] | None = None) -> int:
    ap = ArgumentParser(prog="tools/check_renders.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", type=Path, default=DATA, help="the data folder (default: data/ or SFALOC_DATA)")
    ap.add_argument("--per-recording", type=int, default=2, help="views re-rendered per recording (default 2)")
    ap.add_argument("--dataset", action="append", help="only this dataset (repeatable; default: every one)")
    ap.add_argument("--threads", type=int, default=2, help="Blender threads (the images do not depend on them)")
    a = ap.parse_args(argv)
    if a.per_recording < 1 or a.threads < 1:
        ap.error("--per-recording and --threads must be at least 1")
    try:
        folders = datasets(a.data, a.dataset)
    except ValueError as err:
        ap.error(str(err))
    if not folders:
        ap.error(f"{shown(a.data)} holds no dataset (a folder with a spec.json); render one first "
                 "(python -m sfaloc.world.dataset --profile quick) or pass --data")
    total, bad = 0, []
    for folder in folders:
        compared, differ, absent, skipped = check_dataset(folder, a.per_recording, a.threads)
        total += compared
        bad += [f"{folder.name}/omni/{d}" for d in differ]
        state = f"not compared: {skipped}" if skipped else f"{compared - len(differ)} of {compared} views byte-identical"
        if absent:
            state += f" ({absent} sampled views missing or damaged on disk, not compared)"
        print(f"{folder.name}: {state}", flush=True)
    for b in bad:
        print(f"differs: {b}")
    if not total:
        print("nothing compared: no dataset of today's renderer version with views on disk", file=sys.stderr)
        return 2
    print(f"{total - len(bad)} of {total} re-rendered views byte-identical to the stored ones")
    return 1 if bad else 0


if __name__ == "__main__":
    exit_on_sigterm()
    sys.exit(main())
