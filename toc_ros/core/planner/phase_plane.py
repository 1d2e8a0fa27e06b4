"""The velocity limit curve and its switching points (paper §2; PAPER_NOTES §7).

On the MVC α = β = u*. Switching points, where an optimal profile can touch the MVC:

- tangent: where 2u* - dx_mvc/ds changes sign from + to - as s grows (the α-curve arriving
  and the β-curve leaving both stay below the MVC); located between nodes by linear
  interpolation of that difference;
- discontinuity: jumps of the MVC - with friction, where some f′_i changes sign (the Coulomb
  term jumps) - and jumps of its slope at the path's spline knots (f‴ jumps there), where
  the sign change of 2u* - dx_mvc/ds is a corner rather than a tangency;
- singular: where some a_i = m_i(s) crosses zero (a dynamic singularity); there row i does
  not contain s̈ and bounds x alone, x* = (τ_i - c_i)/b_i for the limit that makes it
  positive (with viscous friction the root of b_i y² + d_i y + c_i = τ_i); kept when the
  MVC there is x*, i.e. when no other pair of rows is tighter.

`singular_control` is the profile's s̈ through a singular point (L'Hôpital), which the
planner puts at the singular nodes of its refined grid. The sweeps do not need this list
(the backward sweep restarts from every MVC node that needs it); it is reported, and each
point says whether the optimal profile touches the MVC there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SwitchingPoint:
    s: float            # m
    s_dot: float        # m/s, on the MVC
    kind: str           # "tangent" | "discontinuity" | "singular"
    joint: int | None   # the joint whose a_i vanishes (singular) or whose f′ changes sign
    on_profile: bool    # the optimal profile touches the MVC here

    def to_dict(self, joint_names=None) -> dict:
        """JSON form; `joint` is the joint's name from `joint_names` when given, else its index."""
        joint = self.joint
        if joint is not None and joint_names is not None:
            joint = joint_names[joint]
        return {"s": self.s, "s_dot": self.s_dot, "kind": self.kind, "joint": joint,
                "on_profile": self.on_profile}


def switching_points(bounds, x_mvc, u_mvc, x_profile, friction=None, dtheta=None, knot_nodes=()):
    """Switching points on the MVC at the nodes of `bounds` (list of SwitchingPoint)."""
    knots = set(int(k) for k in knot_nodes)
    s = bounds.s
    out = []
    finite = np.isfinite(x_mvc)
    a = bounds.a
    n = a.shape[1]  # constraint rows: the joint torques, then any joint accelerations
    joints = dtheta.shape[1] if dtheta is not None else n
    sing_k = set()
    # singular points: a_i changes sign between nodes k and k+1
    for i in range(n):
        # a sign change inside a cell, or a zero at its left node (the refined grid has s* as a node)
        ks = np.nonzero((np.sign(a[:-1, i]) * np.sign(a[1:, i]) < 0) | (a[:-1, i] == 0.0))[0]
        for k in ks:
            w = a[k, i] / (a[k, i] - a[k + 1, i]) if a[k, i] != a[k + 1, i] else 0.0
            x_star = _singular_x(bounds, k, w)
            if x_star is None or x_star > (1.0 + 1e-6) * np.nanmax(x_mvc[k:k + 2]):
                continue  # no bound, or another pair of rows is tighter there (three or more rows)
            sing_k.update(range(k - 3, k + 5))
            out.append((s[k] + w * (s[k + 1] - s[k]), x_star, "singular", i % joints, k))
    # discontinuities: Coulomb jumps where f′_i changes sign (friction-aware planning)
    if friction is not None and dtheta is not None:
        for i in range(joints):
            f = dtheta[:, i]
            for k in np.nonzero(np.sign(f[:-1]) * np.sign(f[1:]) < 0)[0]:
                w = f[k] / (f[k] - f[k + 1])
                xk = np.nanmin([x_mvc[k], x_mvc[k + 1]])
                if np.isfinite(xk):
                    out.append((s[k] + w * (s[k + 1] - s[k]), xk, "discontinuity", i, k))
    # tangent points: 2u* - dx_mvc/ds from + to -
    if np.count_nonzero(finite) > 2:
        slope = np.full_like(x_mvc, np.nan)
        with np.errstate(invalid="ignore"):  # inf - inf where nothing limits ṡ
            slope[1:-1] = (x_mvc[2:] - x_mvc[:-2]) / (s[2:] - s[:-2])
        F = 2.0 * u_mvc - slope
        ok = np.isfinite(F[:-1]) & np.isfinite(F[1:])
        for k in np.nonzero(ok & (F[:-1] > 0) & (F[1:] <= 0))[0]:
            if k in sing_k:
                continue
            w = F[k] / (F[k] - F[k + 1])
            kind = "discontinuity" if k in knots or k + 1 in knots else "tangent"
            xk = x_mvc[k] + w * (x_mvc[k + 1] - x_mvc[k])
            out.append((s[k] + w * (s[k + 1] - s[k]), xk, kind, None, k))
    points = []
    for sp, xs, kind, joint, k in sorted(out):
        lo, hi = max(k - 2, 0), min(k + 4, len(s))
        with np.errstate(invalid="ignore"):  # inf - inf where nothing limits ṡ
            gap = (x_mvc[lo:hi] - x_profile[lo:hi]) / np.maximum(x_mvc[lo:hi], 1e-12)
        touch = bool(np.any(np.isfinite(gap) & (gap < 1e-3)))
        points.append(SwitchingPoint(float(sp), float(np.sqrt(max(xs, 0.0))), kind, joint, touch))
    return points


def _singular_x(bounds, k, w):
    """x* at the zero of a_i between nodes k, k+1 (w in [0, 1]): the bound of row i alone,
    tmin <= b x + d y + c <= tmax, for the limit that makes it positive; None if there is none.

    (With two rows every pair contains row i, so the MVC at s* is x*; with more, the caller
    keeps s* only where no other pair is tighter.)"""
    lerp = lambda v: (1 - w) * v[k] + w * v[k + 1]  # noqa: E731
    a = lerp(bounds.a)
    i = int(np.argmin(np.abs(a)))
    x = row_bound(*(lerp(v)[i:i + 1] for v in (bounds.b, bounds.d, bounds.c, bounds.tmin, bounds.tmax)))[0]
    return float(x) if np.isfinite(x) else None


def row_bound(b, d, c, tmin, tmax):
    """The x = ṡ² (k,) at which a row without s̈ (a = 0) reaches a limit: the smallest positive
    root y² of b y² + d y + c = τ over its two limits τ (inf if none)."""
    out = np.full(len(b), np.inf)
    for lim in (tmin, tmax):
        with np.errstate(divide="ignore", invalid="ignore"):
            disc = d * d - 4.0 * b * (c - lim)
            linear = np.where(b == 0.0, (lim - c) / d, np.nan)  # b = 0: d y + c = τ
            for y in ((-d + np.sqrt(disc)) / (2.0 * b), (-d - np.sqrt(disc)) / (2.0 * b), linear):
                ok = np.isfinite(y) & (y > 0.0)
                out = np.where(ok, np.minimum(out, y * y), out)
    return out


def singular_control(bounds, joint, x_star):
    """s̈ (k,) of the profile through k dynamic singularities (PAPER_NOTES §7).

    bounds: `Bounds` at 3k points, s* - δ (k), s* + δ (k), s* (k), with a_i(s*) = 0 for
    i = joint (k,); x_star (k,): ṡ² at s* (the bound of row i alone). With joint i at its
    limit on both sides, differentiating a_i u + b_i x + d_i y + c_i = τ_i along s at
    a_i = 0 (dx/ds = 2u, dy/ds = u/y) gives
    u* = -(b_i′ x* + d_i′ y* + c_i′) / (a_i′ + 2 b_i + d_i / y*) (L'Hôpital). The pointwise
    bounds are degenerate there (α = β = the other joint's limit just beside s*, a different
    one on each side), so this is the control the sweeps use at s*. Clipped into the other
    joints' interval at (s*, x*); 0 where x* is not finite and positive.
    """
    k = len(joint)
    lo_, hi_, mid = np.arange(k), np.arange(k, 2 * k), np.arange(2 * k, 3 * k)
    ds = bounds.s[hi_] - bounds.s[lo_]
    der = [(v[hi_, joint] - v[lo_, joint]) / ds for v in (bounds.a, bounds.b, bounds.c, bounds.d)]
    ok = np.isfinite(x_star) & (x_star > 0.0)
    x = np.where(ok, x_star, 1.0)
    y = np.sqrt(x)
    b, d = bounds.b[mid, joint], bounds.d[mid, joint]
    u = -(der[1] * x + der[3] * y + der[2]) / (der[0] + 2.0 * b + d / y)
    for j in range(bounds.a.shape[1]):
        a_j = bounds.a[mid, j]
        other = (joint != j) & (a_j != 0.0)
        r = bounds.b[mid, j] * x + bounds.d[mid, j] * y + bounds.c[mid, j]
        with np.errstate(divide="ignore", invalid="ignore"):
            ends = np.sort([(bounds.tmin[mid, j] - r) / a_j, (bounds.tmax[mid, j] - r) / a_j], axis=0)
        u = np.where(other, np.clip(u, ends[0], ends[1]), u)
    return np.where(ok & np.isfinite(u), u, 0.0)
