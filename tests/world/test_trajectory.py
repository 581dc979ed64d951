"""The route: closed, inside the 15 x 15 m area, evenly spaced, heading along the path."""
import numpy as np
import pytest

from sfaloc.world.trajectory import AREA_SIZE, SHAPES, make_trajectory, simulate_odometry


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


def test_odometry_exact_and_noisy():
    traj = make_trajectory(279)
    np.testing.assert_array_equal(simulate_odometry(traj, 0.0), traj.poses)
    noisy = simulate_odometry(traj, 0.02, seed=1)
    err = np.linalg.norm(noisy[:, :2] - traj.xy, axis=1)
    assert err[0] == 0 and 0 < err.max() < 2.0
    np.testing.assert_array_equal(noisy, simulate_odometry(traj, 0.02, seed=1))


@pytest.mark.parametrize("kwargs", [{"shape": "spiral"}, {"n_poses": 2}, {"half_size": 9.0}])
def test_bad_trajectory_arguments(kwargs):
    with pytest.raises(ValueError):
        make_trajectory(**kwargs)
