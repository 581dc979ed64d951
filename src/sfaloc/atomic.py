"""Atomic file writes: write to a temporary file in the same folder, then rename.

A reader (or a resumed run) therefore sees either the old complete file or the new complete
file, never a half-written one, even if the writer is killed.

A writer killed outright (SIGKILL, a power cut) cannot remove its temporary file. The name of
every temporary file carries the writer's process id (``.<stem>.<random>.<pid>.tmp<suffix>``),
so :func:`sweep_stale` can tell the leftovers of dead writers from the files being written now.

The entry points check where they will write before they start (:func:`check_target`) and
remove the folders they made if they fail (:func:`make_dirs`, :func:`remove_empty`), so that
bad input leaves nothing behind.
"""
from __future__ import annotations

import contextlib
import errno
import fcntl
import hashlib
import json
import os
import re
import shutil
import tempfile
import zipfile
from pathlib import Path
from typing import Any, Iterable, Iterator

from sfaloc.process import pid_alive, sigterm_deferred

#: The name of a temporary file of :func:`atomic_path`: ``.<stem>.<8 random>.<pid>.tmp<suffix>``.
TEMP_NAME = re.compile(r"^\..*\.[a-z0-9_]{8}\.(?P<pid>[1-9][0-9]*)\.tmp(\.[^.]*)?$")


def _temp_file(path: Path) -> Path:
    """A new empty temporary file next to ``path`` (see :data:`TEMP_NAME`), readable as usual."""
    for attempt in range(3):
        path.parent.mkdir(parents=True, exist_ok=True)
        try:
            fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=f".{os.getpid()}.tmp{path.suffix}",
                                       dir=path.parent)
            break
        except FileNotFoundError:  # the folder was removed in between (a failed writer's clean-up)
            if attempt == 2:
                raise
    os.close(fd)
    # mkstemp makes the file private (0600); results are ordinary files, readable as usual.
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    return Path(tmp)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on success rename it onto ``path``.

    The temporary name keeps the suffix of ``path`` so that writers which choose a format by
    suffix (matplotlib, OpenCV, numpy) still work, and holds the writer's process id
    (:data:`TEMP_NAME`, :func:`sweep_stale`). On an exception the temporary file is removed and
    ``path`` is left untouched.
    """
    path = Path(path)
    tmp_path = None
    try:
        # A stop (SIGTERM, Ctrl-C) that came between creating the file and naming it here would
        # leave the file behind: it waits until tmp_path is set, and is then raised, below.
        with sigterm_deferred():
            tmp_path = _temp_file(path)
        yield tmp_path
        os.replace(tmp_path, path)
    except BaseException as err:
        if tmp_path is not None:
            tmp_path.unlink(missing_ok=True)
        if _is_full(err):  # in the write, or no inode left for the temporary file
            raise disk_full(path, err) from None
        raise


class DiskFullError(OSError):
    """A write that found its file system full (ENOSPC, or the user's quota: EDQUOT); its
    ``filename`` is the file, its ``strerror`` says how much space is free there and what to do,
    so that :func:`one_line` makes the command's one line of it."""


def _is_full(err: BaseException) -> bool:
    return isinstance(err, OSError) and not isinstance(err, DiskFullError) \
        and err.errno in (errno.ENOSPC, errno.EDQUOT)


def disk_full(path: str | os.PathLike, err: OSError | None = None) -> DiskFullError:
    """The :class:`DiskFullError` of a write of ``path`` that ran out of space: it names the file
    and the bytes still free on its file system (``err``: the original error, for its errno)."""
    existing = Path(path).parent
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    try:
        free = f"{shutil.disk_usage(existing).free / 1e6:.1f} MB free there"
    except OSError:
        free = "free space unknown"
    code = err.errno if err is not None and err.errno else errno.ENOSPC
    return DiskFullError(code, f"no space left on its file system ({free}); free some space there or "
                               "write to another disk", str(path))


def write_text(path: str | os.PathLike, text: str) -> Path:
    """Atomically write ``text`` (UTF-8) to ``path``; returns the path."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def copy_file(src: str | os.PathLike, dst: str | os.PathLike) -> Path:
    """Copy ``src`` to ``dst`` atomically (temporary file + rename); a ``dst`` that already holds
    the same bytes is left alone, so its modification time stays. Returns ``dst``."""
    src, dst = Path(src), Path(dst)
    if dst.exists() and dst.read_bytes() == src.read_bytes():
        return dst
    with atomic_path(dst) as tmp:
        shutil.copyfile(src, tmp)
    return dst


def read_json(path: str | os.PathLike, kind: type | None = None):
    """The parsed JSON of ``path``, or ``None`` if it is missing, truncated or not JSON, or (with
    ``kind``, e.g. ``dict``) valid JSON of another shape: a record that is not what its reader
    expects is as unusable as a damaged one, and is made again like one."""
    try:
        value = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return None if kind is not None and not isinstance(value, kind) else value


def read_text(path: str | os.PathLike, remedy: str) -> str:
    """The UTF-8 text of ``path``; a ValueError naming the file, what is wrong with it (not
    UTF-8, unreadable) and ``remedy`` (what to do) otherwise."""
    from sfaloc.paths import shown

    try:
        return Path(path).read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ValueError(f"{shown(path)} is not UTF-8 text (damaged); {remedy}") from None
    except OSError as err:
        raise ValueError(f"{shown(path)} cannot be read ({err.strerror}); {remedy}") from None


def package_versions() -> dict:
    """Versions of Python and of the packages that decide this project's results (for manifests
    and provenance files); ``None`` for a package that is not installed."""
    import importlib.metadata as md
    import sys

    out = {"python": sys.version.split()[0]}
    for pkg in ("numpy", "scipy", "opencv-python-headless", "MDP", "matplotlib", "bpy", "sfaloc"):
        try:
            out[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            out[pkg] = None
    return out


def write_json(path: str | os.PathLike, obj: Any) -> Path:
    """Atomically write ``obj`` as indented, key-sorted JSON (stable bytes for equal content)."""
    return write_text(path, json.dumps(obj, indent=2, sort_keys=True) + "\n")


def write_npz(path: str | os.PathLike, **arrays: np.ndarray) -> Path:
    """Atomically write arrays to an uncompressed ``.npz`` file with reproducible bytes.

    ``numpy.savez`` stamps each member with the current time, so two runs that compute the
    same arrays would write different files. We write the same format (a zip of ``.npy``
    members, readable by ``numpy.load``) with a fixed timestamp and sorted member order.
    """
    import numpy as np  # here: commands that write only text and json start without numpy

    with atomic_path(path) as tmp:
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_STORED, allowZip64=True) as zf:
            for name in sorted(arrays):
                info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
                info.external_attr = 0o644 << 16
                with zf.open(info, "w", force_zip64=True) as fh:
                    np.lib.format.write_array(fh, np.asanyarray(arrays[name]), allow_pickle=False)
    return Path(path)


def sha256(path: str | os.PathLike, chunk: int = 1 << 20) -> str:
    """Hex SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while block := fh.read(chunk):
            h.update(block)
    return h.hexdigest()


# --- what the entry points use: stale temporaries, where they may write --------------------------

def sweep_stale(folder: str | os.PathLike, recursive: bool = False) -> list[Path]:
    """Remove the temporary files of atomic writes in ``folder`` whose writer is dead.

    A temporary file is one named as :func:`atomic_path` names them (:data:`TEMP_NAME`); its
    writer is the process whose id the name holds. Files of live processes, files named
    otherwise and sub-folders (unless ``recursive``) are left alone; a missing folder is
    nothing to sweep. Returns the removed paths, sorted.

    The liveness check is local: a folder shared by several machines (a network disk) should
    be swept only where no other machine writes into it.
    """
    folder = Path(folder)
    if not folder.is_dir():
        return []
    removed = []
    for p in sorted(folder.rglob(".*") if recursive else folder.glob(".*")):
        m = TEMP_NAME.match(p.name)
        if m is None or not p.is_file() or p.is_symlink() or pid_alive(int(m.group("pid"))):
            continue
        try:
            p.unlink()
        except FileNotFoundError:  # swept by another process just now
            continue
        removed.append(p)
    return removed


class Busy(RuntimeError):
    """Raised by :func:`exclusive_lock`: another live process holds the lock; ``pid`` is its
    process id (None if it has not written it yet)."""

    def __init__(self, path: Path, pid: int | None):
        super().__init__(f"{path} is locked by process {pid if pid is not None else '(unknown)'}")
        self.path, self.pid = path, pid


@contextlib.contextmanager
def exclusive_lock(path: str | os.PathLike, wait: bool = False, on_wait=None) -> Iterator[Path]:
    """Hold an exclusive ``flock`` on the file ``path`` (created, holding this process's id) for
    the ``with`` block, or raise :class:`Busy` at once if another process holds it.

    ``wait=True``: instead of raising, wait until the other process lets go; ``on_wait(pid)`` is
    called once before waiting (``pid``: the holder's process id, None if not yet written), so
    the caller can say what it waits for.

    The kernel releases the lock when its holder ends, however it ends (SIGKILL too), so a file
    left by a killed holder blocks nothing; the holder removes the file on exit. The lock is
    advisory and local to one machine (flock over NFS may not reach other clients)."""
    path = Path(path)
    told = False
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)  # not inherited by child processes
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            text = os.pread(fd, 32, 0).decode(errors="replace").strip()
            holder = int(text) if text.isdigit() else None
            if not wait:
                os.close(fd)
                raise Busy(path, holder) from None
            try:
                if on_wait is not None and not told:
                    told = True
                    on_wait(holder)
                fcntl.flock(fd, fcntl.LOCK_EX)  # Ctrl-C still interrupts the wait
            except BaseException:
                os.close(fd)
                raise
        # The last holder removes the file before it unlocks: if it did so after we opened it, the
        # inode we hold is no longer the lock file, and another process may lock the new one.
        try:
            on_disk = os.stat(path)
        except FileNotFoundError:
            on_disk = None
        held = os.fstat(fd)
        if on_disk is not None and (on_disk.st_ino, on_disk.st_dev) == (held.st_ino, held.st_dev):
            break
        os.close(fd)
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)  # at the start: a waiter has read from this fd
        yield path
    finally:
        path.unlink(missing_ok=True)  # before the unlock, see above
        os.close(fd)


class TargetError(ValueError):
    """An output path the command cannot write (see :func:`check_target`)."""


def check_target(path: str | os.PathLike, option: str, folder: bool = False, remedy: str | None = None) -> Path:
    """Check, before anything is written, that ``path`` can be written: as a file, or as a folder
    (``folder=True``) that the command fills. Returns the resolved path.

    Raises :class:`TargetError` naming ``option`` (how the user gave the path, e.g. ``--out``),
    the culprit and the remedy (``remedy``, default "choose another <option>"), when ``path`` is
    a folder where a file belongs or a file where a folder belongs, when one of the folders
    above it is a file, or when the nearest existing folder above it cannot be written into.
    """
    from sfaloc.paths import shown

    remedy = remedy or f"choose another {option}"
    path = Path(path).resolve()
    if folder and path.exists() and not path.is_dir():
        raise TargetError(f"{option} {shown(path)} is a file, not a folder; {remedy} or move that file away")
    if not folder and path.is_dir():
        raise TargetError(f"{option} {shown(path)} is a folder; give the path of a file in it")
    existing = path if folder and path.is_dir() else path.parent
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise TargetError(f"{option} {shown(path)}: {shown(existing)} is a file, not a folder (it is a file where a "
                          f"folder belongs); {remedy} or move that file away")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise TargetError(f"{option} {shown(path)}: the folder {shown(existing)} is not writable; "
                          f"{remedy} or make the folder writable")
    return path


def make_dirs(folder: str | os.PathLike) -> list[Path]:
    """Create ``folder`` and its missing parents; returns those it created, outermost first, for
    :func:`remove_empty` to take back if the command fails."""
    folder = Path(folder)
    missing = []
    p = folder
    while not p.exists():
        missing.append(p)
        p = p.parent
    folder.mkdir(parents=True, exist_ok=True)
    return missing[::-1]


def remove_empty(folders: Iterable[Path]) -> None:
    """Remove the folders of :func:`make_dirs` that are empty, innermost first (a folder another
    writer has put a file into in the meantime stays)."""
    for p in sorted(folders, key=lambda q: len(Path(q).parts), reverse=True):
        with contextlib.suppress(OSError):
            Path(p).rmdir()


def one_line(err: BaseException) -> str:
    """The first line of an exception's message (its class name if it has none), for the
    ``error: ...`` line of a command; an :class:`OSError` names its file."""
    if isinstance(err, OSError) and err.strerror:
        from sfaloc.paths import shown

        where = f"{shown(err.filename)}: " if err.filename else ""
        return f"{where}{err.strerror}"
    text = str(err).strip()
    return text.splitlines()[0] if text else type(err).__name__
