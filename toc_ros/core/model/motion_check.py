"""Checks of a commanded motion against the arm as built, before anything acts on it.

A trajectory (times t, joint positions and velocities at each point) is accepted only if

- it has at most `trajectory.max_points` points (`check_point_count`, made before a reader
  converts any point);
- every position lies in its joint's range [`arm.joint_min`, `arm.joint_max`];
- every velocity is within the motor's rated speed `motor.peak_speed` (the rating itself);
- consecutive points are consistent with their spacing: |θ_k − θ_k−1| is at most
  `motor.peak_speed` · (t_k − t_k−1) · (1 + SPACING_MARGIN);
- the five-bar can be assembled at every point: its two distal links meet
  (`FiveBarArm.state` raises `KinematicsError` where they cannot).

A serial arm (`MotionLimits.from_serial_model`) has the same checks on its n joints with the
URDF's ranges and the config's `limits.velocity_max` (a joint without either is free in it), at
most `config.MAX_SAMPLES` points, and no assembly check (an open chain assembles anywhere). Its
speed limit is the one the planner plans with, which a time-optimal plan rides: the check allows
SERIAL_SPEED_TOLERANCE of it on top, for the planner's rounding (the packaged Panda's plan
reaches 1.5e-6 above it, the UR5's 7.7e-7). Its spacing margin is SERIAL_SPACING_MARGIN: the
inverse-PD correction z of a serial arm's stiff torque loop moves the reference faster than the
plan where the torque rises at the start (the packaged UR5's and Panda's references step at most
1.27 times their speed limit in a period, in every mode), so 0.5 covers that with room while a
jump no joint can make is still refused.

Each refusal is an `InputError` naming the place, the point index and the field, e.g.
``reference_trajectory: points[5].positions[1]: 1e+308 rad is outside joint 2's range
[-2.2, 4.1] rad (arm.joint_min, arm.joint_max)``.

Spacing margin. A trajectory whose speed stays within the rating moves at most the rating
times Δt between two points (mean value theorem), so the margin only has to cover what the
reference positions add to the arm's own motion: the preshaper's inverse-PD correction z in
y = θ_d + z. On the default path its step is at most 1.4 % of a step at the rated speed (0.21
mrad at ±30 N m, the motors' peak torque, in torque mode; 0.08 mrad at ±10 N m), so
SPACING_MARGIN = 0.1 covers it seven times over. A jump that no motor can make in one
period (an angle off by a turn, a garbage value, a lost stretch of points) is refused.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError, KinematicsError
from .arm import FiveBarArm

SPACING_MARGIN = 0.1
SERIAL_SPEED_TOLERANCE = 1e-5  # relative, on a serial arm's limits.velocity_max
SERIAL_SPACING_MARGIN = 0.5


@dataclass(frozen=True)
class MotionLimits:
    """What a trajectory may ask of the arm: arrays (n,) per joint, in the configured order.

    joint_min, joint_max : range of each motor angle, rad (arm.joint_min, arm.joint_max)
    peak_speed : rated speed of each motor, rad/s (motor.peak_speed)
    max_points : most points of one trajectory (trajectory.max_points)
    arm : the five-bar whose assembly is checked (None: a serial arm, nothing to assemble)
    sources : the config keys the refusals name for the ranges, the speeds, the point count
    spacing_margin : the margin of the spacing check (module docstring)
    """

    joint_min: np.ndarray
    joint_max: np.ndarray
    peak_speed: np.ndarray
    max_points: int
    arm: FiveBarArm | None
    sources: tuple[str, str, str] = ("arm.joint_min, arm.joint_max", "motor.peak_speed",
                                     "trajectory.max_points")
    spacing_margin: float = SPACING_MARGIN

    @classmethod
    def from_config(cls, config) -> MotionLimits:
        """From a full `Config` (sections arm, motor, trajectory)."""
        return cls(np.asarray(config.arm.joint_min, float), np.asarray(config.arm.joint_max, float),
                   np.asarray(config.motor.peak_speed, float), int(config.trajectory.max_points),
                   FiveBarArm(config.arm))

    @classmethod
    def from_serial_model(cls, model) -> MotionLimits:
        """From a `serial_model.SerialModel`: the URDF's joint ranges (±inf where it gives
        none), the speed limits of its `limits` (inf where none) with SERIAL_SPEED_TOLERANCE,
        `config.MAX_SAMPLES` points."""
        from ..config import MAX_SAMPLES
        from .serial_model import position_limits

        lower, upper = position_limits(model.arm)
        vmax = model.config.limits.velocity_max
        speed = np.full(model.arm.n, np.inf) if vmax is None else \
            np.asarray(vmax, float) * (1.0 + SERIAL_SPEED_TOLERANCE)
        return cls(np.asarray(lower, float), np.asarray(upper, float), speed, MAX_SAMPLES, None,
                   ("the URDF's joint limits", "limits.velocity_max", "the most samples of a run"),
                   SERIAL_SPACING_MARGIN)


def motion_limits(limits_or_config) -> MotionLimits:
    """`limits_or_config` as MotionLimits (a `Config` is converted)."""
    if isinstance(limits_or_config, MotionLimits):
        return limits_or_config
    return MotionLimits.from_config(limits_or_config)


def check_point_count(n: int, limits_or_config, where: str) -> None:
    """InputError when a trajectory of `n` points is longer than allowed."""
    most = motion_limits(limits_or_config).max_points
    if n > most:
        raise InputError(f"{where}: points: {n} points, more than the {most} allowed "
                         f"({motion_limits(limits_or_config).sources[2]})")


def check_motion(limits_or_config, t, positions, velocities, where: str, columns=None) -> None:
    """Check a trajectory (t (n,) s; positions, velocities (n, 2) in the configured joint
    order) against the limits (a `MotionLimits` or a `Config`); InputError naming `where`,
    the first offending point and the field.

    `columns` (optional) gives, per configured joint, its index in the message's arrays, so
    that the field named is the one the sender wrote.
    """
    lim = motion_limits(limits_or_config)
    t = np.asarray(t, float)
    pos = np.asarray(positions, float)
    vel = np.asarray(velocities, float)
    n_j = len(lim.joint_min)
    cols = list(range(n_j)) if columns is None else list(columns)
    check_point_count(len(t), lim, where)
    if pos.shape != (len(t), n_j) or vel.shape != (len(t), n_j):
        raise InputError(f"{where}: expected positions and velocities of shape {(len(t), n_j)}, got "
                         f"{pos.shape} and {vel.shape}")

    # ranges (written so that NaN fails too)
    bad = ~((pos >= lim.joint_min) & (pos <= lim.joint_max))
    if bad.any():
        k, j = _first(bad)
        raise InputError(f"{where}: points[{k}].positions[{cols[j]}]: {pos[k, j]:.6g} rad is outside "
                         f"joint {j + 1}'s range [{lim.joint_min[j]:g}, {lim.joint_max[j]:g}] rad "
                         f"({lim.sources[0]})")
    bad = ~(np.abs(vel) <= lim.peak_speed)
    if bad.any():
        k, j = _first(bad)
        raise InputError(f"{where}: points[{k}].velocities[{cols[j]}]: {vel[k, j]:.6g} rad/s is beyond "
                         f"joint {j + 1}'s rated speed {lim.peak_speed[j]:g} rad/s ({lim.sources[1]})")

    # spacing: the positions are within range, so their differences are finite
    step = np.abs(np.diff(pos, axis=0))
    dt = np.diff(t)
    most = lim.peak_speed[None, :] * dt[:, None] * (1.0 + lim.spacing_margin)
    bad = ~(step <= most)
    if bad.any():
        k, j = _first(bad)
        raise InputError(f"{where}: points[{k + 1}].positions[{cols[j]}]: a step of {step[k, j]:.6g} rad "
                         f"from points[{k}] in {dt[k]:.6g} s; joint {j + 1} can move at most "
                         f"{most[k, j]:.6g} rad in that time ({lim.sources[1]} {lim.peak_speed[j]:g} rad/s, "
                         f"margin {lim.spacing_margin:g})")

    k = _first_unassembled(lim.arm, pos) if lim.arm is not None else None
    if k is not None:
        try:
            lim.arm.state(pos[k])
        except KinematicsError as exc:
            reason = str(exc)
        raise InputError(f"{where}: points[{k}].positions: {pos[k].tolist()} rad is outside the "
                         f"assembled workspace ({reason})")


START_TOLERANCE = 1e-9  # rad: a plan's first point rounded off the path's start


def starts_at(first, point) -> bool:
    """True when a plan's first point `first` (n,) is `point` (n,) to rounding: the test by
    which the nodes tell a motion (from the path's start) from the return along the reversed
    path between repetitions."""
    first, point = np.asarray(first, float), np.asarray(point, float)
    return first.shape == point.shape and bool(np.max(np.abs(first - point)) <= START_TOLERANCE)


def _first(bad: np.ndarray) -> tuple[int, int]:
    """(point, joint) of the first True of a (n, joints) mask, point-major."""
    k = int(np.argmax(bad.any(axis=1)))
    return k, int(np.argmax(bad[k]))


def _assembles(arm: FiveBarArm, theta: np.ndarray) -> bool:
    try:
        arm.state(theta)
    except KinematicsError:
        return False
    return True


def _first_unassembled(arm: FiveBarArm, pos: np.ndarray, chunk: int = 1024) -> int | None:
    """Index of the first configuration where the closed chain cannot be assembled, or None.

    One vectorised call when every point assembles; otherwise the first failing chunk of
    `chunk` points, then the point in it (a few thousand small calls at most).
    """
    if _assembles(arm, pos):
        return None
    for start in range(0, len(pos), chunk):
        block = pos[start:start + chunk]
        if not _assembles(arm, block):
            for k, theta in enumerate(block):
                if not _assembles(arm, theta):
                    return start + k
    raise AssertionError("unreachable: the whole trajectory failed but no point does")
