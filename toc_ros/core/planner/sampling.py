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
that starts there: s̈ is right-continuous). Last, where a sample's torque is still beyond a
limit, its s̈ is moved into [α, β] at that sample's own state (`project_controls`); the
worst ratio before and the largest change are recorded in the trajectory's meta.

Samples are at t_j = j Δt up to the first t_j >= T; a sample at or after T is at rest at
the end (s̈ = 0), so every sample lies on the uniform clock.
"""

from __future__ import annotations

import numpy as np

from ..config import check_samples
from ..errors import PlanningError
from ..trajectory import Trajectory
from .bounds import make_bounds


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
    where = (f"planner: motion time {T:.4g} s / sample period {sample_period:g} s (the sample period "
             "is planner.sample_period, or controller.period for a closed loop; lower torque limits "
             "make the motion longer)")
    m = check_samples(where, np.ceil(T / sample_period - 1e-9) + 1)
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


def build_trajectory(model, grid, t, s, sd, sdd, friction=None, meta=None, project=None) -> Trajectory:
    """Joint-space trajectory from sampled (s, ṡ, s̈) along the path of `grid`.

    project: (tmin, tmax) to move s̈ into [α, β] at each sample's own state where its torque
    is beyond a limit (see `project_controls`), or None to keep s̈ as given.
    """
    theta, fp, fpp, a, b, c, tip = grid.evaluate(s)
    meta = dict(meta or {})
    sd_ = sd[:, None]
    theta_dot = fp * sd_
    rigid = a * sdd[:, None] + b * sd_**2 + c
    torque = rigid if friction is None else rigid + friction.torque(theta_dot)
    if project is not None:
        sdd, rigid, torque, info = project_controls(s, sd, sdd, a, b, c, fp, friction, rigid, torque,
                                                    *project)
        meta.update(info)
    theta_ddot = fp * sdd[:, None] + fpp * sd_**2
    if friction is not None:
        meta["rigid_torque"] = rigid
    names = tuple(getattr(model.arm, "joint_names", [f"joint{i + 1}" for i in range(theta.shape[1])]))
    return Trajectory(t=t, theta=theta, theta_dot=theta_dot, theta_ddot=theta_ddot, torque=torque,
                      s=s, s_dot=sd, s_ddot=sdd, tip=tip, tip_speed=sd.copy() if tip is not None else None,
                      joint_names=names, meta=meta)


def project_controls(s, sd, sdd, a, b, c, fp, friction, rigid, torque, tmin, tmax):
    """Move s̈ into [α(s, ṡ), β(s, ṡ)] at the samples whose torque is beyond a limit, with
    friction in the sample's own direction.

    The interpolated control is within O(h²) of the limits; where the exact bounds differ
    more - at rest (T_f(0) = 0 while the plan uses the moving friction), inside the cell of
    a Coulomb sign change, and where the concave viscous term d√x bends away from the cell's
    straight line near rest - this is the correction (s̈ inside [α, β] is exactly the torque
    inside the limits). Returns (s̈, rigid torque, torque, facts): the worst torque / limit
    before, the largest change of s̈ and the number of samples changed. A sample above the
    velocity limit curve (α > β, by the O(h²) of the interpolation) takes the s̈ of least
    worst torque / limit instead (`least_overshoot`).
    """
    bad = np.nonzero(np.any((torque > tmax) | (torque < tmin), axis=1))[0]
    worst = torque[bad] if len(bad) else torque
    info = {"unprojected_max_torque_ratio": float(np.max(np.maximum(worst / tmax, worst / tmin))),
            "projection_max_m_s2": 0.0, "projected_samples": int(len(bad))}
    if len(bad) == 0:
        return sdd, rigid, torque, info
    bounds = make_bounds(s[bad], a[bad], b[bad], c[bad], tmin, tmax, friction, fp[bad], s_dot=sd[bad])
    alpha, beta = bounds.alpha_beta(sd[bad] ** 2)
    new = np.clip(sdd[bad], alpha, beta)
    above = np.nonzero(alpha > beta)[0]
    if len(above):
        q = bad[above]
        new[above] = least_overshoot(sdd[q], a[q], torque[q], tmin, tmax)
    info["projection_max_m_s2"] = float(np.max(np.abs(new - sdd[bad])))
    sdd, rigid, torque = sdd.copy(), rigid.copy(), torque.copy()
    delta = (new - sdd[bad])[:, None] * a[bad]
    sdd[bad] = new
    rigid[bad] += delta
    torque[bad] += delta
    return sdd, rigid, torque, info


def least_overshoot(u0, a, torque, tmin, tmax):
    """s̈ (m,) minimising max_j max(τ_j/τ_max,j, τ_j/τ_min,j) with τ_j = torque_j + a_j (s̈ - u0).

    Each joint's ratio is a V in s̈, so the minimum of their maximum lies where two of the
    2n lines cross (or at u0 if no two cross): try all crossings. Unlike the midpoint of
    [β, α], this does not move s̈ by the large amount a joint with a_i near 0 (a dynamic
    singularity) asks for at the expense of the others.
    """
    lim = np.concatenate([np.broadcast_to(tmax, a.shape), np.broadcast_to(tmin, a.shape)], axis=1)
    slope = np.concatenate([a, a], axis=1) / lim  # (m, 2n): ratio = q + slope (s̈ - u0)
    q = np.concatenate([torque, torque], axis=1) / lim
    p1, p2 = np.triu_indices(slope.shape[1], 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        cross = (q[:, p2] - q[:, p1]) / (slope[:, p1] - slope[:, p2])
    cand = np.concatenate([np.zeros((len(u0), 1)), np.where(np.isfinite(cross), cross, 0.0)], axis=1)
    worst = np.max(q[:, None, :] + slope[:, None, :] * cand[:, :, None], axis=2)
    return u0 + cand[np.arange(len(u0)), np.argmin(worst, axis=1)]
