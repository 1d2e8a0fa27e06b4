"""Joint-space path shapes that break path parameterisers, on the UR5 (a regression suite's data).

Each entry of `HARD_PATHS` is a function `build(arm) -> HardPath` for a 6-joint `SerialArm`
with the UR5's joint limits: the `JointPath`, the limits to plan under and the grid to plan on
(at least 8 grid steps per spline piece, `grid.MIN_INTERVALS_PER_PIECE`). The shapes:

- ``returns_near_start``: a loop whose end lies 1e-3 rad from its start (a planner that keys
  on positions rather than on s confuses the two ends);
- ``u_turn``: out along a line and back along a parallel line 0.05 rad away: the spline
  turns through 180° in joint space within a few centiradians (large f″);
- ``many_knots``: 5,000 waypoints on a smooth curve (a spline of 4,999 pieces, so the grid
  has 8 steps on each: 40,000 intervals);
- ``near_stop``: out and back three times along one line, the wrist's last joint creeping
  2e-3 rad per leg: at the two turning waypoints every other joint reverses and |f′(s)| falls
  to about a thousandth (a true cusp, all joints stopping at once, is refused by the grid);
- ``line_joint_at_rest``: a straight line in joint space along which joints 1 and 6 stand
  still throughout (f′ = 0 on them: a velocity bound v/|f′| that is infinite);
- ``one_joint_reverses``: a straight line for five joints while the elbow goes out and back
  (its velocity passes through zero at the middle waypoint);
- ``gravity_slow``: waypoints 0.02 rad apart with the arm stretched out horizontally, under
  torque limits only 10 % above the gravity torque that holds it there (the motion is slow
  and gravity-dominated; the limit on a joint gravity does not load is 5 % of its effort).

The limits are the UR5's (effort and velocity from its URDF) unless stated.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.joint_path import JointPath
from .planners import JointLimits, arm_limits

MIN_GRID = 1000
STEPS_PER_PIECE = 8  # planner.grid.MIN_INTERVALS_PER_PIECE
# a pose of the UR5 clear of its limits: shoulder lifted, elbow bent, wrist down (rad)
HOME = np.array([0.0, -1.2, 1.3, -1.6, -1.57, 0.0])


@dataclass(frozen=True)
class HardPath:
    """A path to plan: name, its `JointPath`, the `JointLimits` and the grid intervals."""

    name: str
    path: JointPath
    limits: JointLimits
    grid_points: int


def _grid_for(path) -> int:
    """The grid on which every spline piece has STEPS_PER_PIECE steps (at least MIN_GRID)."""
    pieces = np.diff(path.knots_s)
    return int(max(MIN_GRID, np.ceil(1.01 * STEPS_PER_PIECE * path.length / pieces.min())))


def _hard(name, arm, waypoints, limits=None) -> HardPath:
    path = JointPath(waypoints, arm.position_lower, arm.position_upper, arm.joint_names)
    return HardPath(name, path, limits or arm_limits(arm), _grid_for(path))


def returns_near_start(arm) -> HardPath:
    d = np.array([[0.0] * 6, [0.6, 0.3, -0.4, 0.2, 0.3, 0.5], [1.0, -0.2, -0.6, 0.5, -0.2, 0.8],
                  [0.4, -0.4, -0.2, 0.3, -0.4, 0.3], [1e-3 / np.sqrt(6)] * 6])
    return _hard("returns_near_start", arm, HOME + d)


def u_turn(arm) -> HardPath:
    e = np.array([0.5, 0.4, -0.3, 0.3, 0.2, 0.4])
    n = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    n = n - n @ e / (e @ e) * e
    n = 0.05 * n / np.linalg.norm(n)
    w = [HOME, HOME + 0.5 * e, HOME + e, HOME + e + n, HOME + 0.5 * e + n, HOME + n]
    return _hard("u_turn", arm, np.array(w))


def many_knots(arm, knots: int = 5000) -> HardPath:
    sigma = np.linspace(0.0, 1.0, knots)[:, None]
    amp = np.array([0.8, 0.3, 0.4, 0.5, 0.6, 0.9])
    freq = np.array([1.0, 2.0, 1.5, 2.5, 3.0, 1.0])
    w = HOME + amp * np.sin(np.pi * freq * sigma)
    return _hard("many_knots", arm, w)


def near_stop(arm) -> HardPath:
    e = np.array([0.4, 0.3, -0.3, 0.2, 0.3, 0.0])
    n = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 2e-3])  # wrist 3 alone keeps moving, slowly
    w = [HOME, HOME + e, HOME + n, HOME + e + 2 * n, HOME + 3 * n]
    return _hard("near_stop", arm, np.array(w))


def line_joint_at_rest(arm) -> HardPath:
    e = np.array([0.0, 0.4, -0.5, 0.3, 0.6, 0.0])
    w = HOME + np.linspace(0.0, 1.0, 4)[:, None] * e
    return _hard("line_joint_at_rest", arm, w)


def one_joint_reverses(arm) -> HardPath:
    t = np.linspace(0.0, 1.0, 5)[:, None]
    e = np.array([0.6, 0.4, 0.0, -0.5, 0.4, 0.7])
    elbow = np.zeros((5, 6))
    elbow[:, 2] = 0.6 * (1.0 - np.abs(2.0 * t[:, 0] - 1.0))  # out and back, reversing at t = 0.5
    return _hard("one_joint_reverses", arm, HOME + t * e + elbow)


def gravity_slow(arm) -> HardPath:
    stretched = np.array([0.0, 0.0, 0.0, 0.0, 1.57, 0.0])  # upper arm and forearm horizontal
    step = np.array([0.02, -0.02, 0.02, 0.02, 0.0, 0.02]) / np.sqrt(5)
    w = stretched + np.arange(6)[:, None] * step
    path = JointPath(w, arm.position_lower, arm.position_upper, arm.joint_names)
    s = np.linspace(0.0, path.length, 201)
    hold = np.max(np.abs(arm.gravity_torque(path.joint(s))), axis=0)
    effort = np.asarray(arm.effort_limit, float)
    t = np.maximum(1.1 * hold, 0.05 * effort)
    limits = JointLimits(tuple(-t), tuple(t), tuple(np.asarray(arm.velocity_limit, float)))
    return HardPath("gravity_slow", path, limits, _grid_for(path))


HARD_PATHS = {f.__name__: f for f in (returns_near_start, u_turn, many_knots, near_stop, line_joint_at_rest,
                                      one_joint_reverses, gravity_slow)}
