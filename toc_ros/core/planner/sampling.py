"""From the planned motion s(t) to the trajectory sampled in time.

Every column of the trajectory is a sample of one motion: s, ṡ, s̈ from the piecewise-
analytic s(t) (`motion.PathMotion`), θ = f(s) from the grid's quintic Hermite interpolant
and θ̇ = θ′ṡ, θ̈ = θ′s̈ + θ″ṡ² from its exact derivatives, so θ̇ and θ̈ are the time
derivatives of θ (a user differentiating the positions gets them back to the truncation
error of the differences). The torque column is the arm's inverse dynamics of those same
samples (plus the friction torque at θ̇ for a friction-aware plan).

Samples are at t_j = j Δt up to the first t_j >= T; a sample at or after T is at rest at
the end (s̈ = 0), so every sample lies on the uniform clock.

`interior_usage` evaluates the torque of the motion inside every piece (the limits are
enforced at the nodes only), for the plan's meta and for the solver's tightening.
"""

from __future__ import annotations

import numpy as np

from ..config import check_samples
from ..trajectory import Trajectory

INTERIOR = np.array([0.25, 0.5, 0.75])  # fractions of each piece where its torque is checked


def sample_times(motion, sample_period: float) -> np.ndarray:
    """The uniform clock t_j = j Δt up to the first t_j >= T (m,)."""
    T = motion.duration
    where = (f"planner: motion time {T:.4g} s / sample period {sample_period:g} s (the sample period "
             "is planner.sample_period, or controller.period for a closed loop; lower torque limits "
             "make the motion longer)")
    m = check_samples(where, np.ceil(T / sample_period - 1e-9) + 1)
    return np.arange(m) * sample_period


def sample_motion(model, grid, motion, sample_period: float, friction=None, meta=None) -> Trajectory:
    """The trajectory of `motion` on the uniform clock of `sample_period` (see `sample_times`)."""
    t = sample_times(motion, sample_period)
    return build_trajectory(model, grid, t, *motion.at(t), friction=friction, meta=meta)


def build_trajectory(model, grid, t, s, sd, sdd, friction=None, meta=None) -> Trajectory:
    """Joint-space trajectory from samples (t, s, ṡ, s̈) (m,) of a motion along the path of `grid`;
    the torque is the arm's inverse dynamics of the samples (plus the friction at θ̇)."""
    theta, d1, d2, tip = grid.position(s)
    meta = dict(meta or {})
    sd_ = sd[:, None]
    theta_dot = d1 * sd_
    theta_ddot = d1 * sdd[:, None] + d2 * sd_**2
    rigid = np.asarray(model.arm.inverse_dynamics(theta, theta_dot, theta_ddot), float)
    torque = rigid if friction is None else rigid + friction.torque(theta_dot)
    if friction is not None:
        meta["rigid_torque"] = rigid
    names = tuple(getattr(model.arm, "joint_names", [f"joint{i + 1}" for i in range(theta.shape[1])]))
    return Trajectory(t=t, theta=theta, theta_dot=theta_dot, theta_ddot=theta_ddot, torque=torque,
                      s=s, s_dot=sd, s_ddot=sdd, tip=None if tip is None else tip[0],
                      tip_speed=sd.copy() if tip is not None else None, joint_names=names, meta=meta)


def interior_torque(motion, grid, arm, friction=None, w=INTERIOR):
    """Torque (N, k, n) of `motion` inside each grid cell, at the fractions w (k,) of it.

    The arm's inverse dynamics of the motion there, as the samples have it (θ from the
    grid's quintic, θ̇ = θ′ṡ, θ̈ = θ′s̈ + θ″ṡ², plus the friction at θ̇), through the exact
    path coefficients of the quintic at those points (`PathGrid.check_points`, once per
    grid): where the grid's interpolated a, b, c drift from the dynamics of the interpolated
    θ (a path that bends sharply in joint space between two nodes) this is what the samples
    will show.
    """
    s, fp, a, b, c = grid.check_points(arm, w)
    return _torque(*motion.state_at(s), fp, a, b, c, friction)


def torque_at(motion, grid, arm, s, friction=None):
    """Torque (p, n) and joint velocity θ̇ (p, n) of `motion` at arc lengths s (p,), as
    `interior_torque` has them (the exact path coefficients of the grid's quintic there,
    computed here rather than cached)."""
    theta, d1, d2, _ = grid.position(s)
    a, b, c = (np.asarray(v, float) for v in arm.path_coefficients(theta, d1, d2))
    x, u = motion.state_at(s)
    return _torque(x, u, d1, a, b, c, friction), d1 * np.sqrt(np.maximum(x, 0.0))[:, None]


def _torque(x, u, fp, a, b, c, friction):
    """a s̈ + b ṡ² + c (+ the friction at θ̇ = f′ ṡ) at the states (x = ṡ², u = s̈) (...)."""
    tau = a * u[..., None] + b * x[..., None] + c
    if friction is not None:
        tau = tau + friction.torque(fp * np.sqrt(x)[..., None])
    return tau


def interior_usage(motion, grid, arm, tmin, tmax, friction=None, w=INTERIOR):
    """Worst |τ|/limit (P,) inside each piece of `motion` (see `interior_torque`)."""
    tau = interior_torque(motion, grid, arm, friction, w)
    return np.maximum(tau / tmax, tau / tmin).max(axis=(1, 2))
