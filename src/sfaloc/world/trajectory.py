"""The robot's route: a fixed closed loop over the 15 x 15 m area, and its odometry.

The paper only says the simulated trajectory covers an area of 15 x 15 m and that the real
robot drives "a fixed closed loop trajectory". The shape matters for SFA, because the movement
statistics decide what the slowest features code for (Franzius et al. 2007): along a single
smooth loop the slowest signals are smooth periodic functions of the position along the loop,
from which x and y can be regressed; along a meander the slowest signal tends to become the
lane index. Our default is therefore a rounded-square loop, and the shape is a parameter.

Conventions: positions in metres with the area centred at the origin, yaw in radians,
0 = +x axis, counter-clockwise positive, heading along the direction of travel.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SHAPES = ("loop", "meander")
AREA_SIZE = 15.0  # m, side of the square area the paper's robot moves in


@dataclass(frozen=True)
class Trajectory:
    """Poses along the route.

    Attributes:
        xy: (N, 2) positions in metres.
        yaw: (N,) headings in radians along the direction of travel.
        shape: the shape name it was made with.
    """

    xy: np.ndarray
    yaw: np.ndarray
    shape: str

    @property
    def poses(self) -> np.ndarray:
        """(N, 3) array of (x, y, yaw)."""
        return np.column_stack([self.xy, self.yaw])

    def __len__(self) -> int:
        return len(self.yaw)


def _loop_polyline(half: float, corner: float) -> np.ndarray:
    """Rounded square centred at the origin, traversed counter-clockwise; (M, 2) dense points."""
    # A superellipse |x|^p + |y|^p = half^p gives a square with rounded corners; the exponent
    # follows from the requested corner radius (larger corner -> smaller p).
    p = max(2.0, 2.0 * half / max(corner, 1e-6))
    t = np.linspace(0.0, 2 * np.pi, 4000, endpoint=False)
    c, s = np.cos(t), np.sin(t)
    x = half * np.sign(c) * np.abs(c) ** (2 / p)
    y = half * np.sign(s) * np.abs(s) ** (2 / p)
    return np.column_stack([x, y])


def _meander_polyline(half: float, lanes: int) -> np.ndarray:
    """Closed lawn-mower pattern: `lanes` parallel lanes along x, back along the left edge."""
    if lanes < 2 or lanes % 2:
        raise ValueError(f"a closed meander needs an even number of lanes >= 2, got {lanes}")
    ys = np.linspace(-half, half, lanes)
    x_lo, x_hi = -half + 1.0, half  # the return path runs along x = -half, left of the lanes
    pts = []
    for i, y in enumerate(ys):
        xs = (x_lo, x_hi) if i % 2 == 0 else (x_hi, x_lo)
        pts += [(xs[0], y), (xs[1], y)]
    pts += [(-half, half), (-half, -half)]  # return to the start along the left edge
    pts = np.array(pts)
    closed = np.vstack([pts, pts[:1]])
    dense = []
    for a, b in zip(closed[:-1], closed[1:]):
        n = max(2, int(np.ceil(np.linalg.norm(b - a) / 0.01)))
        dense.append(a + (b - a) * np.linspace(0, 1, n, endpoint=False)[:, None])
    return np.vstack(dense)


def _resample_closed(points: np.ndarray, n: int) -> np.ndarray:
    """Resample a closed polyline to ``n`` points equally spaced in arc length."""
    closed = np.vstack([points, points[:1]])
    seg = np.linalg.norm(np.diff(closed, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    target = np.linspace(0.0, s[-1], n, endpoint=False)
    return np.column_stack([np.interp(target, s, closed[:, k]) for k in range(2)])


def make_trajectory(
    n_poses: int = 279,
    shape: str = "loop",
    half_size: float = 6.5,
    corner_radius: float = 2.5,
    lanes: int = 4,
) -> Trajectory:
    """A closed route of ``n_poses`` poses equally spaced in arc length.

    Args:
        n_poses: number of poses (the paper: 279 images per recording).
        shape: ``"loop"`` (rounded square, our default) or ``"meander"`` (closed lawn-mower
            pattern with ``lanes`` lanes).
        half_size: half the side of the square the route spans, metres. 6.5 m keeps the
            route 1 m inside the paper's 15 x 15 m area.
        corner_radius: approximate corner radius of the loop, metres.
        lanes: number of lanes of the meander (even).

    Returns:
        Trajectory with xy (n_poses, 2) in metres and yaw (n_poses,) in radians, heading
        along the direction of travel (central difference of the closed route).
    """
    if shape not in SHAPES:
        raise ValueError(f"unknown trajectory shape {shape!r}; choose one of {', '.join(SHAPES)}")
    if n_poses < 3:
        raise ValueError(f"a closed loop needs at least 3 poses, got n_poses={n_poses}")
    if not 0 < half_size <= AREA_SIZE / 2:
        raise ValueError(f"half_size must be in (0, {AREA_SIZE / 2}] m to stay in the area, got {half_size}")
    dense = _loop_polyline(half_size, corner_radius) if shape == "loop" else _meander_polyline(half_size, lanes)
    xy = _resample_closed(dense, n_poses)
    # Heading from the central difference of the closed sequence: the robot looks along its path.
    d = np.roll(xy, -1, axis=0) - np.roll(xy, 1, axis=0)
    yaw = np.arctan2(d[:, 1], d[:, 0])
    return Trajectory(xy=xy, yaw=yaw, shape=shape)


def simulate_odometry(traj: Trajectory, noise: float = 0.0, seed: int = 0) -> np.ndarray:
    """Odometry poses (N, 3) (x, y, yaw) as the robot would integrate them.

    With ``noise == 0`` (the simulation's default) the odometry equals the true poses. With
    ``noise > 0`` each step's travelled distance gets a relative Gaussian error of std
    ``noise`` and each heading change an error of std ``noise`` radians per metre travelled,
    integrated from the true start pose, so the error drifts along the route as real wheel
    odometry does.
    """
    if noise < 0:
        raise ValueError(f"odometry noise must be >= 0, got {noise}")
    poses = traj.poses.copy()
    if noise == 0:
        return poses
    rng = np.random.default_rng(seed)
    steps = np.diff(traj.xy, axis=0)
    dist = np.linalg.norm(steps, axis=1)
    dyaw = np.angle(np.exp(1j * np.diff(traj.yaw)))
    dist_n = dist * (1 + noise * rng.standard_normal(dist.size))
    dyaw_n = dyaw + noise * dist * rng.standard_normal(dist.size)
    heading_true = np.arctan2(steps[:, 1], steps[:, 0])
    # Integrate: the direction of each step is its true direction rotated by the accumulated
    # heading error.
    yaw_err = np.concatenate([[0.0], np.cumsum(dyaw_n - dyaw)])
    direction = heading_true + yaw_err[:-1]
    xy = np.vstack([traj.xy[:1], traj.xy[0] + np.cumsum(dist_n[:, None] * np.column_stack([np.cos(direction), np.sin(direction)]), axis=0)])
    out = np.column_stack([xy, traj.yaw + yaw_err])
    return out
