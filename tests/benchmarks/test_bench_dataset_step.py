"""benchmarks/bench_dataset_step.py, whose JSON fills the README's row for the faster-frame goal:
it renders with an old revision's dataset command and with this tree's, and says so when it
cannot."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BENCH = ROOT / "benchmarks" / "bench_dataset_step.py"
GOAL_DAY = "097d479"  # the revision of the day the goal was set: the older dataset command


def run(*args, tmp=None):
    """The benchmark with ``args``; ``tmp``: its temporary folders (git worktrees included) go there."""
    env = None if tmp is None else {**os.environ, "TMPDIR": str(tmp)}
    return subprocess.run([sys.executable, str(BENCH), *args], cwd=ROOT, capture_output=True, text=True, env=env)


def worktrees_under(folder: Path) -> list[str]:
    """The repository's git worktrees that lie in ``folder``: only this test's (the tests of this file
    may run side by side on two workers, each with worktrees of its own)."""
    listed = subprocess.run(["git", "-C", str(ROOT), "worktree", "list", "--porcelain"], capture_output=True,
                            text=True).stdout
    return [line for line in listed.splitlines() if line.startswith("worktree ") and str(folder) in line]


@pytest.mark.blender
@pytest.mark.slow
def test_times_the_goal_days_code_against_this_tree(tmp_path):
    if subprocess.run(["git", "-C", str(ROOT), "cat-file", "-e", f"{GOAL_DAY}^{{commit}}"]).returncode != 0:
        pytest.skip(f"{GOAL_DAY} is not in this clone's history (a shallow clone)")
    out = tmp_path / "step.json"
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    done = run("--baseline", GOAL_DAY, "--conditions", "1", "--poses", "3", "--rounds", "1", "--json", str(out),
               tmp=scratch)
    assert done.returncode == 0, done.stderr
    step = json.loads(out.read_text())
    assert step["baseline"] == GOAL_DAY and (step["conditions"], step["poses"]) == (1, 3)
    (pair,) = step["rounds"]
    assert pair["baseline_s_per_view"] > 0 and pair["this_tree_s_per_view"] > 0
    assert step["speed_vs_baseline"] == pytest.approx(pair["baseline_s_per_view"] / pair["this_tree_s_per_view"])
    assert not worktrees_under(scratch) and not list(scratch.iterdir())  # its temporary worktree is gone


def test_a_revision_that_does_not_exist_is_refused():
    done = run("--baseline", "no-such-revision", "--rounds", "1")
    assert done.returncode != 0 and "is not a revision of this repository" in done.stderr


def test_bad_sizes_are_refused():
    done = run("--poses", "1")
    assert done.returncode != 0 and "--poses" in done.stderr


def test_a_patch_that_does_not_apply_is_refused_and_leaves_no_worktree(tmp_path):
    bad = tmp_path / "bad.patch"
    bad.write_text("not a patch\n")
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    done = run("--patch", str(bad), "--rounds", "1", tmp=scratch)
    assert done.returncode != 0 and "does not apply to HEAD" in done.stderr
    assert not worktrees_under(scratch) and not list(scratch.iterdir())
