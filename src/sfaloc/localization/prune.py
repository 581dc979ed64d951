"""``make prune-cache``: remove the experiment cache's entries that today's code cannot reach.

    .venv/bin/python -m sfaloc.localization.prune [--profile P ...] [--dry-run]

Every cached result, choice and trained model carries, in its file name, the code identity it was
made with (:func:`sfaloc.localization.experiment.code_hash`, from the import graph); an edit to the
code gives new names, and the old files are never read again. This removes them and says how many
bytes it freed. Without ``--profile`` it also removes the kept parses of file versions that are
gone (``build/code-facts/``). Run it when no notebook is running (a running one may be writing an
entry).
"""
from __future__ import annotations

import sys

from sfaloc import atomic
from sfaloc.process import ArgumentParser


def main(argv: list[str] | None = None) -> int:
    from sfaloc.cache import prune_code_facts
    from sfaloc.localization.experiment import prune_cache

    ap = ArgumentParser(prog="python -m sfaloc.localization.prune", description=__doc__.split("\n\n")[0])
    ap.add_argument("--profile", action="append", default=None, help="only this profile's cache (repeatable)")
    ap.add_argument("--dry-run", action="store_true", help="say what would be removed, remove nothing")
    args = ap.parse_args(argv)
    try:
        files, size = prune_cache(args.profile, dry_run=args.dry_run)
    except ValueError as err:
        print(f"error: {atomic.one_line(err)}", file=sys.stderr)
        return 2
    # The kept parses belong to no profile: they go when every profile's cache is pruned
    parses = prune_code_facts(dry_run=args.dry_run) if args.profile is None else (0, 0)
    verb = "would remove" if args.dry_run else "removed"
    print(f"prune-cache: {verb} {files + parses[0]} file(s), {(size + parses[1]) / 1e6:.1f} MB, that today's code "
          f"cannot reach ({parses[0]} of them kept parses of old file versions in build/code-facts/)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
