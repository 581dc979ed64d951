"""Position correspondences between recordings and the SFA training-sequence orderings.

Paper Sec. III-B and Fig. 1: recordings of the same closed route under different conditions
are joined by their odometry positions, so that the training sequence shows *one place under
all n conditions, then the next place*. Conditions then change faster than position, and SFA,
which extracts the slowest signals, learns position and becomes invariant to the conditions.

A training sequence is a list of **chunks**. Each chunk is an ``(L, 2)`` int array of
``(recording index, frame index)`` rows; consecutive rows of a chunk are consecutive in time
for SFA (a time derivative is taken between them), and there is no derivative between two
chunks (``LinearSFA.fit(list_of_chunks)``; :func:`gather` turns index chunks into data).

Orderings (:data:`ORDERINGS`):

``"position"`` (the paper's)
    Walk the reference recording in route order; at each reference pose emit the reference's
    own frame, then the matched frame of every other recording (ascending recording index);
    a recording with no pose within ``tolerance`` is skipped at that pose and reported in
    ``TrainingSequence.unmatched``. One chunk.
``"concatenated"`` (control: no reordering)
    Each recording in its own time order, one chunk per recording, so there is no derivative
    across the seam between two recordings.
``"shuffled"`` (negative control)
    All frames of all recordings in a seeded random permutation, one chunk. SFA on it should
    find nothing slow (Delta ~ 2 for every output).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple, Sequence

import numpy as np
from scipy.spatial import cKDTree

__all__ = [
    "ORDERINGS",
    "MatchResult",
    "TrainingSequence",
    "SequenceLabels",
    "match_positions",
    "match_errors",
    "build_sequence",
    "gather",
    "sequence_labels",
]

ORDERINGS = ("position", "concatenated", "shuffled")


def _check_xy(xy, name: str) -> np.ndarray:
    """Validate one odometry array: finite float64 of shape (N, 2) with N >= 1."""
    a = np.asarray(xy, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 2:
        raise ValueError(f"{name} must have shape (N, 2) (x, y in metres per pose); got {a.shape}")
    if a.shape[0] == 0:
        raise ValueError(f"{name} is empty (0 poses); every recording needs at least one pose")
    bad = ~np.isfinite(a).all(axis=1)
    if bad.any():
        idx = np.flatnonzero(bad)
        raise ValueError(
            f"{name} has non-finite (NaN/inf) positions at {idx.size} pose(s), first at index "
            f"{idx[:5].tolist()}; drop or interpolate those poses before matching"
        )
    return a


@dataclass(frozen=True)
class MatchResult:
    """Nearest-pose correspondence from a reference recording to another recording.

    Attributes
    ----------
    index : (N,) int
        For each reference pose, the index of the nearest pose of the other recording, or
        -1 where that nearest pose is farther than ``tolerance``.
    distance : (N,) float
        Distance (metres) to the nearest pose of the other recording, also where unmatched.
    tolerance : float
        The match radius in metres.
    """

    index: np.ndarray
    distance: np.ndarray
    tolerance: float

    @property
    def matched(self) -> np.ndarray:
        """(N,) bool: True where the reference pose has a match within tolerance."""
        return self.index >= 0

    @property
    def unmatched(self) -> np.ndarray:
        """Indices of the reference poses with no pose of the other recording within tolerance."""
        return np.flatnonzero(self.index < 0)

    @property
    def n_matched(self) -> int:
        return int(np.count_nonzero(self.index >= 0))

    def summary(self) -> str:
        """One readable line: how many matched, the distance statistics, which did not."""
        n = self.index.size
        d = self.distance[self.matched]
        s = f"{self.n_matched}/{n} reference poses matched within {self.tolerance:g} m"
        if d.size:
            s += f" (distance mean {d.mean():.3f} m, max {d.max():.3f} m)"
        um = self.unmatched
        if um.size:
            shown = ", ".join(map(str, um[:10].tolist())) + (", ..." if um.size > 10 else "")
            s += f"; {um.size} unmatched: [{shown}]"
        return s

    def __str__(self) -> str:
        return self.summary()


def match_positions(ref_xy: np.ndarray, other_xy: np.ndarray, tolerance: float = 0.25) -> MatchResult:
    """Match every pose of a reference recording to the nearest pose of another recording.

    Parameters
    ----------
    ref_xy : (N, 2) float, metres
        Odometry positions of the reference recording.
    other_xy : (M, 2) float, metres
        Odometry positions of the other recording (M may differ from N; start may differ).
    tolerance : float, metres
        A reference pose whose nearest other pose is farther than this gets index -1 and
        appears in ``.unmatched``; nothing is dropped silently. The default 0.25 m is a bit
        more than the 0.2 m pose spacing of the simulated route, so that odometry noise of a
        few centimetres still matches.

    Returns
    -------
    :class:`MatchResult`. Matching is by position only (not by time or heading), so where the
    route crosses itself the nearest pose may come from the other pass; that is the same
    place, which is what the reordering needs.
    """
    ref = _check_xy(ref_xy, "ref_xy")
    other = _check_xy(other_xy, "other_xy")
    tolerance = float(tolerance)
    if not np.isfinite(tolerance) or tolerance < 0:
        raise ValueError(f"tolerance must be a finite distance >= 0 in metres, got {tolerance}")
    dist, idx = cKDTree(other).query(ref, k=1)
    idx = np.where(dist <= tolerance, idx, -1).astype(np.int64)
    return MatchResult(index=idx, distance=np.asarray(dist, dtype=np.float64), tolerance=tolerance)


def match_errors(ref_odo: np.ndarray, other_odo: np.ndarray, ref_true: np.ndarray, other_true: np.ndarray,
                 tolerance: float = 0.25) -> tuple[MatchResult, np.ndarray, np.ndarray]:
    """How far apart the places are that the odometry joins (evaluation only: it needs the truth).

    Parameters
    ----------
    ref_odo, other_odo : (N, 2), (M, 2) float, metres
        Odometry positions of the reference and of the other recording (what the robot knows).
    ref_true, other_true : (N, 2), (M, 2) float, metres
        Their true positions (ground truth, kept for evaluation only).
    tolerance : float, metres
        The match radius, as :func:`match_positions`.

    Returns
    -------
    ``(match, error, best)``: the :class:`MatchResult` of the odometry; ``error`` (N,) the true
    distance (m) between each reference pose and the pose matched to it (NaN where unmatched);
    ``best`` (N,) the true distance to the other recording's nearest pose, what exact odometry
    would join (not 0 where the recordings drive their own paths).
    """
    match = match_positions(ref_odo, other_odo, tolerance)
    ref_t, other_t = _check_xy(ref_true, "ref_true"), _check_xy(other_true, "other_true")
    if len(ref_t) != match.index.size or len(other_t) != len(np.asarray(other_odo)):
        raise ValueError(f"the true positions ({len(ref_t)}, {len(other_t)}) must be those of the odometry's poses "
                         f"({match.index.size}, {len(np.asarray(other_odo))})")
    error = np.full(match.index.size, np.nan)
    ok = match.matched
    error[ok] = np.linalg.norm(ref_t[ok] - other_t[match.index[ok]], axis=1)
    best = cKDTree(other_t).query(ref_t, k=1)[0]
    return match, error, np.asarray(best, dtype=np.float64)


@dataclass(frozen=True)
class TrainingSequence:
    """An SFA training sequence over several recordings, as index chunks.

    Attributes
    ----------
    chunks : list of (L_k, 2) int64
        ``(recording index, frame index)`` rows; a derivative is taken between consecutive
        rows of a chunk, never between chunks.
    ordering : str
        One of :data:`ORDERINGS`.
    n_recordings : int
    reference : int
        Index of the reference recording (whose route order the position ordering follows).
    unmatched : list of (u_r,) int64
        Per recording, the reference poses with no pose of that recording within tolerance
        (empty for the reference itself). Computed for every ordering (it describes the data);
        only the position ordering skips these.
    positions_order : (P,) int64 or None
        Position ordering: the reference frame index of each group, in sequence order.
        None for the other orderings.
    position_labels : list of (L_k,) int64
        Parallel to ``chunks``: for each element the reference pose index it belongs to
        (its group in the position ordering; otherwise the nearest reference pose, -1 if none
        within tolerance). Used by :func:`sequence_labels`.
    unused : list of (v_r,) int64
        Per recording, frame indices that appear in no chunk (in the position ordering a frame
        of another recording that is nobody's nearest match is not used).
    tolerance : float
        Match radius (metres) used.
    lengths : tuple of int
        Number of frames of each recording.
    """

    chunks: list
    ordering: str
    n_recordings: int
    reference: int
    unmatched: list
    positions_order: np.ndarray | None
    position_labels: list
    unused: list
    tolerance: float
    lengths: tuple = field(default=())

    @property
    def n_elements(self) -> int:
        """Total number of sequence elements over all chunks."""
        return int(sum(len(c) for c in self.chunks))

    def summary(self) -> str:
        """A few readable lines: ordering, chunk sizes, unmatched and unused frames."""
        lines = [
            f"ordering {self.ordering!r}: {self.n_recordings} recordings, {len(self.chunks)} chunk(s), "
            f"{self.n_elements} elements (chunk lengths {[len(c) for c in self.chunks]})"
        ]
        for r in range(self.n_recordings):
            if r == self.reference:
                continue
            um, uu = self.unmatched[r], self.unused[r]
            if um.size or uu.size:
                lines.append(
                    f"  recording {r}: {um.size} reference pose(s) without a match within "
                    f"{self.tolerance:g} m, {uu.size} of its frames unused"
                )
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.summary()


def build_sequence(
    odometries: Sequence[np.ndarray],
    ordering: str = "position",
    tolerance: float = 0.25,
    seed: int = 0,
    reference: int = 0,
) -> TrainingSequence:
    """Build the training sequence of several recordings in one of :data:`ORDERINGS`.

    Parameters
    ----------
    odometries : list of (N_i, 2) float, metres
        Odometry positions of each recording, in its time order. Lengths may differ.
    ordering : {"position", "concatenated", "shuffled"}
        See the module docstring (``"position"`` is the paper's Fig. 1).
    tolerance : float, metres
        Match radius for the position correspondences (see :func:`match_positions`).
    seed : int
        Seed of the permutation of the ``"shuffled"`` ordering (unused otherwise).
    reference : int
        Recording whose route order the position ordering walks.

    Raises
    ------
    ValueError
        Empty list, an empty recording, a wrong shape, non-finite odometry, an unknown
        ordering, a bad reference index, or (position ordering) a recording with no pose
        within tolerance of any reference pose.
    """
    if ordering not in ORDERINGS:
        raise ValueError(f"unknown ordering {ordering!r}; choose one of {', '.join(map(repr, ORDERINGS))}")
    if isinstance(odometries, np.ndarray) and odometries.ndim == 2:
        raise ValueError("odometries must be a list of (N_i, 2) arrays, one per recording; wrap a single one in [ ]")
    odometries = list(odometries)
    if not odometries:
        raise ValueError("odometries is empty; pass a list with one (N_i, 2) array per recording")
    odo = [_check_xy(o, f"odometries[{r}]") for r, o in enumerate(odometries)]
    n_rec = len(odo)
    if isinstance(reference, bool) or not isinstance(reference, (int, np.integer)) or not 0 <= reference < n_rec:
        raise ValueError(f"reference must be a recording index in 0..{n_rec - 1}, got {reference!r}")
    reference = int(reference)
    lengths = tuple(len(o) for o in odo)
    n_ref = lengths[reference]

    # Correspondences in both directions: reference -> r (who joins each reference pose)
    # and r -> reference (which place each frame of r shows, for labels of the controls).
    fwd: list[MatchResult | None] = [None] * n_rec
    back: list[np.ndarray] = [np.arange(n_ref, dtype=np.int64) if r == reference else None for r in range(n_rec)]
    for r in range(n_rec):
        if r == reference:
            continue
        fwd[r] = match_positions(odo[reference], odo[r], tolerance)
        back[r] = match_positions(odo[r], odo[reference], tolerance).index
    unmatched = [np.zeros(0, np.int64) if r == reference else fwd[r].unmatched for r in range(n_rec)]

    positions_order = None
    if ordering == "position":
        empty = [r for r in range(n_rec) if r != reference and fwd[r].n_matched == 0]
        if empty:
            closest = {r: round(float(fwd[r].distance.min()), 3) for r in empty}
            raise ValueError(
                f"recording(s) {empty} have no pose within tolerance={tolerance} m of any pose of the "
                f"reference recording {reference} (closest distances in m: {closest}); check that they "
                "are the same route in the same odometry frame, or raise the tolerance"
            )
        others = [r for r in range(n_rec) if r != reference]
        # Build a (n_ref, n_rec) table of frame indices (-1 = no match): column 0 is the
        # reference, then the others in recording order; flattening row-major gives
        # "all conditions at pose i, then pose i+1".
        table = np.empty((n_ref, n_rec), dtype=np.int64)
        recs = np.array([reference] + others, dtype=np.int64)
        table[:, 0] = np.arange(n_ref)
        for j, r in enumerate(others, start=1):
            table[:, j] = fwd[r].index
        keep = table >= 0
        rec_idx = np.broadcast_to(recs, table.shape)[keep]
        frame_idx = table[keep]
        pos_lab = np.broadcast_to(np.arange(n_ref)[:, None], table.shape)[keep]
        chunks = [np.stack([rec_idx, frame_idx], axis=1)]
        labels = [pos_lab.astype(np.int64)]
        positions_order = np.arange(n_ref, dtype=np.int64)
    elif ordering == "concatenated":
        chunks = [np.stack([np.full(n, r, np.int64), np.arange(n, dtype=np.int64)], axis=1) for r, n in enumerate(lengths)]
        labels = [back[r].copy() for r in range(n_rec)]
    else:  # shuffled
        allpairs = np.concatenate(
            [np.stack([np.full(n, r, np.int64), np.arange(n, dtype=np.int64)], axis=1) for r, n in enumerate(lengths)]
        )
        perm = np.random.default_rng(seed).permutation(len(allpairs))
        chunks = [allpairs[perm]]
        lab_all = np.concatenate([back[r] for r in range(n_rec)])
        labels = [lab_all[perm]]

    used = [np.zeros(n, bool) for n in lengths]
    for c in chunks:
        for r in range(n_rec):
            used[r][c[c[:, 0] == r, 1]] = True
    unused = [np.flatnonzero(~u) for u in used]

    return TrainingSequence(
        chunks=chunks,
        ordering=ordering,
        n_recordings=n_rec,
        reference=reference,
        unmatched=unmatched,
        positions_order=positions_order,
        position_labels=labels,
        unused=unused,
        tolerance=float(tolerance),
        lengths=lengths,
    )


def gather(chunks, arrays: Sequence[np.ndarray]) -> list[np.ndarray]:
    """Turn index chunks into per-chunk data arrays: ``out[k][i] = arrays[r][f]``.

    Parameters
    ----------
    chunks : list of (L_k, 2) int, or a :class:`TrainingSequence`
        ``(recording, frame)`` rows.
    arrays : list of per-recording arrays ``(N_r, ...)`` with equal trailing shapes
        (e.g. Fourier features ``(N_r, 450)``). Given a :class:`TrainingSequence`, there must be
        one per recording and each must have as many rows as that recording's odometry had
        poses (``seq.lengths``): an array of another recording, or of a longer one, would
        otherwise be gathered without a word.

    Returns
    -------
    list of ``(L_k, ...)`` arrays, ready for ``LinearSFA.fit(list_of_chunks)``.

    Raises
    ------
    ValueError
        ``arrays`` is one array instead of a list, is empty, or holds something that is not an
        array; the number or lengths of the arrays do not match the sequence (naming the
        array, its length and the expected one); trailing shapes differ; a chunk is malformed
        or refers to a recording or frame that ``arrays`` lacks.
    """
    lengths = None
    if isinstance(chunks, TrainingSequence):
        lengths = tuple(chunks.lengths) or None
        n_rec = chunks.n_recordings
        chunks = chunks.chunks
    if isinstance(arrays, np.ndarray):
        raise ValueError(f"arrays must be a list with one (N_r, ...) array per recording, got one array of shape "
                         f"{arrays.shape}; wrap a single recording's array in [ ]")
    try:
        arrays = list(arrays)
    except TypeError:
        raise ValueError(f"arrays must be a list with one (N_r, ...) array per recording, got "
                         f"{type(arrays).__name__}") from None
    if not arrays:
        raise ValueError("arrays is empty; pass one (N_r, ...) array per recording")
    given, arrays = arrays, []
    for r, a in enumerate(given):
        try:
            arr = np.asarray(a)
        except (TypeError, ValueError):  # e.g. a ragged list
            arr = None
        if arr is None or arr.ndim == 0 or not (np.issubdtype(arr.dtype, np.number) or arr.dtype == bool):
            raise ValueError(f"arrays[{r}] is not a numeric array of one row per frame (got {type(a).__name__}"
                             f"{'' if arr is None else f' of dtype {arr.dtype}, shape {arr.shape}'}); "
                             "pass one (N_r, ...) array per recording")
        arrays.append(arr)
    if lengths is not None:
        if len(arrays) != n_rec:
            raise ValueError(f"{len(arrays)} arrays given for a sequence of {n_rec} recordings; pass one array per "
                             "recording, in the order of the odometries given to build_sequence")
        for r, (a, n) in enumerate(zip(arrays, lengths)):
            if a.ndim >= 1 and len(a) != n:
                raise ValueError(f"arrays[{r}] has {len(a)} rows, expected {n}: recording {r}'s odometry had {n} "
                                 "poses when the sequence was built; pass the arrays in the same order and length "
                                 "as the odometries given to build_sequence")
    trail = arrays[0].shape[1:]
    for r, a in enumerate(arrays):
        if a.ndim < 1 or a.shape[1:] != trail:
            raise ValueError(
                f"arrays[{r}] has shape {a.shape}; all recordings need shape (N_r, {', '.join(map(str, trail))})"
            )
    dtype = np.result_type(*arrays)
    out = []
    for k, c in enumerate(chunks):
        c = np.asarray(c)
        if c.ndim != 2 or c.shape[1] != 2 or not np.issubdtype(c.dtype, np.integer):
            raise ValueError(f"chunk {k} must be an (L, 2) int array of (recording, frame); got {c.shape} {c.dtype}")
        data = np.empty((len(c),) + trail, dtype=dtype)
        for r in np.unique(c[:, 0]):
            if not 0 <= r < len(arrays):
                raise ValueError(f"chunk {k} refers to recording {r}, but only {len(arrays)} arrays were given")
            sel = c[:, 0] == r
            f = c[sel, 1]
            if f.min() < 0 or f.max() >= len(arrays[r]):
                raise ValueError(
                    f"chunk {k} refers to frame {int(f.max()) if f.max() >= len(arrays[r]) else int(f.min())} "
                    f"of recording {r}, which has {len(arrays[r])} frames; arrays must be in the same "
                    "order and length as the odometries the sequence was built from"
                )
            data[sel] = arrays[r][f]
        out.append(data)
    return out


class SequenceLabels(NamedTuple):
    """Per-element labels of a flattened training sequence, each ``(L,)`` int64."""

    recording: np.ndarray  # recording (condition) index
    position: np.ndarray  # reference pose index (-1: no reference pose within tolerance)
    chunk: np.ndarray  # chunk index (a seam lies where it changes)


def sequence_labels(seq: TrainingSequence) -> SequenceLabels:
    """Recording, reference-position and chunk index of every element, chunks concatenated.

    For the paper's Fig. 1 analogue: plot ``recording`` and ``position`` against the
    element index; in the position ordering ``position`` is a staircase and ``recording``
    cycles 0..n-1 within each step.
    """
    rec = np.concatenate([c[:, 0] for c in seq.chunks])
    pos = np.concatenate(seq.position_labels)
    chk = np.concatenate([np.full(len(c), k, np.int64) for k, c in enumerate(seq.chunks)])
    return SequenceLabels(recording=rec, position=pos, chunk=chk)
