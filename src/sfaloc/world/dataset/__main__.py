"""The dataset's command line: ``python -m sfaloc.world.dataset --profile P [--dataset NAME | --all]``.

Exit codes: 0 done (or ``--verify``: intact), 1 ``--verify`` found problems, 2 bad input or a
folder that cannot be used (one line saying which and how to fix it), 3 Blender missing.
"""
from __future__ import annotations

import signal
import sys

from sfaloc import atomic
from sfaloc.paths import dataset_dir, shown
from sfaloc.process import ArgumentParser, Terminated, exit_on_sigterm
from sfaloc.profiles import dataset_names
from sfaloc.world.dataset.generate import generate_dataset
from sfaloc.world.dataset.spec import DatasetError, profile_spec, provenance_note
from sfaloc.world.dataset.store import verify_dataset


def _note(name: str) -> None:
    manifest = atomic.read_json(dataset_dir(name) / "manifest.json")
    note = provenance_note(manifest) if manifest else None
    if note:
        print(note, file=sys.stderr)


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
    ap.add_argument("--threads", type=int, default=2, help="render threads (does not change the images)")
    ap.add_argument("--overwrite", action="store_true", help="replace a different dataset already in the folder")
    ap.add_argument("--verify", action="store_true", help="only check an existing dataset's files and views")
    args = ap.parse_args(argv)
    previous = exit_on_sigterm()  # a stopped run cleans up (temp files, Blender's folder); the next resumes
    try:
        if args.all and args.dataset:
            raise ValueError("give --dataset NAME or --all, not both")
        names = dataset_names(args.profile) if args.all else [args.dataset]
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
            path = generate_dataset(name, spec, overwrite=args.overwrite, threads=args.threads)
            _note(name)
            print(f"dataset complete: {shown(path)}")
    except (ValueError, DatasetError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except OSError as err:  # a file-system refusal the checks above did not foresee
        print(f"error: {atomic.one_line(err)}", file=sys.stderr)
        return 2
    except ImportError as err:
        print(f"error: {err}", file=sys.stderr)
        return 3
    except Terminated:
        print("error: stopped by SIGTERM; every finished view is kept, the next run resumes from there",
              file=sys.stderr)
        return 143
    finally:
        signal.signal(signal.SIGTERM, previous)
    return status


if __name__ == "__main__":
    sys.exit(main())
