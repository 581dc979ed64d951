"""The robot's route: a fixed closed loop over the 15 x 15 m area, and its odometry.

The paper only says the simulated trajectory covers an area of 15 x 15 m and that the real
robot drives "a fixed closed loop trajectory". The shape matters for SFA, because the movement
statistics decide what the slowest features code for (Franzius et al. 2007): along a single
smooth loop the slowest signals are smooth periodic functions of the position along the loop,
from which x and y can be regressed; along a meander the slowest signal tends to become the
lane index. Our default is therefore a rounded-square loop, and the shape is a parameter.

Conventions: positions in metres with the area centred at the origin, yaw in radians,
0 = +x axis, counter-clockwise positive, heading along the direction of travel.

Two ways to drive it:

* :func:`make_trajectory`: the loop itself, poses equally spaced in arc length. The paper's
  simulated recordings all visit these same poses.
* :func:`drive_route`: one recording's own path along the loop, as a mower following it with a
  path controller: a lateral deviation that wanders and is steered back (a damped second-order
  system driven by noise, :data:`CONTROLLER_OMEGA`, :data:`CONTROLLER_DAMPING`, standard deviation
  ``lateral_sd``; its heading error is the deviation's slope), a speed that varies
  (:data:`SPEED_VARIATION`, correlation length :data:`CORRELATION_LENGTH_M`, while the camera
  takes a view at a fixed rate, so views are unevenly spaced and their number differs between
  recordings) and a heading that wobbles about the direction of travel (:data:`HEADING_WOBBLE_DEG`).
  The stand-in for the real robot's recordings over a year (its poses are never the same twice).

:func:`simulate_odometry` is the robot's wheel odometry of a path: integrated from the true start
pose (the charging station) with a scale error and a heading drift per recording, step noise, and
extra slip on wet grass (:data:`WHEEL_ERRORS`, all scaled by one ``level``: 0 is exact). Every
number here is our choice; the paper gives none.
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


def _dense_route(shape: str, half_size: float, corner_radius: float, lanes: int) -> np.ndarray:
    """The closed route as a dense (M, 2) polyline; checks the arguments."""
    if shape not in SHAPES:
        raise ValueError(f"unknown trajectory shape {shape!r}; choose one of {', '.join(SHAPES)}")
    if not 0 < half_size <= AREA_SIZE / 2:
        raise ValueError(f"half_size must be in (0, {AREA_SIZE / 2}] m to stay in the area, got {half_size}")
    return _loop_polyline(half_size, corner_radius) if shape == "loop" else _meander_polyline(half_size, lanes)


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
    if n_poses < 3:
        raise ValueError(f"a closed loop needs at least 3 poses, got n_poses={n_poses}")
    dense = _dense_route(shape, half_size, corner_radius, lanes)
    xy = _resample_closed(dense, n_poses)
    # Heading from the central difference of the closed sequence: the robot looks along its path.
    d = np.roll(xy, -1, axis=0) - np.roll(xy, 1, axis=0)
    yaw = np.arctan2(d[:, 1], d[:, 0])
    return Trajectory(xy=xy, yaw=yaw, shape=shape)


# --- one recording's own path ------------------------------------------------------------------------
#: The path controller as a damped oscillator in the arc length s: d'' = -w^2 d - 2 z w d' + noise,
#: d the lateral deviation (m), d' the heading error (rad). w = 0.5 / m steers a deviation back
#: within ~3 m of travel (as a mower following a boundary wire or a taught path); its heading error
#: then has a standard deviation of w x lateral_sd (8.6 deg at 0.3 m).
CONTROLLER_OMEGA = 0.5
CONTROLLER_DAMPING = 0.7
#: Relative standard deviation of the speed (slower in long grass and on slopes, faster on the
#: path) and the distance over which it decorrelates (m); the camera takes views at a fixed rate.
SPEED_VARIATION = 0.10
CORRELATION_LENGTH_M = 3.0
#: Standard deviation of the heading about the direction of travel (degrees): the body wobbles
#: on uneven ground and as the controller steers.
HEADING_WOBBLE_DEG = 2.0
#: Largest lateral deviation (m), a bound on the wandering so that the path stays in the area
#: (the loop runs 1 m inside its edge).
MAX_DEVIATION_M = 0.9
_GRID_M = 0.02  # arc-length step of the simulated path


def _ou(n: int, step: float, sd: float, rng: np.random.Generator) -> np.ndarray:
    """An Ornstein-Uhlenbeck process of ``n`` samples ``step`` metres apart, stationary standard
    deviation ``sd`` and correlation length CORRELATION_LENGTH_M, starting at 0."""
    a = np.exp(-step / CORRELATION_LENGTH_M)
    kicks = sd * np.sqrt(1 - a * a) * rng.standard_normal(n)
    out = np.empty(n)
    v = 0.0
    for i in range(n):  # a short recursion (a few thousand steps): clearer than a filter call
        out[i] = v
        v = a * v + kicks[i]
    return out


def _controller(n: int, step: float, sd: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Lateral deviation (m) and its slope (the heading error, rad) of the path controller at ``n``
    arc-length samples ``step`` metres apart, starting on the route; stationary standard deviation
    ``sd`` (the noise intensity of a damped oscillator with that variance: 4 z w^3 sd^2)."""
    w, z = CONTROLLER_OMEGA, CONTROLLER_DAMPING
    kicks = np.sqrt(4 * z * w ** 3 * sd ** 2 * step) * rng.standard_normal(n)
    dev, slope = np.empty(n), np.empty(n)
    d = v = 0.0
    for i in range(n):  # semi-implicit Euler: stable since w x step << 1
        dev[i], slope[i] = d, v
        v += (-w * w * d - 2 * z * w * v) * step + kicks[i]
        d += v * step
    return dev, slope


def drive_route(n_views: int, lateral_sd: float, seed, shape: str = "loop", half_size: float = 6.5,
                corner_radius: float = 2.5, lanes: int = 4) -> Trajectory:
    """One recording's own path once around the closed route (see the module docstring).

    Args:
        n_views: the number of views a drive at constant speed would take (the spacing of
            :func:`make_trajectory` with ``n_poses = n_views``); the actual number differs with the
            speed drawn.
        lateral_sd: standard deviation of the lateral deviation from the route (m), e.g. 0.3;
            0 gives :func:`make_trajectory`'s poses exactly (no speed change, no wobble either).
        seed: seeds the path (an int or a sequence of ints, as ``numpy.random.default_rng``).
        shape, half_size, corner_radius, lanes: the route, as :func:`make_trajectory`.

    Returns:
        Trajectory of the views: xy (K, 2) metres and yaw (K,) radians; the first view is at the
        route's start (the charging station) with deviation 0, and the last one before it again.
    """
    if isinstance(n_views, bool) or not isinstance(n_views, (int, np.integer)) or n_views < 3:
        raise ValueError(f"a closed loop needs at least 3 views, got n_views={n_views!r}")
    if not np.isfinite(lateral_sd) or not 0 <= lateral_sd <= MAX_DEVIATION_M:
        raise ValueError(f"lateral_sd must be in [0, {MAX_DEVIATION_M}] m, got {lateral_sd!r}")
    if lateral_sd == 0:
        return make_trajectory(int(n_views), shape, half_size, corner_radius, lanes)
    rng = np.random.default_rng(seed)
    dense = _dense_route(shape, half_size, corner_radius, lanes)
    closed = np.vstack([dense, dense[:1]])
    s_dense = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(closed, axis=0), axis=1))])
    length = s_dense[-1]
    grid = np.arange(0.0, length, _GRID_M)
    ref = np.column_stack([np.interp(grid, s_dense, closed[:, k]) for k in range(2)])
    tangent = np.gradient(np.vstack([ref[-1:], ref, ref[:1]]), axis=0)[1:-1]
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    normal = np.column_stack([-tangent[:, 1], tangent[:, 0]])  # to the left of travel
    deviation, slope = _controller(grid.size, _GRID_M, lateral_sd, rng)
    deviation = np.clip(deviation, -MAX_DEVIATION_M, MAX_DEVIATION_M)
    speed = np.clip(1.0 + _ou(grid.size, _GRID_M, SPEED_VARIATION, rng), 0.5, 1.5)
    path = ref + deviation[:, None] * normal
    # the views: one per camera tick; at relative speed v the robot advances v x the nominal spacing
    spacing = length / n_views
    s, stops = 0.0, []
    while s < length - 0.5 * spacing:
        stops.append(s)
        s += spacing * float(np.interp(s, grid, speed))
    stops = np.asarray(stops)
    xy = np.column_stack([np.interp(stops, grid, path[:, k]) for k in range(2)])
    # heading: the path's own direction of travel, plus the wobble
    travel = np.arctan2(tangent[:, 1], tangent[:, 0]) + np.arctan(slope)
    travel = np.interp(stops, grid, np.unwrap(travel))
    yaw = travel + np.deg2rad(HEADING_WOBBLE_DEG) * rng.standard_normal(stops.size)
    return Trajectory(xy=xy, yaw=np.angle(np.exp(1j * yaw)), shape=shape)


# --- wheel odometry ------------------------------------------------------------------------------------
#: The wheel odometry's errors at ``level = 1`` (our choices, of the order of a small lawn robot's):
#: ``scale_sd`` relative error of the distance per recording (wheel radius, tyre sinking into the
#: grass), ``heading_bias_deg_per_m`` standard deviation of a heading drift rate per recording
#: (unequal wheel radii), ``step_sd`` relative noise of each step's distance, ``heading_noise_deg``
#: heading noise per square root of metre travelled, ``wet_slip`` the extra distance the wheels
#: count on fully wet grass (they spin), with the step noise growing by ``wet_noise`` x wetness.
WHEEL_ERRORS = {"scale_sd": 0.005, "heading_bias_deg_per_m": 0.03, "step_sd": 0.02, "heading_noise_deg": 0.3,
                "wet_slip": 0.03, "wet_noise": 1.0}


def simulate_odometry(traj: Trajectory, level: float = 0.0, seed=0, wetness: float = 0.0) -> np.ndarray:
    """Odometry poses (N, 3) (x, y, yaw) of a path, as the robot integrates them from its wheels.

    Integrated step by step from the true start pose (the charging station: known), each step's
    distance and turn as the wheels measure them: the true ones with the errors of
    :data:`WHEEL_ERRORS` times ``level`` (a recording's scale error and heading drift rate drawn
    once, noise per step) and, on wet ground (``wetness`` 0..1), extra slip. ``level == 0`` gives
    the true poses exactly (the paper's simulation). Errors accumulate along the path as real
    odometry's do: the end is the farthest off.
    """
    if not np.isfinite(level) or level < 0:
        raise ValueError(f"odometry noise level must be >= 0, got {level}")
    if not 0.0 <= wetness <= 1.0:
        raise ValueError(f"wetness must be in [0, 1], got {wetness}")
    poses = traj.poses.copy()
    if level == 0:
        return poses
    e = WHEEL_ERRORS
    rng = np.random.default_rng(seed)
    scale = level * (e["scale_sd"] * rng.standard_normal() + e["wet_slip"] * wetness)
    bias = level * np.deg2rad(e["heading_bias_deg_per_m"]) * rng.standard_normal()
    steps = np.diff(traj.xy, axis=0)
    dist = np.linalg.norm(steps, axis=1)
    noise = 1.0 + e["wet_noise"] * wetness
    dist_m = dist * (1 + scale + level * noise * e["step_sd"] * rng.standard_normal(dist.size))
    turn_err = bias * dist + level * noise * np.deg2rad(e["heading_noise_deg"]) * np.sqrt(dist) * rng.standard_normal(dist.size)
    # Each measured step points along the true step direction turned by the heading error so far
    # (the odometry's belief of where it is facing is off by the accumulated turn error).
    heading_err = np.concatenate([[0.0], np.cumsum(turn_err)])
    direction = np.arctan2(steps[:, 1], steps[:, 0]) + heading_err[:-1]
    xy = np.vstack([traj.xy[:1], traj.xy[0] + np.cumsum(dist_m[:, None] * np.column_stack([np.cos(direction),
                                                                                           np.sin(direction)]), axis=0)])
    return np.column_stack([xy, traj.yaw + heading_err])
