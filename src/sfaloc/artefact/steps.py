"""What each step of a chain cost: wall time and peak memory, said on its ``[done]`` line and kept.

A step is the dataset's render or one notebook's run (``make reproduce`` chains them). Each one
finished writes ``build/<profile>/steps/<step>.json`` (:func:`write_record`): wall seconds, peak
resident memory in MB, the CPU it ran on. The evaluator's page (``ARTIFACT.md``, filled by
``make readme``) and ``docs/performance.md`` read them (:func:`read_records`), so that the time
and memory quoted for a claim are the ones measured, on the machine named beside them.

Run a command as a step (the Makefile's dataset step)::

    python -m sfaloc.artefact.steps --profile paper --step dataset -- python -m sfaloc.world.dataset --profile paper

It prints ``[done] <step> (<profile>) in N s, peak memory M MB`` and exits with the command's
status (a failed step leaves no record).
"""
from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

from sfaloc import atomic
from sfaloc.paths import BUILD


def peak_memory_mb() -> float:
    """The largest resident memory (MB) of this process and of any child it has waited for (a
    notebook's kernel, in which its renders and fits run; the dataset CLI and its Blender)."""
    import resource

    kb = max(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)
    return kb / 1024.0  # Linux reports kilobytes


def steps_dir(profile: str, build: Path | None = None) -> Path:
    """``build/<profile>/steps/``: one record per finished step."""
    return (BUILD if build is None else Path(build)) / profile / "steps"


def write_record(profile: str, step: str, wall_s: float, peak_mb: float, build: Path | None = None) -> Path:
    """Keep what ``step`` cost (atomically): ``{"step", "profile", "wall_s", "peak_memory_mb", "cpu"}``,
    under ``build`` (default the checkout's build/)."""
    from sfaloc.numerics import cpu_model

    return atomic.write_json(steps_dir(profile, build) / f"{step}.json",
                             {"step": step, "profile": profile, "wall_s": round(float(wall_s), 1),
                              "peak_memory_mb": int(round(peak_mb)), "cpu": cpu_model()})


def read_records(profile: str, build: Path | None = None) -> dict[str, dict]:
    """The records of ``profile``'s finished steps, ``{step: record}``, each with ``ended_s``, when
    its file was written (seconds since the epoch): a step that ended before the chain began was
    not part of its last run. A file that is not a record (damaged, or of another shape) is left out."""
    out = {}
    for path in sorted(steps_dir(profile, build).glob("*.json")):
        try:
            rec = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        if isinstance(rec, dict) and isinstance(rec.get("wall_s"), (int, float)) \
                and isinstance(rec.get("peak_memory_mb"), (int, float)):
            out[path.stem] = {**rec, "ended_s": path.stat().st_mtime}
    return out


def done_line(step: str, profile: str, wall_s: float, peak_mb: float) -> str:
    """The ``[done]`` line of a step."""
    return f"[done] {step} ({profile}) in {wall_s:.0f} s, peak memory {peak_mb:.0f} MB"


def _since(profile: str, step: str, start_file: Path) -> int:
    """Record a step that began at the time in ``start_file`` and ends now (the chain as a whole)."""
    try:
        start = float(start_file.read_text().strip())
    except (OSError, ValueError) as err:
        print(f"error: --since {start_file}: {atomic.one_line(err)}; write the start time there first "
              "(date +%s > FILE)", file=sys.stderr)
        return 2
    peaks = [r["peak_memory_mb"] for name, r in read_records(profile).items() if name != step]
    wall, peak = time.time() - start, max(peaks, default=0.0)
    write_record(profile, step, wall, peak)
    start_file.unlink(missing_ok=True)
    print(done_line(step, profile, wall, peak), flush=True)
    return 0


def main(argv: list[str] | None = None) -> int:
    from sfaloc.process import ArgumentParser
    from sfaloc.paths import check_profile

    argv = list(sys.argv[1:] if argv is None else argv)
    cut = argv.index("--") if "--" in argv else len(argv)
    ap = ArgumentParser(prog="python -m sfaloc.artefact.steps", description=__doc__.split("\n\n")[0])
    ap.add_argument("--profile", required=True, help="the profile whose chain the step belongs to")
    ap.add_argument("--step", required=True, help="the step's name, e.g. dataset")
    ap.add_argument("--since", type=Path, default=None,
                    help="instead of running a command: the step began at the time written in this file "
                         "(seconds since the epoch; the whole chain), and its peak is its steps' largest")
    args = ap.parse_args(argv[:cut])
    command = argv[cut + 1:]
    if args.since is not None:
        return _since(args.profile, args.step, args.since)
    if "--" not in argv:
        print("error: no command: python -m sfaloc.artefact.steps --profile P --step NAME -- COMMAND ...",
              file=sys.stderr)
        return 2
    try:
        check_profile(args.profile)
        if not command:
            raise ValueError("no command after --")
    except ValueError as err:
        print(f"error: {atomic.one_line(err)}", file=sys.stderr)
        return 2
    from sfaloc.process import Terminated, exit_on_sigterm, restore_signals

    previous = exit_on_sigterm()
    t0 = time.perf_counter()
    child = subprocess.Popen(command)
    try:
        rc = child.wait()
    except (Terminated, KeyboardInterrupt) as err:  # stop the command too (it cleans up after itself)
        child.terminate()
        child.wait()
        return err.code if isinstance(err, Terminated) else 130
    finally:
        restore_signals(previous)
    if rc != 0:
        return rc
    wall, peak = time.perf_counter() - t0, peak_memory_mb()
    write_record(args.profile, args.step, wall, peak)
    print(done_line(args.step, args.profile, wall, peak), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
