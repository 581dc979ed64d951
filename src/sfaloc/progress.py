"""Progress display that suits both a reader in JupyterLab and a batch run under make.

Interactively (a notebook in JupyterLab, or a terminal) a tqdm bar with an ETA; in batch runs
(``SFALOC_BATCH=1``, set by :mod:`sfaloc.artefact.runbook`, or ``TQDM_DISABLE=1``) and whenever the
output goes to a file or pipe (``make reproduce > log``) a plain line every 10 %, so that logs
stay readable (a bar written to a file is one carriage-return frame per update).

Progress is not a result: under the runbook (``SFALOC_PROGRESS_FILE`` names a file) its lines are
appended to that file, which the runbook prints on the console as they come, and never reach the
executed notebook's page. :func:`note` says one line of progress the same way.
"""
from __future__ import annotations

import os
import sys
import time
from typing import Iterable, Iterator, TypeVar

T = TypeVar("T")


def batch_mode() -> bool:
    """True for coarse progress lines instead of bars: under make/papermill (``SFALOC_BATCH=1``),
    with ``TQDM_DISABLE=1``, or outside a notebook kernel when stderr is not a terminal."""
    if os.environ.get("SFALOC_BATCH") == "1" or os.environ.get("TQDM_DISABLE") == "1":
        return True
    in_kernel = "ipykernel" in sys.modules  # JupyterLab: tqdm.auto draws a widget
    return not in_kernel and not (hasattr(sys.stderr, "isatty") and sys.stderr.isatty())


def progress(iterable: Iterable[T], total: int | None = None, desc: str = "") -> Iterator[T]:
    """Iterate ``iterable`` while showing progress (bar with ETA, or a line per 10 %)."""
    if total is None:
        total = len(iterable)  # type: ignore[arg-type]
    if not batch_mode():
        from tqdm.auto import tqdm

        yield from tqdm(iterable, total=total, desc=desc)
        return
    t0 = time.perf_counter()
    next_mark = 0.1
    for i, item in enumerate(iterable, 1):
        yield item
        if total and (i / total >= next_mark or i == total):
            el = time.perf_counter() - t0
            eta = el / i * (total - i)
            note(f"{desc}: {i}/{total} ({100 * i / total:.0f} %), {el:.0f} s elapsed, ETA {eta:.0f} s")
            while next_mark <= i / total:
                next_mark += 0.1


#: The file a batch run's progress goes to (set by the runbook), instead of the page.
CHANNEL = "SFALOC_PROGRESS_FILE"


def note(text: str) -> None:
    """One line of progress: to the runbook's console (:data:`CHANNEL`) when there is one, else
    printed (a notebook in JupyterLab, a command line)."""
    path = os.environ.get(CHANNEL)
    if path:
        try:
            with open(path, "a", encoding="utf-8") as fh:
                fh.write(text.replace("\n", " ") + "\n")
            return
        except OSError:
            pass  # the console is gone: print instead
    print(f"  {text}", flush=True)
