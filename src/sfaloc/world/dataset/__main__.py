"""The dataset's command line: ``python -m sfaloc.world.dataset --profile P [--dataset NAME | --all]
[--workers N | --scheduler ADDRESS]``.

Exit codes: 0 done (or ``--verify``: intact), 1 ``--verify`` found problems, 2 bad input or a
folder that cannot be used, a Dask scheduler that cannot be reached or was lost (one line saying which
and how to fix it; a lost cluster's finished views are kept: the next run resumes), 3 Blender or
dask.distributed missing.

Before anything is written, a render checks its spec and options, estimates the memory, disk and
time the dataset needs (refused beyond this machine's free memory and disk, or ``--max-hours``:
:mod:`~sfaloc.world.dataset.budget`) and reaches the scheduler of ``--scheduler``. It then holds
the dataset folder's lock until it ends: a second render of the same folder exits 2 at once,
naming the first one's pid. ``--verify`` only reads, and runs without the lock: during a render it
reports the dataset as incomplete.
"""
from __future__ import annotations

import argparse
import contextlib
import signal
import sys

from sfaloc import atomic
from sfaloc.paths import dataset_dir, shown
from sfaloc.process import ArgumentParser, Terminated, exit_on_sigterm, restore_signals
from sfaloc.profiles import dataset_names
from sfaloc.world.dataset.budget import MAX_RENDER_HOURS
from sfaloc.world.dataset.cluster import check_workers, one_local_cluster, usable_cores
from sfaloc.world.dataset.generate import generate_dataset
from sfaloc.world.dataset.spec import DatasetError, profile_spec, provenance_note
from sfaloc.world.dataset.store import read_manifest, verify_dataset
from sfaloc.world.dataset.views import BLOCK


def _note(name: str) -> None:
    manifest = read_manifest(dataset_dir(name))
    note = provenance_note(manifest) if manifest else None
    if note:
        print(note, file=sys.stderr)


def _each(args, names: list[str], threads: int) -> int:
    """Verify or render the datasets ``names`` of ``args.profile`` in turn; the exit status."""
    status = 0
    for wanted in names:
        name, spec = profile_spec(args.profile, wanted)
        if args.verify:
            problems = verify_dataset(name)
            for p in problems:
                print(f"problem: {p}", file=sys.stderr)
            _note(name)
            print(f"{shown(dataset_dir(name))}: {'OK' if not problems else 'NOT OK'}")
            status = status or (1 if problems else 0)
            continue
        path = generate_dataset(name, spec, overwrite=args.overwrite, threads=threads, workers=args.workers,
                                scheduler=args.scheduler, shared_fs=args.shared_fs, block=args.block,
                                max_hours=args.max_hours)
        _note(name)
        print(f"dataset complete: {shown(path)}")
    return status


def main(argv: list[str] | None = None) -> int:
    ap = ArgumentParser(
        prog="python -m sfaloc.world.dataset",
        description="Render the simulated dataset (paper Sec. IV-A): a garden scene in Blender, a closed "
                    "route of omnidirectional views under randomly drawn lighting, unwrapped to 600 x 60 "
                    "panoramas. Resumes an interrupted run; a complete dataset is left untouched. The "
                    "dataset's parameters are declared once, in params/<profile>.yaml (section dataset:, "
                    "and datasets: for more worlds); to render other values, copy a profile and edit it.")
    ap.add_argument("--profile", default="quick",
                    help="parameter profile: params/<profile>.yaml (quick: 4 conditions x 100 poses at 128 px; "
                         "paper: 10 x 279 at 300 px; default: quick)")
    ap.add_argument("--dataset", help="which of the profile's datasets: its main one (default) or a name "
                                      "under its datasets: section")
    ap.add_argument("--all", action="store_true", help="every dataset of the profile, the main one first")
    ap.add_argument("--threads", type=int, default=None,
                    help="Blender threads per renderer (does not change the images); default 2 here, with --workers "
                         "the cores shared out among the workers, with --scheduler the cores each worker may use")
    where = ap.add_argument_group("rendering on a Dask cluster (the dataset is byte-identical to one rendered here)")
    where.add_argument("--workers", type=int, metavar="N",
                       help="start a local Dask cluster of N worker processes (one Blender each) and render on it")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="render on the running Dask cluster whose scheduler is at ADDRESS (tcp://host:8786); "
                            "every worker needs this project's environment (docs/cluster.md)")
    where.add_argument("--block", type=int, default=BLOCK, metavar="VIEWS",
                       help=f"views per task (default {BLOCK})")
    where.add_argument("--shared-fs", action=argparse.BooleanOptionalAction, default=None,
                       help="the workers write the images into the dataset folder themselves (they must see it) "
                            "instead of sending them back; default: yes with --workers, no with --scheduler")
    ap.add_argument("--max-hours", type=float, default=MAX_RENDER_HOURS, metavar="H",
                    help=f"refuse a render estimated to take longer than H hours here (default {MAX_RENDER_HOURS:g}; "
                         "not checked with --scheduler, whose cluster's size is not known here)")
    ap.add_argument("--overwrite", action="store_true", help="replace a different dataset already in the folder")
    ap.add_argument("--verify", action="store_true", help="only check an existing dataset's files and views")
    args = ap.parse_args(argv)
    previous = exit_on_sigterm()  # a stopped run cleans up (temp files, Blender's folder); the next resumes
    try:
        if args.all and args.dataset:
            raise ValueError("give --dataset NAME or --all, not both")
        if args.workers is not None and args.scheduler is not None:
            raise ValueError("give --workers N (a local cluster) or --scheduler ADDRESS (a running one), not both")
        if args.workers is not None:
            check_workers(args.workers)
        threads = args.threads
        if threads is None:
            threads = 0 if args.scheduler else max(1, usable_cores() // args.workers) if args.workers else 2
        elif threads < 1:
            raise ValueError(f"--threads must be at least 1, got {threads}")
        names = dataset_names(args.profile) if args.all else [args.dataset]
        # with --all, one local cluster for every dataset of the profile, not one each
        with one_local_cluster(args.workers) if args.workers is not None else contextlib.nullcontext():
            status = _each(args, names, threads)
    except (ValueError, DatasetError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except OSError as err:  # a file-system refusal the checks above did not foresee
        print(f"error: {atomic.one_line(err)}", file=sys.stderr)
        return 2
    except ImportError as err:
        print(f"error: {err}", file=sys.stderr)
        return 3
    except Terminated as stop:
        print(f"error: {stop.how}; every finished view is kept, the next run resumes from there", file=sys.stderr)
        return stop.code
    finally:
        restore_signals(previous)
    return status


if __name__ == "__main__":
    sys.exit(main())
