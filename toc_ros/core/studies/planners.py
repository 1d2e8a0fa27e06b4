"""Planners for the studies on serial arms: one call `plan_one(model, limits, grid_points)` per method.

`planner(name)` maps a method name onto such a callable (`planner.plan` with that method);
a study takes either a name or any callable with that signature.

`JointLimits` holds the limits of a serial arm (`arm_limits` reads them from its URDF).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError


@dataclass(frozen=True)
class JointLimits:
    """Box limits per joint: torque_min < 0 < torque_max (N m), velocity_max and
    acceleration_max (rad/s, rad/s², symmetric; None: no such limit)."""

    torque_min: tuple
    torque_max: tuple
    velocity_max: tuple | None = None
    acceleration_max: tuple | None = None


def arm_limits(arm, torque_scale: float = 1.0, velocity: bool = True, acceleration_max=None) -> JointLimits:
    """The URDF's limits of a `SerialArm`: ±torque_scale × effort_limit, its velocity_limit
    (if `velocity`), and `acceleration_max` (n,) rad/s² or None."""
    t = torque_scale * np.asarray(arm.effort_limit, float)
    if not np.all(t > 0.0):
        i = int(np.argmax(~(t > 0.0)))
        raise InputError(f"arm.effort_limit[{i}]: the URDF gives {float(arm.effort_limit[i])!r} N m; "
                         "expected > 0 (give the limits explicitly)")
    v = tuple(np.asarray(arm.velocity_limit, float)) if velocity else None
    a = None if acceleration_max is None else tuple(np.asarray(acceleration_max, float))
    return JointLimits(tuple(-t), tuple(t), v, a)


def _plan(method):
    def plan_one(model, limits, grid_points):
        from ..planner import plan

        # the studies check the samples themselves: toppra is timed on its own work
        return plan(model, limits=limits, method=method, grid_points=grid_points, check_toppra=False)

    return plan_one


PLANNERS = {"ni": _plan("ni"), "toppra": _plan("toppra")}


def planner(method):
    """`plan_one(model, limits, grid_points)` of a method name (`PLANNERS`), or `method` itself
    if it is callable."""
    if callable(method):
        return method
    if method not in PLANNERS:
        raise InputError(f"method: expected one of {', '.join(PLANNERS)} or a callable "
                         f"plan_one(model, limits, grid_points), got {method!r}")
    return PLANNERS[method]
