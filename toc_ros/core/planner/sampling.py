"""From the phase-plane profile to a trajectory sampled in time.

The profile is a chain of constant-acceleration pieces: on a piece of length ℓ from x0 to x1
(x = ṡ²) the acceleration is u = (x1 - x0)/(2ℓ), the duration 2ℓ/(√x0 + √x1), and s(t),
ṡ(t) are exact quadratics, so sampling at 1 kHz needs no integration and the end (s = L,
ṡ = 0) is reached exactly at the motion time T.

What s̈ is reported. The optimal control is bang-bang: at every sample of an arc some joint
is at its limit. The piece's constant u is the mean over the cell of that control; the
control itself is the straight line between the pointwise controls at the cell's two ends
(the trapezoidal rule integrates exactly that line), so s̈ at a sample is that line
evaluated at the sample's s. The torque recomputed from (θ, θ̇, θ̈) is then at the limit
within O(h²) everywhere, switch instants included (a sample at a switch takes the piece
that starts there: s̈ is right-continuous).

Samples are at t_j = j Δt up to the first t_j >= T; a sample at or after T is at rest at
the end (s̈ = 0), so every sample lies on the uniform clock.
"""

from __future__ import annotations

import numpy as np

from ..errors import PlanningError
from ..trajectory import Trajectory


def time_law(cols):
    """Start time of each piece (P+1,) and the piece durations (P,)."""
    s0, ell, x0, x1 = cols[:4]
    v = np.sqrt(np.maximum(x0, 0.0)) + np.sqrt(np.maximum(x1, 0.0))
    if np.any(v <= 0.0):
        k = int(np.argmax(v <= 0.0))
        raise PlanningError(f"the profile stops at s={s0[k]:.4f} m (zero speed over a piece)")
    dt = 2.0 * ell / v
    return np.concatenate([[0.0], np.cumsum(dt)]), dt


def sample_phase(cols, t_start, sample_period: float, length: float):
    """Sample (t, s, ṡ, s̈) on the uniform clock (arrays (m,))."""
    s0, ell, x0, x1, uL, uR = cols
    T = float(t_start[-1])
    m = int(np.ceil(T / sample_period - 1e-9)) + 1
    t = np.arange(m) * sample_period
    p = np.clip(np.searchsorted(t_start, t, side="right") - 1, 0, len(s0) - 1)
    tau = t - t_start[p]
    v0 = np.sqrt(np.maximum(x0[p], 0.0))
    u = (x1[p] - x0[p]) / (2.0 * ell[p])
    w = np.clip((v0 + 0.5 * u * tau) * tau, 0.0, ell[p])
    s = np.minimum(s0[p] + w, length)
    sd = np.maximum(v0 + u * tau, 0.0)
    sdd = uL[p] + (uR[p] - uL[p]) * (w / ell[p])
    done = t >= T * (1.0 - 1e-12)
    s[done], sd[done], sdd[done] = length, 0.0, 0.0
    return t, s, sd, sdd


def build_trajectory(model, grid, t, s, sd, sdd, friction=None, meta=None) -> Trajectory:
    """Joint-space trajectory from sampled (s, ṡ, s̈) along the path of `grid`."""
    theta, fp, fpp = grid.joint(s)
    a, b, c = grid.coefficients(s)
    sd_ = sd[:, None]
    theta_dot = fp * sd_
    theta_ddot = fp * sdd[:, None] + fpp * sd_**2
    rigid = a * sdd[:, None] + b * sd_**2 + c
    meta = dict(meta or {})
    torque = rigid
    if friction is not None:
        torque = rigid + friction.torque(theta_dot)
        meta["rigid_torque"] = rigid
    path = model.path
    tip = path.tip(s) if hasattr(path, "tip") else None
    names = tuple(getattr(model.arm, "joint_names", [f"joint{i + 1}" for i in range(theta.shape[1])]))
    return Trajectory(t=t, theta=theta, theta_dot=theta_dot, theta_ddot=theta_ddot, torque=torque,
                      s=s, s_dot=sd, s_ddot=sdd, tip=tip, tip_speed=sd.copy() if tip is not None else None,
                      joint_names=names, meta=meta)
