"""Generating a dataset: claim its folder, render every missing view (resuming from the journal),
then assemble the recordings (:mod:`sfaloc.world.dataset.assemble`)."""
from __future__ import annotations

import contextlib
import hashlib
import itertools
import shutil
from pathlib import Path
from typing import Iterator

import numpy as np

from sfaloc import atomic
from sfaloc.cache import DAMAGED, digest, discard_damaged
from sfaloc.paths import shown
from sfaloc.progress import progress
from sfaloc.world.dataset.assemble import assemble
from sfaloc.world.dataset.budget import MAX_RENDER_HOURS, check_budget, seconds_per_view
from sfaloc.world.dataset.spec import DatasetError, DatasetSpec, identity, make_plan, profile_spec, recorded_identity
from sfaloc.world.dataset.store import (Dataset, dataset_folder, is_complete, load_dataset, read_manifest, top_extent,
                                        valid_frames, verify_dataset, write_bytes)
from sfaloc.world.dataset.views import BLOCK, blocks, render_frames, render_top, sampling_seed, spec_renderer


def _check_folder(path: Path) -> None:
    """DatasetError, before anything is written, when ``path`` (or a folder above it) is a file or
    its nearest existing folder cannot be written."""
    try:
        atomic.check_target(path, "dataset folder", folder=True,
                            remedy="give the dataset another name in the profile, set SFALOC_DATA to another data folder")
    except atomic.TargetError as err:
        raise DatasetError(str(err)) from None


def _unwritable(path: Path, err: PermissionError) -> DatasetError:
    """What the check cannot foresee (e.g. run as root on a read-only disk), in one sentence."""
    return DatasetError(f"cannot write the dataset folder {path}: permission denied on {err.filename or path}; "
                        "make it writable (or set SFALOC_DATA to a writable data folder)")


def lock_file(path: Path) -> Path:
    """The lock file of dataset folder ``path``: ``.<name>.lock`` beside it (not inside, so that
    the folder holds only the dataset and ``--overwrite`` can replace it whole)."""
    return path.parent / f".{path.name}.lock"


@contextlib.contextmanager
def render_lock(path: Path) -> Iterator[None]:
    """Hold the lock of dataset folder ``path`` (:func:`lock_file`, :func:`sfaloc.atomic.exclusive_lock`)
    for a whole render, so that two renders of one folder never share its journal; DatasetError
    at once, naming the other process, while another holds it."""
    held = contextlib.ExitStack()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        held.enter_context(atomic.exclusive_lock(lock_file(path)))
    except PermissionError as err:
        raise _unwritable(path, err) from None
    except atomic.Busy as busy:
        pid = busy.pid if busy.pid is not None else "unknown"
        raise DatasetError(f"another render of {shown(path)} is running (pid {pid}); wait for it or stop it") from None
    with held:
        yield


def _recorded(path: Path) -> dict | None:
    """The identity ``path`` records: its ``spec.json``, or, where that is missing or of another
    shape, its manifest's (a complete dataset whose claim record was damaged is still ours)."""
    old = atomic.read_json(path / "spec.json", dict)
    if old is None or not isinstance(old.get("spec"), dict):
        manifest = read_manifest(path)
        old = None if manifest is None else {
            k: manifest[k] for k in ("format_version", "spec", "plan_hash", "render_version", "code_hash") if k in manifest}
    return old


def _claim_folder(path: Path, spec: DatasetSpec, overwrite: bool) -> None:
    """Make ``path`` hold (part of) exactly this dataset, or refuse (DatasetError, nothing touched).

    A folder made with the same parameters by another renderer version (or plan, or storage
    format) is stale: it is replaced, since nothing can use it. One made with other parameters
    is another dataset: it is replaced only with ``overwrite``."""
    ident = identity(spec)
    spec_file = path / "spec.json"
    _check_folder(path)
    if path.exists() and any(path.iterdir()):
        old = _recorded(path)
        recorded = recorded_identity(old)
        if recorded != ident:
            stale = recorded is not None and recorded.get("spec") == ident["spec"]
            if recorded is None:  # no dataset's record: not ours to delete, --overwrite or not
                raise DatasetError(
                    f"{path} is not empty and holds no dataset (no readable spec.json), so it is not replaced "
                    f"even with --overwrite; move it away, or give the dataset another name in the profile.")
            if stale:
                print(f"{path.name}: {_describe_difference(old, ident)}: rendering it again", flush=True)
            elif not overwrite:
                what = _describe_difference(old, ident)
                raise DatasetError(
                    f"{path} already holds a different dataset ({what}). Pass --overwrite "
                    f"(overwrite=True) to replace it, or give this one another name in the profile.")
            shutil.rmtree(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
        if atomic.read_json(spec_file, dict) != ident:  # also turns a legacy record into today's form
            atomic.write_json(spec_file, ident)
    except PermissionError as err:
        raise _unwritable(path, err) from None


def _describe_difference(old: dict, new: dict) -> str:
    """What differs between a folder's recorded identity and the one asked for, in words: the
    parameters first; the code is blamed only where the parameters are the same."""
    old = recorded_identity(old) or {}
    spec = old.get("spec") if isinstance(old.get("spec"), dict) else {}  # a record of another shape: nothing
    diffs = [f"{k}: {spec.get(k)!r} there, {v!r} asked" for k, v in new["spec"].items() if spec.get(k) != v]
    if not diffs:
        if old.get("render_version") != new["render_version"]:
            diffs.append(f"rendered by renderer version {old.get('render_version', 'unknown')}, this code renders "
                         f"version {new['render_version']}")
        if old.get("plan_hash") != new["plan_hash"]:
            diffs.append("the same parameters now draw another scene, route or conditions (generator code changed)")
    if old.get("format_version") != new["format_version"]:
        diffs.append("another storage format")
    return "; ".join(diffs) or "different identity"


def _duration(seconds: float) -> str:
    return f"{seconds:.0f} s" if seconds < 90 else f"{seconds / 60:.0f} min"


class _LocalViews:
    """The views of a dataset rendered in this process (the default): one Renderer for all."""

    def __init__(self, scene, spec: DatasetSpec, routes, conditions, threads: int, block: int = BLOCK):
        self.routes, self.conditions, self.block = routes, conditions, block
        self.renderer = spec_renderer(spec, scene, threads)

    def top_view(self) -> tuple[bytes, tuple[float, ...]]:
        return render_top(self.renderer, self.conditions)

    def views(self, todo) -> Iterator[tuple[int, int, bytes]]:
        """(recording, frame, PNG bytes) of every view of ``todo``, rendered block by block (a stop
        loses at most the block being rendered)."""
        for c, frames in blocks(todo, self.block):
            for f, data in render_frames(self.renderer, c, self.conditions[c], self.routes[c], frames):
                yield c, f, data

    def close(self) -> None:
        self.renderer.close()


def holds(path: Path, spec: DatasetSpec) -> bool:
    """True when the folder ``path`` holds this very dataset, finished and intact: the identity of
    ``spec`` (spec, plan, renderer version: the bytes a render here would give) on record, and
    every file and view checked (:func:`sfaloc.world.dataset.store.is_complete`)."""
    return (path.is_dir() and is_complete(path)
            and recorded_identity(atomic.read_json(path / "spec.json", dict)) == identity(spec))


def generate_dataset(name: str, spec: DatasetSpec, overwrite: bool = False, threads: int = 2,
                     max_new_frames: int | None = None, show_progress: bool = True,
                     root: Path | str | None = None, workers: int | None = None, scheduler: str | None = None,
                     shared_fs: bool | None = None, block: int = BLOCK, max_hours: float = MAX_RENDER_HOURS) -> Path:
    """Render (or finish rendering) dataset ``name`` under ``data/`` (or ``<root>/``) and return
    its folder.

    A complete dataset with this identity (spec, plan, render version) is left as it is
    (returns at once, after sweeping temporary files of killed writers). An incomplete one
    resumes where it stopped; one whose recordings were assembled by other assembling code is
    re-assembled from its kept frames. ``max_new_frames`` stops after that many new renders (the
    dataset stays incomplete: used to test resumption).

    Where the views are rendered: in this process (default, ``threads`` Blender threads), or on a
    Dask cluster (:mod:`sfaloc.world.dataset.cluster`): a local one of ``workers`` processes, or
    the running one whose scheduler is at ``scheduler``, in tasks of ``block`` views; ``threads``
    is then per worker (0: each worker's core count), and ``shared_fs`` says whether the workers
    write the images into the dataset folder themselves (default: yes for a local cluster, no
    for a scheduler; refused without a cluster). The dataset is byte-identical either way.

    Before anything is written: the spec and options are checked, the memory, disk and render
    time the dataset needs are estimated and refused when they exceed what this machine has or
    ``max_hours`` (:func:`sfaloc.world.dataset.budget.check_budget`), and a scheduler must answer.
    The whole run then holds the folder's lock (:func:`render_lock`): a second render of the same
    folder is refused while the first runs.

    Raises ValueError for a bad spec, name or option or one too large for this machine, and
    DatasetError when the folder holds a different dataset, cannot be written or is being
    rendered by another process, or the cluster cannot be reached or is lost (the next call
    resumes).
    """
    spec.validate()
    if isinstance(threads, bool) or not isinstance(threads, int) or threads < (0 if workers or scheduler else 1):
        raise ValueError(f"threads must be an integer >= 1, got {threads!r}")
    if workers is not None and scheduler is not None:
        raise ValueError("give workers (a local cluster) or scheduler (a running one), not both")
    local = workers is None and scheduler is None
    if local and shared_fs is not None:
        raise ValueError("--shared-fs/--no-shared-fs only apply to rendering on a Dask cluster; give --workers N or "
                         "--scheduler ADDRESS with it, or leave it out to render here")
    if workers is not None:
        from sfaloc.world.dataset.cluster import check_workers

        check_workers(workers)
    blocks(((0, 0),), block)  # a bad block size is refused before anything is written
    path = dataset_folder(name, root)
    _check_folder(path)
    # before the plan is drawn (a huge spec's plan alone can fill the memory) and any folder claimed
    check_budget(spec, path, threads, workers, cluster=scheduler is not None, max_hours=max_hours)
    if scheduler is not None:
        from sfaloc.world.dataset.cluster import check_scheduler

        check_scheduler(scheduler)
    if local and not holds(path, spec):
        import importlib.util

        if importlib.util.find_spec("bpy") is None:  # refuse before writing anything
            from sfaloc.world.render import BpyMissingError

            raise BpyMissingError("bpy (Blender as a Python module) is not installed, so the dataset cannot be "
                                  "rendered. Run `make venv` (installs bpy==5.0.1 from requirements.lock; needs "
                                  "Python 3.11) and use .venv/bin/python.")
    with render_lock(path):
        _claim_folder(path, spec, overwrite)
        omni_folders = [path / "omni" / f"c{c:02d}" for c in range(spec.n_conditions)]
        for folder in [path, *omni_folders]:  # temp files of a run killed mid-write, complete dataset or not
            atomic.sweep_stale(folder)
        if not is_complete(path):
            _fill(name, path, spec, omni_folders, threads, max_new_frames, show_progress, workers, scheduler,
                  shared_fs, block)
    return path


def _fill(name: str, path: Path, spec: DatasetSpec, omni_folders: list[Path], threads: int,
          max_new_frames: int | None, show_progress: bool, workers: int | None, scheduler: str | None,
          shared_fs: bool | None, block: int) -> None:
    """Render the views the claimed folder ``path`` lacks and assemble it (see :func:`generate_dataset`)."""
    local = workers is None and scheduler is None
    scene, routes, conditions, odometry = make_plan(spec)

    todo = []
    for c, folder in enumerate(omni_folders):
        folder.mkdir(parents=True, exist_ok=True)
        valid = valid_frames(folder)
        journal = folder / "frames.json"
        if journal.exists() and atomic.read_json(journal, dict) != valid:
            atomic.write_json(journal, valid)  # entries of damaged views or of another shape go
        todo += [(c, f) for f in range(len(routes[c])) if f"f{f:03d}.png" not in valid]
    need_top = not (path / "top_view.png").exists() or top_extent(path) is None
    if todo:  # say so before a render that may take half an hour starts
        total = sum(len(r) for r in routes)
        state = "missing" if len(todo) == total else f"incomplete ({total - len(todo)} of {total} views on disk)"
        where = ("" if local else f" on {workers} local Dask workers" if workers else f" on the Dask cluster at {scheduler}")
        guess = "" if not local else f", roughly {_duration(len(todo) * seconds_per_view(spec.resolution, spec.spp, threads))}"
        print(f"dataset {name!r} {state}: rendering {len(todo)} views at {spec.resolution} px, {spec.spp} spp"
              f"{where}{guess}; an interrupted render resumes where it stopped", flush=True)
    if todo or need_top:
        with contextlib.ExitStack() as stack:
            if local:
                source = _LocalViews(scene, spec, routes, conditions, threads, block)
                stack.callback(source.close)
            else:
                from sfaloc.world.dataset.cluster import ClusterViews, cluster_client

                client = stack.enter_context(cluster_client(workers=workers, scheduler=scheduler))
                source = ClusterViews(client, spec, path, threads, shared_fs=bool(workers) if shared_fs is None
                                      else shared_fs, block=block)
                # a worker killed mid-write leaves a temporary file (its pid is dead once it is restarted)
                stack.callback(lambda: [atomic.sweep_stale(f) for f in omni_folders])
            if need_top:
                data, extent = source.top_view()
                write_bytes(path / "top_view.png", data)
                atomic.write_json(path / "top_view.json", {"extent": [float(e) for e in extent],
                                                           "sha256": atomic.sha256(path / "top_view.png")})
            finished = source.views(todo)
            if max_new_frames is not None:
                finished = itertools.islice(finished, max_new_frames)
            for c, f, data in (progress(finished, total=len(todo), desc=f"rendering {name}")
                               if show_progress else finished):
                store_view(omni_folders[c], f, data)
            if max_new_frames is not None and max_new_frames < len(todo):
                return
    assemble(path, spec, scene, routes, conditions, odometry)


def store_view(folder: Path, f: int, data: bytes) -> None:
    """Keep view ``f``'s PNG bytes in ``folder`` (unless a worker wrote the same file already)
    and enter its checksum in the journal (after the file: a journal entry always has its file)."""
    name = f"f{f:03d}.png"
    target = folder / name
    if not (target.exists() and target.read_bytes() == data):
        write_bytes(target, data)
    journal = atomic.read_json(folder / "frames.json", dict) or {}
    journal[name] = hashlib.sha256(data).hexdigest()
    atomic.write_json(folder / "frames.json", journal)


def render_extra_views(ds: Dataset, poses: np.ndarray, condition=0, threads: int = 2) -> np.ndarray:
    """Omnidirectional views of ``ds``'s scene at arbitrary ``poses`` (K, 3) under one condition.

    For measurements the route does not contain (e.g. one place seen at several headings, or
    beside the route under fog: :mod:`sfaloc.world.probes`). ``condition``: the index of one of
    the dataset's recordings (its condition), or a :class:`~sfaloc.world.conditions.Condition`.
    The renders use the dataset's own scene, resolution and samples, a sampling seed of their own
    (:func:`~sfaloc.world.dataset.views.sampling_seed`), and are cached in
    ``data/<name>/extra/`` keyed by the poses, the condition and the dataset's identity (one file
    per call: an interrupted call renders its views again, the calls before it are kept).
    Returns (K, R, R, 3) uint8 RGB. :func:`render_extra_view_sets` renders several such sets.
    """
    return render_extra_view_sets(ds, [(poses, condition)], threads)[0]


def render_extra_view_sets(ds: Dataset, sets, threads: int = 2) -> list[np.ndarray]:
    """:func:`render_extra_views` of every ``(poses, condition)`` pair of ``sets``, in order: one
    (K_i, R, R, 3) uint8 array per set, the same bytes as a call per set (each set is cached in its
    own file), but the sets not cached yet are rendered by one renderer, whose start (the scene
    built in Blender, about a second) is paid once."""
    from sfaloc.world.conditions import Condition

    scene, _, conditions, _ = make_plan(ds.spec)
    todo, out = [], []
    for poses, condition in sets:
        poses = np.asarray(poses, dtype=float).reshape(-1, 3)
        if not np.all(np.isfinite(poses)):
            raise ValueError("poses must be finite (x, y, yaw) rows")
        if isinstance(condition, Condition):
            cond = condition
        elif isinstance(condition, (int, np.integer)) and not isinstance(condition, bool) \
                and 0 <= condition < ds.spec.n_conditions:
            cond = conditions[int(condition)]
        else:
            raise ValueError(f"condition must be a recording index in 0..{ds.spec.n_conditions - 1} or a "
                             f"Condition, got {condition!r}")
        cond_key = cond.identity_dict() if isinstance(condition, Condition) else int(condition)
        rounded = np.round(poses, 6).tolist()
        key = digest({"poses": rounded, "condition": cond_key, "identity": identity(ds.spec)}, 20)
        path = ds.path / "extra" / f"views-{key}.npz"
        views = None
        if path.exists():
            try:
                with np.load(path, allow_pickle=False) as z:
                    views = z["views"]
            except DAMAGED as err:
                discard_damaged(path, err)  # render again
        if views is None:
            # Their own sampling noise, not a recording's (sampling_seed says why); a condition gives
            # the same views whether it is named by its recording or given as a Condition.
            own = digest({"poses": rounded, "condition": cond.identity_dict()}, 20)
            seed = sampling_seed(ds.spec.seed, "extra " + own)
            todo.append((len(out), poses, cond, seed, path))
        out.append(views)
    if todo:
        with spec_renderer(ds.spec, scene, threads) as r:
            for k, poses, cond, seed, path in todo:
                r.apply_condition(cond)
                views = np.stack([v for i in range(0, len(poses), BLOCK)
                                  for v in r.render_views(poses[i:i + BLOCK], seed=seed)])
                atomic.write_npz(path, views=views)  # each set as it is done: an interruption keeps it
                out[k] = views
    return out


def ensure_dataset(name: str, profile: str = "quick", threads: int = 2, root: Path | str | None = None) -> Dataset:
    """Load dataset ``name``; if it is missing or incomplete, generate it with ``profile``'s spec
    for that name.

    Notebooks after 01 call this, so that each can be opened on its own; under ``make`` the
    dataset already exists and this only loads it.
    """
    path = dataset_folder(name, root)
    m = read_manifest(path)
    if m is None or verify_dataset(name, views=False, root=root):
        # An existing dataset is redone with its own spec (damaged: only the damaged files; made
        # by another renderer version: replaced whole); a missing one is made with the profile's.
        spec = DatasetSpec.from_dict(m["spec"]) if m is not None else profile_spec(profile, name)[1]
        generate_dataset(name, spec, threads=threads, overwrite=m is not None, root=root)
    return load_dataset(name, root=root)
