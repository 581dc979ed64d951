"""Position correspondences and training-sequence orderings (paper Sec. III-B, Fig. 1)."""
from __future__ import annotations

import numpy as np
import pytest

from sfaloc.localization.reorder import (
    ORDERINGS,
    TrainingSequence,
    build_sequence,
    gather,
    match_positions,
    sequence_labels,
)

N_POSES = 279
SPACING = 0.2


def loop(n=N_POSES, spacing=SPACING, centre=(7.5, 7.5)):
    """A closed circular loop of n poses with the given arc spacing (metres)."""
    radius = n * spacing / (2 * np.pi)
    t = np.arange(n) * 2 * np.pi / n
    return np.stack([centre[0] + radius * np.cos(t), centre[1] + radius * np.sin(t)], axis=1)


def circ_diff(a, b, n=N_POSES):
    """Signed circular index difference a - b in (-n/2, n/2]."""
    return (np.asarray(a) - np.asarray(b) + n // 2) % n - n // 2


def test_match_exact_shifted_start_and_shorter():
    p = loop()
    shift, keep = 57, 250
    other = np.roll(p, -shift, axis=0)[:keep]  # other[j] = p[(j + shift) % n]
    m = match_positions(p, other, tolerance=0.25)
    true_j = (np.arange(N_POSES) - shift) % N_POSES
    has = true_j < keep
    np.testing.assert_array_equal(m.index[has], true_j[has])
    np.testing.assert_allclose(m.distance[has], 0, atol=1e-9)
    # poses in the missing 29-pose stretch: only the two at its ends are within 0.25 m (of
    # the last kept pose and, across the loop closure, of the first; 0.2 m away); the rest
    # are reported, not dropped
    missing = np.flatnonzero(~has)
    ends = {true_j.tolist().index(keep), true_j.tolist().index(N_POSES - 1)}
    assert set(m.unmatched) == set(missing) - ends
    assert m.index.shape == (N_POSES,) and m.distance.shape == (N_POSES,)
    s = m.summary()
    assert f"{N_POSES - len(missing) + 2}/{N_POSES}" in s and "unmatched" in s


def test_match_noisy_odometry(rng):
    p = loop()
    shift = 100
    ref = p + rng.normal(0, 0.03, p.shape)
    other = np.roll(p, -shift, axis=0)[:260] + rng.normal(0, 0.03, (260, 2))
    m = match_positions(ref, other, tolerance=0.25)
    true_j = (np.arange(N_POSES) - shift) % N_POSES
    has = true_j < 258  # away from the cut end
    err = circ_diff(m.index[has], true_j[has])
    assert np.all(m.index[has] >= 0)
    assert np.all(np.abs(err) <= 1)  # never off by more than one pose (0.2 m)
    assert np.mean(err == 0) > 0.9  # nearly always the exact pose
    assert m.distance[has].max() < 0.25


def test_position_ordering_structure(rng):
    p = loop()
    odos = [p + rng.normal(0, 0.03, p.shape) for _ in range(4)]
    seq = build_sequence(odos, "position")
    assert isinstance(seq, TrainingSequence)
    assert seq.ordering == "position" and seq.n_recordings == 4
    assert len(seq.chunks) == 1  # one chunk: derivatives between all consecutive elements
    c = seq.chunks[0]
    assert c.shape == (4 * N_POSES, 2) and c.dtype == np.int64
    lab = sequence_labels(seq)
    # positions in route order, each position's 4 images adjacent, reference first
    np.testing.assert_array_equal(lab.position, np.repeat(np.arange(N_POSES), 4))
    np.testing.assert_array_equal(lab.recording, np.tile(np.arange(4), N_POSES))
    np.testing.assert_array_equal(c[0::4, 1], np.arange(N_POSES))
    np.testing.assert_array_equal(seq.positions_order, np.arange(N_POSES))
    # the other recordings' frames are the right ones (within one pose under noise)
    for r in (1, 2, 3):
        assert np.all(np.abs(circ_diff(c[r::4, 1], np.arange(N_POSES))) <= 1)
    assert all(u.size == 0 for u in seq.unmatched)


def test_position_ordering_other_reference_and_gaps(rng):
    p = loop()
    odos = [p, np.roll(p, -30, axis=0), p[:200]]  # rec 2 lacks poses 200..278
    seq = build_sequence(odos, "position", reference=1)
    lab = sequence_labels(seq)
    c = seq.chunks[0]
    # reference 1's frames in its own order, each group led by recording 1
    starts = np.flatnonzero(np.r_[True, np.diff(lab.position) != 0])
    np.testing.assert_array_equal(c[starts, 0], 1)
    np.testing.assert_array_equal(c[starts, 1], np.arange(N_POSES))
    # inside a group the others follow in recording order
    for s, e in zip(starts, np.r_[starts[1:], len(c)]):
        rec = c[s:e, 0]
        assert rec[0] == 1 and list(rec[1:]) == sorted(rec[1:])
    # recording 2 is skipped (and reported) where it has no pose within tolerance
    um = seq.unmatched[2]
    # ref-1 pose i is place (i + 30) % n; recording 2 has places 0..199, so places 201..277
    # have no pose within 0.25 m (200 and 278 are 0.2 m from 199 and, across the loop, 0)
    place = (np.arange(N_POSES) + 30) % N_POSES
    expected = np.flatnonzero((place > 200) & (place < N_POSES - 1))
    np.testing.assert_array_equal(um, expected)
    group_sizes = np.diff(np.r_[starts, len(c)])
    assert np.all(group_sizes[expected] == 2) and np.all(np.delete(group_sizes, expected) == 3)
    assert seq.unmatched[1].size == 0 and seq.unmatched[0].size == 0
    assert "recording 2" in seq.summary()


def test_concatenated_chunks_no_seam():
    p = loop()
    odos = [p, p[:200], np.roll(p, -10, axis=0)]
    seq = build_sequence(odos, "concatenated")
    assert len(seq.chunks) == 3  # one chunk per recording: no derivative across recordings
    for r, c in enumerate(seq.chunks):
        np.testing.assert_array_equal(c[:, 0], r)
        np.testing.assert_array_equal(c[:, 1], np.arange(len(odos[r])))
    lab = sequence_labels(seq)
    np.testing.assert_array_equal(lab.chunk, np.repeat([0, 1, 2], [279, 200, 279]))
    np.testing.assert_array_equal(lab.position[279:479], np.arange(200))  # same places
    np.testing.assert_array_equal(lab.position[479:], (np.arange(279) + 10) % 279)
    assert seq.positions_order is None
    assert all(u.size == 0 for u in seq.unused)


def test_shuffled_permutation_and_seed():
    p = loop()
    odos = [p, p[:150], p]
    a = build_sequence(odos, "shuffled", seed=3)
    b = build_sequence(odos, "shuffled", seed=3)
    c = build_sequence(odos, "shuffled", seed=4)
    assert len(a.chunks) == 1
    np.testing.assert_array_equal(a.chunks[0], b.chunks[0])
    assert not np.array_equal(a.chunks[0], c.chunks[0])
    # a permutation of all (recording, frame) pairs
    pairs = {tuple(x) for x in a.chunks[0].tolist()}
    assert len(pairs) == len(a.chunks[0]) == 279 + 150 + 279
    assert pairs == {(r, f) for r, o in enumerate(odos) for f in range(len(o))}
    # labels follow the permutation
    lab = sequence_labels(a)
    fr = a.chunks[0][:, 1]
    np.testing.assert_array_equal(lab.position, fr)  # identical routes: place = frame


def test_gather_values():
    p = loop(n=20, spacing=0.2)
    odos = [p, p[:15], p]
    arrays = [np.stack([np.full(len(o), r), np.arange(len(o))], 1) * np.array([1000, 1]) for r, o in enumerate(odos)]
    for ordering in ORDERINGS:
        seq = build_sequence(odos, ordering)
        data = gather(seq, arrays)
        assert len(data) == len(seq.chunks)
        for c, d in zip(seq.chunks, data):
            np.testing.assert_array_equal(d, c * np.array([1000, 1]))
    # concatenated gathers back exactly the recordings
    seq = build_sequence(odos, "concatenated")
    for a, d in zip(arrays, gather(seq.chunks, arrays)):
        np.testing.assert_array_equal(a, d)
    feats = [np.zeros((len(o), 3, 4)) for o in odos]
    assert gather(seq, feats)[1].shape == (15, 3, 4)


def test_gather_errors():
    p = loop(n=20)
    seq = build_sequence([p, p], "concatenated")
    with pytest.raises(ValueError, match="1 arrays given for a sequence of 2 recordings"):
        gather(seq, [np.zeros((20, 3))])
    with pytest.raises(ValueError, match="3 arrays given for a sequence of 2 recordings"):
        gather(seq, [np.zeros((20, 3))] * 3)
    with pytest.raises(ValueError, match=r"arrays\[1\] has 10 rows, expected 20"):
        gather(seq, [np.zeros((20, 3)), np.zeros((10, 3))])
    with pytest.raises(ValueError, match="all recordings need shape"):
        gather(seq, [np.zeros((20, 3)), np.zeros((20, 4))])
    # raw chunks carry no lengths: a short array is caught by the frame it lacks
    with pytest.raises(ValueError, match="only 1 arrays"):
        gather(seq.chunks, [np.zeros((20, 3))])
    with pytest.raises(ValueError, match="has 10 frames"):
        gather(seq.chunks, [np.zeros((20, 3)), np.zeros((10, 3))])


@pytest.mark.parametrize("ordering", ORDERINGS)
def test_gather_refuses_arrays_longer_than_the_odometries(ordering):
    """An array of another, longer recording would be gathered silently: only its first frames."""
    p = loop(n=20)
    seq = build_sequence([p, p[:15]], ordering)
    with pytest.raises(ValueError, match=r"arrays\[1\] has 20 rows, expected 15: recording 1's odometry had 15 poses"):
        gather(seq, [np.zeros((20, 3)), np.zeros((20, 3))])
    with pytest.raises(ValueError, match=r"arrays\[0\] has 21 rows, expected 20"):
        gather(seq, [np.zeros((21, 3)), np.zeros((15, 3))])
    assert [len(d) for d in gather(seq, [np.zeros((20, 3)), np.zeros((15, 3))])] == [len(c) for c in seq.chunks]


@pytest.mark.parametrize("bad, match", [
    (np.zeros((20, 3)), "got one array of shape"),  # one array, not a list: its rows would be the recordings
    (5, "got int"),
    ([np.zeros((20, 3)), None], r"arrays\[1\] is not a numeric array .*NoneType"),
    ([np.zeros((20, 3)), "features"], r"arrays\[1\] is not a numeric array .*str"),
    ([np.zeros((20, 3)), 7.0], r"arrays\[1\] is not a numeric array .*shape \(\)"),
    ([], "arrays is empty"),
])
def test_gather_refuses_what_is_not_a_list_of_arrays(bad, match):
    p = loop(n=20)
    with pytest.raises(ValueError, match=match):
        gather(build_sequence([p, p], "concatenated"), bad)


def test_errors():
    p = loop()
    with pytest.raises(ValueError, match="empty"):
        build_sequence([])
    with pytest.raises(ValueError, match=r"odometries\[1\] is empty"):
        build_sequence([p, np.zeros((0, 2))])
    with pytest.raises(ValueError, match=r"shape \(N, 2\)"):
        build_sequence([p, np.zeros((10, 3))])
    with pytest.raises(ValueError, match="list of"):
        build_sequence(p)
    bad = p.copy()
    bad[5, 1] = np.nan
    with pytest.raises(ValueError, match="non-finite.*index \\[5\\]"):
        build_sequence([p, bad])
    with pytest.raises(ValueError, match="no pose within tolerance"):
        build_sequence([p, p + 100.0])
    with pytest.raises(ValueError, match="'position', 'concatenated', 'shuffled'"):
        build_sequence([p, p], ordering="random")
    with pytest.raises(ValueError, match="reference"):
        build_sequence([p, p], reference=2)
    with pytest.raises(ValueError, match="tolerance"):
        match_positions(p, p, tolerance=-1)
    # the controls do not need correspondences: no error, but the report says so
    seq = build_sequence([p, p + 100.0], "concatenated")
    assert seq.unmatched[1].size == N_POSES


def test_different_lengths_fine(rng):
    p = loop()
    p2 = loop(n=2 * N_POSES, spacing=SPACING / 2)  # denser recording of the same loop
    seq = build_sequence([p, p2], "position")
    c = seq.chunks[0]
    assert len(c) == 2 * N_POSES
    np.testing.assert_array_equal(c[1::2, 1], 2 * np.arange(N_POSES))
    assert seq.unused[1].size == N_POSES  # the in-between frames are reported as unused


def test_match_errors_measure_what_drifting_odometry_joins():
    from sfaloc.localization.reorder import match_errors
    from sfaloc.world.trajectory import drive_route, simulate_odometry

    a, b = drive_route(100, 0.3, seed=[0, 0]), drive_route(100, 0.3, seed=[0, 1])
    exact, err0, best = match_errors(a.xy, b.xy, a.xy, b.xy, tolerance=1.0)
    # exact odometry joins each pose to the nearest true pose: the error is the best possible
    np.testing.assert_allclose(err0[exact.matched], best[exact.matched])
    assert np.nanmean(err0) > 0.1  # own paths: the nearest pose of another drive is not the same place
    drifted = [np.nanmean(match_errors(simulate_odometry(a, lv, seed=1)[:, :2], simulate_odometry(b, lv, seed=2)[:, :2],
                                       a.xy, b.xy, tolerance=1.0)[1]) for lv in (0.0, 2.0, 8.0)]
    print(f"mean true distance of joined poses at drift levels 0, 2, 8: {np.round(drifted, 3)} m")
    assert drifted[0] < drifted[1] < drifted[2]
    with pytest.raises(ValueError, match="must be those of the odometry"):
        match_errors(a.xy, b.xy, a.xy[:10], b.xy)
