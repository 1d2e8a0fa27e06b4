"""The nominal motion of a run: the time-optimal plan, or the equivalent trapezoid.

`nominal_plan` is the one way a nominal motion is planned, for `toc-ros simulate` and the
other commands (through `sim.runner`), the planner node and `toc-ros plan`. It needs the
planner and the model only, not the plant, so that the planner node starts without loading
the plant's kernels.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..errors import ConfigError
from ..model.friction import LinearFriction
from ..planner import PlanResult, equivalent_trapezoid, plan
from ..trajectory import Trajectory

PROFILES = ("optimal", "trapezoid")


@dataclass(frozen=True)
class NominalPlan:
    """A planned nominal motion.

    trajectory : what the loop is to follow (the time-optimal plan, or the trapezoid)
    optimal_time : s, the time-optimal plan's motion time
    result : the time-optimal `PlanResult` (method, grid, solve time, phase plane)
    profile : "optimal" or "trapezoid"
    limits : the torque limits planned with
    friction : the friction lines kept inside the limits, None for a rigid-body plan
    """

    trajectory: Trajectory
    optimal_time: float
    result: PlanResult
    profile: str
    limits: object
    friction: LinearFriction | None = None


def nominal_plan(model, profile: str = "optimal", *, limits=None, torque_limit: float | None = None,
                 method: str | None = None, grid_points: int | None = None, friction_aware: bool = False,
                 friction: LinearFriction | None = None, trapezoid_accel: float = 8.0,
                 motion_time: float | None = None, period: float | None = None) -> NominalPlan:
    """Plan the nominal motion: the time-optimal plan, or for profile "trapezoid" the
    equivalent trapezoid at `motion_time` (default: the optimal time).

    Parameters
    ----------
    model : Model; its config gives every default
    profile : "optimal" or "trapezoid"
    limits : LimitsConfig (default `model.config.limits`); `torque_limit` (N m) replaces it
        by ±torque_limit on both joints
    method, grid_points : the planner's (default `model.config.planner`)
    friction_aware : keep u_d + T_f within the limits, with the lines `friction` (default:
        the config's friction section); ConfigError when there are none
    trapezoid_accel : m/s², tip acceleration and deceleration of the trapezoid
    motion_time : s, the trapezoid's motion time (only with profile "trapezoid")
    period : s, the trajectory's clock (default `model.config.controller.period`)
    """
    cfg = model.config
    if profile not in PROFILES:
        raise ConfigError(f"profile: expected one of {', '.join(PROFILES)}, got {profile!r}")
    if limits is None:
        limits = cfg.limits
    if torque_limit is not None:
        if not (np.isfinite(torque_limit) and torque_limit > 0):
            raise ConfigError(f"torque_limit: expected a positive torque in N m, got {torque_limit!r}")
        limits = replace(limits, torque_max=(torque_limit,) * 2, torque_min=(-torque_limit,) * 2)
    if motion_time is not None:
        if profile != "trapezoid":
            raise ConfigError("motion_time: only the trapezoid mode takes a motion time (the optimal "
                              "plan's time follows from the torque limits)")
        if not (np.isfinite(motion_time) and motion_time > 0):
            raise ConfigError(f"motion_time: expected a positive time in s, got {motion_time!r}")
    lines = None
    if friction_aware:
        lines = config_friction(model, friction)
        if lines is None:
            raise ConfigError("friction_aware: no friction model to plan with (the config has no "
                              "`friction` section and no fitted lines were given)")
    method = method or cfg.planner.method
    grid_points = cfg.planner.grid_points if grid_points is None else grid_points
    period = cfg.controller.period if period is None else period
    result = plan(model, limits=limits, method=method, grid_points=grid_points, friction=lines,
                  sample_period=period)
    t_opt = float(result.motion_time)
    traj = result.trajectory
    if profile == "trapezoid":
        traj = equivalent_trapezoid(model, motion_time or t_opt, accel=trapezoid_accel, sample_period=period,
                                    limits=limits, grid_points=grid_points)
    return NominalPlan(traj, t_opt, result, profile, limits, lines)


def config_friction(model, friction: LinearFriction | None = None) -> LinearFriction | None:
    """`friction` if given, else the config's friction lines (None when it has none)."""
    if friction is None and model.config.friction is not None:
        return LinearFriction.from_config(model.config.friction)
    return friction


