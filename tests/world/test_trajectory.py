"""The route: closed, inside the 15 x 15 m area, evenly spaced, heading along the path; each
recording's own path along it; the wheel odometry and its drift."""
import numpy as np
import pytest
from scipy.spatial import cKDTree

from sfaloc.world.trajectory import (AREA_SIZE, MAX_DEVIATION_M, SHAPES, WHEEL_ERRORS, drive_route, make_trajectory,
                                     simulate_odometry)


@pytest.mark.parametrize("shape", SHAPES)
def test_closed_inside_evenly_spaced(shape):
    traj = make_trajectory(279, shape=shape)
    assert traj.xy.shape == (279, 2) and traj.yaw.shape == (279,)
    assert np.all(np.abs(traj.xy) <= AREA_SIZE / 2)
    steps = np.linalg.norm(np.diff(np.vstack([traj.xy, traj.xy[:1]]), axis=0), axis=1)
    # Equal arc-length spacing: chords differ only at corners.
    assert steps.max() / np.median(steps) < 1.05
    # Closed: the step from the last pose back to the first is an ordinary step.
    assert steps[-1] == pytest.approx(np.median(steps), rel=0.05)
    # Covers the area: spans at least 12 m in x and y.
    assert np.ptp(traj.xy[:, 0]) > 12 and np.ptp(traj.xy[:, 1]) > 12


@pytest.mark.parametrize("shape", SHAPES)
def test_heading_along_path(shape):
    traj = make_trajectory(279, shape=shape)
    d = np.roll(traj.xy, -1, axis=0) - traj.xy
    travel = np.arctan2(d[:, 1], d[:, 0])
    err = np.abs(np.angle(np.exp(1j * (travel - traj.yaw))))
    # Heading matches the direction of travel except within a corner.
    assert np.median(err) < 0.02
    assert np.mean(err < np.deg2rad(30)) > 0.95


def test_loop_spacing_matches_paper_scale():
    traj = make_trajectory(279)
    step = np.median(np.linalg.norm(np.diff(traj.xy, axis=0), axis=1))
    assert 0.1 < step < 0.3  # ~0.18 m between images on the default loop


def test_odometry_exact_at_level_zero_and_reproducible():
    traj = make_trajectory(279)
    np.testing.assert_array_equal(simulate_odometry(traj, 0.0), traj.poses)
    noisy = simulate_odometry(traj, 1.0, seed=1)
    np.testing.assert_array_equal(noisy, simulate_odometry(traj, 1.0, seed=1))
    err = np.linalg.norm(noisy[:, :2] - traj.xy, axis=1)
    assert err[0] == 0 and noisy[0, 2] == traj.yaw[0]  # integrated from the known start pose


def _errors(level, wetness=0.0, n=200):
    """(n, 279) distance of the odometry from the true poses along the loop, for n seeds."""
    traj = make_trajectory(279)
    return np.array([np.linalg.norm(simulate_odometry(traj, level, seed=s, wetness=wetness)[:, :2] - traj.xy, axis=1)
                     for s in range(n)])


def test_odometry_drifts_more_with_distance_level_and_wet_grass():
    errs = _errors(1.0)
    first, last = errs[:, :70].mean(), errs[:, -140:].mean()
    print(f"level 1: mean error over the first quarter {first:.3f} m, the second half {last:.3f} m")
    assert last > 2 * first  # odometry drifts: the error grows along the loop
    e1, e2, wet = np.median(errs), np.median(_errors(2.0)), np.median(_errors(1.0, 1.0))
    print(f"median error along the loop: level 1 {e1:.3f} m, level 2 {e2:.3f} m, level 1 on wet grass {wet:.3f} m")
    assert 0.05 < e1 < 1.0  # a small robot's odometry over a ~50 m loop
    assert e2 == pytest.approx(2 * e1, rel=0.25)  # the level scales the errors
    assert wet > 2 * e1  # the wheels slip on wet grass


def test_wet_slip_overcounts_distance():
    # the wheels spin on wet grass: the odometry's path is longer than the true one
    traj = make_trajectory(279)
    true_len = np.linalg.norm(np.diff(traj.xy, axis=0), axis=1).sum()
    lens = [np.linalg.norm(np.diff(simulate_odometry(traj, 1.0, seed=s, wetness=1.0)[:, :2], axis=0), axis=1).sum()
            for s in range(50)]
    assert np.mean(lens) / true_len - 1 == pytest.approx(WHEEL_ERRORS["wet_slip"], abs=0.005)


@pytest.mark.parametrize("kwargs, match", [({"level": -1.0}, "level"), ({"level": float("nan")}, "level"),
                                           ({"wetness": 1.5}, "wetness")])
def test_bad_odometry_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        simulate_odometry(make_trajectory(50), **{"level": 1.0, **kwargs})


def test_drive_route_without_deviation_is_the_route():
    a, b = drive_route(100, 0.0, seed=3), make_trajectory(100)
    np.testing.assert_array_equal(a.poses, b.poses)


def test_own_paths_deviate_like_a_path_controller_and_differ_in_length():
    base = make_trajectory(2000)
    tree = cKDTree(base.xy)
    devs, counts = [], []
    for k in range(40):
        r = drive_route(100, 0.3, seed=[0, k])
        assert np.all(np.abs(r.xy) <= AREA_SIZE / 2)  # never leaves the robot area
        d, _ = tree.query(r.xy)
        devs.append(d)
        counts.append(len(r))
        np.testing.assert_array_equal(r.poses, drive_route(100, 0.3, seed=[0, k]).poses)  # seeded
        assert np.linalg.norm(r.xy[0] - base.xy[0]) < 1e-9  # starts at the charging station
    d = np.concatenate(devs)
    rms = float(np.sqrt(np.mean(d ** 2)))
    print(f"lateral deviation: rms {rms:.3f} m, max {d.max():.2f} m; views per recording {min(counts)}..{max(counts)}")
    assert 0.2 < rms < 0.35 and d.max() <= MAX_DEVIATION_M + 0.01
    assert len(set(counts)) > 3 and all(85 <= c <= 115 for c in counts)  # about 100, not all the same
    # two recordings are not at the same poses: their nearest views lie apart
    a, b = drive_route(100, 0.3, seed=[0, 1]), drive_route(100, 0.3, seed=[0, 2])
    assert np.median(cKDTree(b.xy).query(a.xy)[0]) > 0.1


def test_own_path_heading_follows_travel():
    r = drive_route(279, 0.3, seed=5)
    d = np.roll(r.xy, -1, axis=0) - np.roll(r.xy, 1, axis=0)
    travel = np.arctan2(d[:, 1], d[:, 0])
    err = np.degrees(np.abs(np.angle(np.exp(1j * (travel - r.yaw)))))
    print(f"heading minus direction of travel: median {np.median(err):.1f} deg, 95th percentile {np.percentile(err, 95):.1f}")
    assert np.median(err) < 5 and np.percentile(err, 95) < 20


@pytest.mark.parametrize("kwargs", [{"n_views": 2}, {"lateral_sd": -0.1}, {"lateral_sd": 2.0},
                                    {"n_views": 100.0}, {"shape": "spiral"}])
def test_bad_drive_arguments(kwargs):
    with pytest.raises(ValueError):
        drive_route(**{"n_views": 100, "lateral_sd": 0.3, "seed": 0, **kwargs})


@pytest.mark.parametrize("kwargs", [{"shape": "spiral"}, {"n_poses": 2}, {"half_size": 9.0}])
def test_bad_trajectory_arguments(kwargs):
    with pytest.raises(ValueError):
        make_trajectory(**kwargs)
