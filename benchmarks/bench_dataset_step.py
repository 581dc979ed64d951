"""The dataset step's time per view: this working tree against an earlier revision, alternately.

    .venv/bin/python benchmarks/bench_dataset_step.py [--baseline 097d479] [--conditions 2]
        [--poses 279] [--rounds 2] [--json build/bench/dataset_step.json]

The frame that issue #13's goal speaks of is the dataset step's wall time per view (render set-up,
path tracing, denoising, PNG, journal, panoramas: all of it), and a number measured on another
day is no baseline here (this VM's speed drifts by far more than the goal). So this renders the
same small dataset of the paper profile (its resolution, spp, seed and route; ``--conditions``
recordings of ``--poses`` views) with the baseline revision's code (a temporary git worktree) and
with this tree's, alternately, ``--rounds`` times, each into a new temporary folder, and prints
the seconds per view of each and their ratio (median over the rounds). Each revision renders its
own scene and lighting (the renderer changed in between), so the images differ; the work per
view is the same. Two recordings x 279 views take ~3 min per render here (``make bench``
runs it: 13 min). ``--patch`` measures HEAD with a patch applied instead of the working tree
(a candidate for a faster frame kept as a patch, not adopted).

Revisions it knows: those with ``python -m sfaloc.world.dataset`` (profiles under
``SFALOC_PARAMS``, data under ``SFALOC_DATA``) and the older ones with ``python -m
sfaloc.dataset --name --conditions --poses``. Needs git and the project's venv.
"""
from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# sfaloc before numpy: its import pins the numeric kernels (sfaloc.numerics), which numpy reads
# when it loads (bench_sfa.py says more)
from sfaloc import atomic

import numpy as np  # noqa: E402
import yaml


ROOT = Path(__file__).resolve().parents[1]
NAME = "bench-step"


def _has(rev: str, path: str) -> bool:
    return subprocess.run(["git", "-C", str(ROOT), "cat-file", "-e", f"{rev}:{path}"],
                          capture_output=True).returncode == 0


def _new_layout_command(tree: Path, scratch: Path, conditions: int, poses: int) -> tuple[list, dict]:
    """The command and environment that render the dataset with ``tree``'s ``sfaloc.world.dataset``."""
    paper = yaml.safe_load((tree / "params" / "paper.yaml").read_text())
    dataset = dict(paper["dataset"], name=NAME, n_conditions=conditions, n_poses=poses)
    params = scratch / "params"
    params.mkdir(parents=True)
    (params / "bench.yaml").write_text(yaml.safe_dump({"dataset": dataset}))
    env = dict(os.environ, SFALOC_PARAMS=str(params), SFALOC_DATA=str(scratch / "data"))
    return [sys.executable, "-m", "sfaloc.world.dataset", "--profile", "bench"], env


def _old_layout_command(tree: Path, conditions: int, poses: int) -> tuple[list, dict]:
    """The same for revisions whose dataset CLI was ``sfaloc.dataset`` (data under the tree's data/)."""
    shutil.rmtree(tree / "data" / NAME, ignore_errors=True)
    return [sys.executable, "-m", "sfaloc.dataset", "--profile", "paper", "--name", NAME, "--conditions",
            str(conditions), "--poses", str(poses), "--overwrite"], dict(os.environ)


def render_seconds(tree: Path, layout: str, conditions: int, poses: int) -> float:
    """Wall seconds of one dataset step by the code in ``tree`` (its own src/ first on the path)."""
    with tempfile.TemporaryDirectory(prefix="bench-step-") as scratch:
        if layout == "new":
            cmd, env = _new_layout_command(tree, Path(scratch), conditions, poses)
        else:
            cmd, env = _old_layout_command(tree, conditions, poses)
        env["PYTHONPATH"] = str(tree / "src")
        t0 = time.perf_counter()
        done = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True)
        seconds = time.perf_counter() - t0
        if layout == "old":
            shutil.rmtree(tree / "data" / NAME, ignore_errors=True)
    if done.returncode != 0:
        sys.exit(f"error: the dataset step of {tree} failed (exit {done.returncode}):\n{done.stderr[-2000:]}")
    return seconds


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--baseline", default="097d479", help="git revision to compare with (default: the code of "
                                                          "the day issue #13 set its goal)")
    ap.add_argument("--conditions", type=int, default=2, help="recordings to render (default 2)")
    ap.add_argument("--poses", type=int, default=279, help="views per recording (default 279, the paper's)")
    ap.add_argument("--rounds", type=int, default=2, help="baseline/this-tree pairs (default 2)")
    ap.add_argument("--patch", type=Path, help="measure HEAD with this patch applied (a candidate that was not "
                                                "adopted) instead of the "
                                                "working tree")
    ap.add_argument("--json", help="also write the figures to this JSON file")
    a = ap.parse_args()
    if a.conditions < 1 or a.poses < 3 or a.rounds < 1:
        sys.exit("error: --conditions and --rounds must be >= 1, --poses >= 3 (a closed loop)")
    if a.patch is not None and not a.patch.is_file():
        sys.exit(f"error: --patch {a.patch} is not a file")
    rev = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", a.baseline], capture_output=True, text=True)
    if rev.returncode != 0:
        sys.exit(f"error: {a.baseline!r} is not a revision of this repository ({rev.stderr.strip()}); in a "
                 "shallow clone, `git fetch --unshallow` brings the history")
    rev = rev.stdout.strip()
    if _has(rev, "src/sfaloc/world/dataset/__main__.py"):
        layout = "new"
    elif _has(rev, "src/sfaloc/dataset.py"):
        layout = "old"
    else:
        sys.exit(f"error: revision {rev} has neither sfaloc.world.dataset nor sfaloc.dataset: give a later --baseline")
    views = a.conditions * a.poses
    print(f"dataset step, {a.conditions} x {a.poses} views at the paper profile's resolution and spp; "
          f"load average at start {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores", flush=True)
    with tempfile.TemporaryDirectory(prefix="bench-step-tree-") as parent:
        tree, ours = Path(parent) / "baseline", ROOT
        trees = [tree]
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "--quiet", str(tree), rev], check=True)
        try:
            if a.patch is not None:
                ours = Path(parent) / "patched"
                trees.append(ours)
                subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "--quiet", str(ours), "HEAD"],
                               check=True)
                applied = subprocess.run(["git", "-C", str(ours), "apply", str(a.patch.resolve())],
                                         capture_output=True, text=True)
                if applied.returncode != 0:
                    sys.exit(f"error: --patch {a.patch} does not apply to HEAD: {applied.stderr.strip()}")
            rounds = []
            for k in range(a.rounds):
                base = render_seconds(tree, layout, a.conditions, a.poses) / views
                this = render_seconds(ours, "new", a.conditions, a.poses) / views
                rounds.append({"baseline_s_per_view": base, "this_tree_s_per_view": this})
                print(f"  round {k + 1}: {rev} {base:.3f} s/view, {label(a.patch)} {this:.3f} s/view "
                      f"(x{base / this:.2f})", flush=True)
        finally:
            for t in trees:
                subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(t)], check=False)
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                          text=True).stdout.strip()
    ratio = float(np.median([r["baseline_s_per_view"] / r["this_tree_s_per_view"] for r in rounds]))
    dirty = a.patch is None and _dirty()
    print(f"{label(a.patch)} (HEAD {head}{', with uncommitted changes to src/' if dirty else ''}) renders the dataset "
          f"step x{ratio:.2f} as fast as {rev} (median of {a.rounds} pairs)")
    if a.json:
        atomic.write_json(a.json, {"date": time.strftime("%Y-%m-%d"), "baseline": rev, "head": head,
                                   "dirty": dirty, "patch": a.patch.name if a.patch else None,
                                   "conditions": a.conditions, "poses": a.poses, "rounds": rounds,
                                   "speed_vs_baseline": ratio})
        print(f"results -> {a.json}")


def label(patch: Path | None) -> str:
    return f"HEAD + {patch.name}" if patch else "this tree"


def _dirty() -> bool:
    return bool(subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain", "--untracked-files=no", "--", "src"],
                               capture_output=True, text=True).stdout.strip())


if __name__ == "__main__":
    main()
