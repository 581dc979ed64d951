"""The dataset on disk: the loaded types, the files' helpers, the resume journal, verifying and
loading a folder under ``data/`` (or under any ``root``, the seam the tests use)."""
from __future__ import annotations

import hashlib
import json
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sfaloc import atomic
from sfaloc.paths import check_dataset_name, dataset_dir
from sfaloc.world.dataset.spec import DatasetError, DatasetSpec, assembly_identity, identity, recorded_identity


def dataset_folder(name: str, root: Path | str | None = None) -> Path:
    """Folder of dataset ``name``: ``<root>/<name>``, by default under ``data/``
    (:func:`sfaloc.paths.dataset_dir`). Raises ValueError for a name that is no plain folder name."""
    check_dataset_name(name)
    return Path(root) / name if root is not None else dataset_dir(name)


@dataclass
class Recording:
    """One traversal of the route under one condition.

    Attributes:
        index: recording number (0-based).
        condition: the :class:`sfaloc.world.conditions.Condition` it was rendered under.
        panoramas: (N, 60, 600) uint8 grey panoramas.
        panoramas_rgb: (N, 60, 600, 3) uint8 RGB panoramas.
        poses: (N, 3) true (x [m], y [m], yaw [rad]); N may differ between recordings that drive
            their own paths (``route_noise`` > 0).
        odometry: (N, 3) odometry (x, y, yaw); equals ``poses`` when the noise is 0.
        omni_dir: folder of the omnidirectional PNGs of this recording.
    """

    index: int
    condition: object
    panoramas: np.ndarray
    panoramas_rgb: np.ndarray
    poses: np.ndarray
    odometry: np.ndarray
    omni_dir: Path

    def omni(self, frame: int) -> np.ndarray:
        """The omnidirectional view of ``frame`` as (R, R, 3) uint8 RGB."""
        return read_png(self.omni_dir / f"f{frame:03d}.png")

    def __len__(self) -> int:
        return len(self.poses)


@dataclass
class Dataset:
    """A complete, verified dataset as loaded by :func:`load_dataset`."""

    name: str
    path: Path
    spec: DatasetSpec
    manifest: dict
    recordings: list[Recording] = field(default_factory=list)

    @property
    def same_poses(self) -> bool:
        """True when every recording visits the same poses (``route_noise`` 0, the paper's simulation)."""
        first = self.recordings[0].poses
        return all(r.poses.shape == first.shape and np.array_equal(r.poses, first) for r in self.recordings)

    @property
    def positions(self) -> np.ndarray:
        """(N, 2) true positions of the route, the same in every recording. A dataset whose
        recordings drive their own paths has no such list: ValueError (use each recording's
        ``poses``)."""
        if not self.same_poses:
            raise ValueError(f"the recordings of dataset {self.name!r} drive their own paths (route_noise "
                             f"{self.spec.route_noise} m), so there is no one list of positions: use "
                             "recording.poses of each recording")
        return self.recordings[0].poses[:, :2]

    def odometry(self, r: int, level: float | None = None) -> np.ndarray:
        """(N, 3) odometry of recording ``r``: as stored (``level`` None), or the same recording's
        wheel odometry drawn at another error ``level`` (:func:`~sfaloc.world.dataset.spec.recording_odometry`)."""
        rec = self.recordings[r]
        if level is None:
            return rec.odometry
        from sfaloc.world.dataset.spec import recording_odometry
        from sfaloc.world.trajectory import Trajectory

        route = Trajectory(xy=rec.poses[:, :2], yaw=rec.poses[:, 2], shape=self.spec.shape)
        return recording_odometry(self.spec, r, route, rec.condition, level)

    def top_view(self) -> tuple[np.ndarray, tuple[float, float, float, float]]:
        """(image (H, W, 3) uint8, extent (xmin, xmax, ymin, ymax) in metres) of the scene."""
        info = self.manifest["top_view"]
        return read_png(self.path / "top_view.png"), tuple(info["extent"])


def encode_png(rgb: np.ndarray, compression: int | None = None) -> bytes:
    """The PNG file bytes of the (H, W, 3) uint8 RGB image ``rgb`` (``compression`` 0..9, default
    OpenCV's): what :func:`write_png` writes, and what a render worker sends back."""
    import cv2

    flags = [] if compression is None else [cv2.IMWRITE_PNG_COMPRESSION, int(compression)]
    ok, buf = cv2.imencode(".png", np.ascontiguousarray(rgb[..., ::-1]), flags)
    if not ok:
        raise DatasetError(f"could not encode a {rgb.shape} image as PNG")
    return buf.tobytes()


def write_bytes(path: Path, data: bytes) -> str:
    """Write ``data`` to ``path`` atomically (temporary file + rename); returns its SHA-256."""
    with atomic.atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return hashlib.sha256(data).hexdigest()


def write_png(path: Path, rgb: np.ndarray, compression: int | None = None) -> str:
    """Write the (H, W, 3) uint8 RGB image ``rgb`` to ``path`` atomically as PNG (``compression``
    0..9, default OpenCV's); returns the SHA-256 of the file's bytes."""
    return write_bytes(path, encode_png(rgb, compression))


def read_png(path: Path) -> np.ndarray:
    """The PNG at ``path`` as (H, W, 3) uint8 RGB; DatasetError if it is missing or damaged."""
    import cv2

    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if img is None:
        raise DatasetError(f"cannot read image {path}: missing or damaged; regenerate the dataset")
    return img[..., ::-1].copy()


#: The name of a view's file in its recording's folder (``f007.png``): the only journal entries that count.
FRAME_NAME = re.compile(r"^f[0-9]{3,}\.png$")


def valid_frames(folder: Path) -> dict:
    """The journal of finished frames whose PNG still matches its checksum (a journal of another
    shape, or an entry that is not a frame's name and digest, counts as no entry)."""
    journal = atomic.read_json(folder / "frames.json", dict) or {}
    valid = {}
    for name, digest in journal.items():
        f = folder / name
        if FRAME_NAME.match(name) and isinstance(digest, str) and f.is_file() and atomic.sha256(f) == digest:
            valid[name] = digest
    return valid


def top_extent(path: Path) -> list[float] | None:
    """The top view's extent [xmin, xmax, ymin, ymax] (m) that ``path/top_view.json`` records, or
    None when it is missing or of another shape (the top view is then rendered again)."""
    record = atomic.read_json(Path(path) / "top_view.json", dict)
    extent = record.get("extent") if record is not None else None
    if not isinstance(extent, list) or len(extent) != 4 or not all(
            isinstance(e, (int, float)) and not isinstance(e, bool) for e in extent):
        return None
    return [float(e) for e in extent]


def view_problems(path: Path, manifest: dict) -> list[str]:
    """The rendered views of a dataset that are missing or do not match their recording's journal
    (``omni/cNN/frames.json``), one line per recording that has any."""
    n_frames = frame_counts(manifest)
    problems = []
    for c in range(len(n_frames)):
        journal = path / "omni" / f"c{c:02d}" / "frames.json"
        if journal.exists() and atomic.read_json(journal, dict) is None:
            problems.append(f"omni/c{c:02d}/frames.json is not a journal (not a JSON object of view checksums); "
                            "a rerun renders the recording's views again")
        valid = valid_frames(path / "omni" / f"c{c:02d}")
        bad = [f"f{f:03d}.png" for f in range(int(n_frames[c])) if f"f{f:03d}.png" not in valid]
        if bad:
            shown = ", ".join(bad[:3]) + (f" and {len(bad) - 3} more" if len(bad) > 3 else "")
            problems.append(f"omni/c{c:02d}: view(s) {shown} missing or damaged (checksum against frames.json)")
    return problems


def _count(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v >= 0


def frame_counts(manifest: dict) -> list[int]:
    """The number of views of each recording a manifest (of :func:`read_manifest`'s shape)
    records; manifests made before recordings had their own paths: ``n_poses`` each."""
    n = manifest.get("n_frames")
    if n is not None:
        return list(n)
    spec = manifest["spec"]
    return [spec.get("n_poses", 0) if _count(spec.get("n_poses")) else 0] * manifest["n_recordings"]


def read_manifest(path: Path) -> dict | None:
    """``path/manifest.json`` when it has a manifest's shape (a ``spec`` mapping, ``checksums``
    from file names to digests, ``n_recordings`` and ``n_frames`` counts, a ``top_view`` extent),
    else None: a record of another shape is as unusable as a damaged one, and is made again like
    one."""
    m = atomic.read_json(Path(path) / "manifest.json", dict)
    if m is None or not isinstance(m.get("spec"), dict) or not isinstance(m.get("checksums"), dict) \
            or not all(isinstance(k, str) and isinstance(v, str) for k, v in m["checksums"].items()):
        return None
    n_frames = m.get("n_frames")
    if not _count(m.get("n_recordings")) or (n_frames is not None and not (
            isinstance(n_frames, list) and len(n_frames) == m["n_recordings"] and all(map(_count, n_frames)))):
        return None
    top = m.get("top_view")
    if not isinstance(top, dict) or not isinstance(top.get("extent"), list) or len(top["extent"]) != 4:
        return None
    return m


def is_complete(path: Path) -> bool:
    """True when ``path`` holds a finished dataset whose every file and view is intact and whose
    recordings were assembled by today's assembling code (the spec is not compared here)."""
    m = read_manifest(path)
    return (bool(m) and m.get("assembly_hash") == assembly_identity()
            and all((path / f).exists() and atomic.sha256(path / f) == d for f, d in m["checksums"].items())
            and not view_problems(path, m))


def identity_problems(manifest: dict) -> list[str]:
    """Why a finished dataset no longer is what its own spec makes today (empty: it still is)."""
    spec = manifest.get("spec")
    try:
        want = identity(DatasetSpec.from_dict(spec).validate())
    except (TypeError, ValueError) as err:
        return [f"its spec.json/manifest records a spec this code cannot read ({err})"]
    have = recorded_identity(manifest) or {}
    problems = []
    if have.get("format_version") != want["format_version"]:
        problems.append(f"stored in format {have.get('format_version')}, this code reads format {want['format_version']}")
    if have.get("render_version") != want["render_version"]:
        problems.append(f"rendered by renderer version {have.get('render_version', 'unknown')}, this code renders "
                        f"version {want['render_version']} (stale: regenerate it)")
    if have.get("plan_hash") != want["plan_hash"]:
        problems.append("the scene, route or conditions its spec draws have changed in the code since (stale: "
                        "regenerate it)")
    return problems


def verify_dataset(name: str, views: bool = True, root: Path | str | None = None) -> list[str]:
    """The list of problems with dataset ``name`` (empty when complete and intact).

    ``views``: also check every rendered view against its recording's journal (a few seconds for
    the paper's 2 790 views). Loading for an experiment skips that: it reads the recordings'
    panoramas, whose checksums are always checked; the CLI's ``--verify`` and a render check all.
    """
    path = dataset_folder(name, root)
    if path.exists() and not path.is_dir():
        return [f"{path} is a file, not a dataset folder; move it away"]
    m = read_manifest(path)
    if m is None:
        return [f"{path}/manifest.json missing, unreadable or not a manifest (valid JSON of another shape): the "
                "dataset is incomplete; a rerun completes it"]
    problems = identity_problems(m)
    if not problems and m.get("assembly_hash") != assembly_identity():
        problems.append("assembled by a different version of the unwrap/storage code (stale; "
                        "regenerating re-assembles it from the kept frames)")
    for f, d in m.get("checksums", {}).items():
        p = path / f
        if not p.exists():
            problems.append(f"{f} missing")
        elif atomic.sha256(p) != d:
            problems.append(f"{f} damaged (checksum mismatch)")
    return problems + (view_problems(path, m) if views else [])


def load_dataset(name: str, check: bool = True, root: Path | str | None = None) -> Dataset:
    """Load the complete dataset ``name`` from ``data/<name>/`` (or ``<root>/<name>``), verifying
    every checksum.

    Raises DatasetError with the reason and the command that fixes it.
    """
    from sfaloc.world.conditions import Condition

    path = dataset_folder(name, root)
    if check:
        problems = verify_dataset(name, views=False, root=root)
        if problems:
            raise DatasetError(f"dataset {name!r} in {path} is not usable: " + "; ".join(problems)
                               + f". Regenerate it: python -m sfaloc.world.dataset --profile <profile> --dataset {name} "
                                 "(or run notebook 01)")
    m = read_manifest(path)
    if m is None:
        raise DatasetError(f"dataset {name!r} in {path} has no manifest; generate it first")
    recs = []
    for c in range(m["n_recordings"]):
        with np.load(path / f"recording-{c:02d}.npz", allow_pickle=False) as z:
            recs.append(Recording(
                index=c, condition=Condition.from_dict(json.loads(str(z["condition"]))),
                panoramas=z["panoramas"], panoramas_rgb=z["panoramas_rgb"], poses=z["poses"],
                odometry=z["odometry"], omni_dir=path / "omni" / f"c{c:02d}"))
    return Dataset(name=name, path=path, spec=DatasetSpec.from_dict(m["spec"]), manifest=m, recordings=recs)
