"""RunResult: the time series of one closed-loop run, from the offline runner or the recorder."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class RunResult:
    """Time series of one closed-loop run.

    Sample arrays have n + 1 rows (t_0 .. t_n); interval arrays n rows, row k covering
    [t_k, t_k+1). Joint arrays have a column per joint (2 on the five-bar).

    t : (n+1,) s
    theta, theta_dot : true joint state, rad, rad/s (for metrics; the controller never sees it)
    position, velocity : encoder position and driver velocity estimate, rad, rad/s
    reference : (n+1, joints) reference y fed to the PD at each tick, rad
    tip : (n+1, 2) true tip position, m (None when run without a model)
    command : (n, joints) controller output (velocity mode rad/s, torque mode N m)
    torque : (n, joints) actual motor torque averaged over the interval, N m
    saturated : (n, joints) bool, controller or driver limit active
    motion_time : s, end of the nominal motion
    meta : mode, plant level, refused commands, wall time of the loop
    """

    t: np.ndarray
    theta: np.ndarray
    theta_dot: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    reference: np.ndarray
    tip: np.ndarray
    command: np.ndarray
    torque: np.ndarray
    saturated: np.ndarray
    motion_time: float
    meta: dict = field(default_factory=dict)
