"""Sampled joint trajectory: what the planner produces and everything downstream consumes."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import InputError


@dataclass(frozen=True)
class Trajectory:
    """A trajectory sampled at times t (n,), usually 1 kHz, rest to rest.

    Attributes
    ----------
    t : (n,) s, strictly increasing, t[0] = 0
    theta, theta_dot, theta_ddot : (n, 2) rad, rad/s, rad/s^2
    torque : (n, 2) N m, nominal motor torque u_d (includes friction if planned with it)
    s, s_dot, s_ddot : (n,) m, m/s, m/s^2 path parameter (tip arc length); may be None
    tip, tip_speed : (n, 2) m and (n,) m/s; may be None
    joint_names : names of the two joints
    meta : free-form facts (method, limits, grid...)
    """

    t: np.ndarray
    theta: np.ndarray
    theta_dot: np.ndarray
    theta_ddot: np.ndarray
    torque: np.ndarray
    s: np.ndarray | None = None
    s_dot: np.ndarray | None = None
    s_ddot: np.ndarray | None = None
    tip: np.ndarray | None = None
    tip_speed: np.ndarray | None = None
    joint_names: tuple[str, ...] = ("joint1", "joint2")
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        n = len(self.t)
        if n < 2:
            raise InputError(f"trajectory.t: expected at least 2 samples, got {n}")
        if not np.all(np.diff(self.t) > 0):
            raise InputError("trajectory.t: expected strictly increasing times")
        for name in ("theta", "theta_dot", "theta_ddot", "torque"):
            a = getattr(self, name)
            if a.shape != (n, len(self.joint_names)):
                raise InputError(f"trajectory.{name}: expected shape {(n, len(self.joint_names))}, "
                                 f"got {a.shape}")
            if not np.all(np.isfinite(a)):
                raise InputError(f"trajectory.{name}: non-finite values")

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    @property
    def sample_period(self) -> float:
        return float(np.median(np.diff(self.t)))

    def __len__(self) -> int:
        return len(self.t)
