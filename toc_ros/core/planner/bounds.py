"""Torque limits along the path: the acceleration bounds α, β and the velocity limit curve.

With x = ṡ² and y = ṡ, joint i's torque along the path is

    τ_i = a_i s̈ + b_i x + d_i y + c_i,     τ_min,i <= τ_i <= τ_max,i

where d_i = 0 without friction. With the friction lines of eq. 19-20 and θ̇_i = f′_i ṡ
(ṡ > 0), the Coulomb offset of the direction sign(f′_i) folds into c_i and the slope gives
d_i = slope_i f′_i. The Coulomb term jumps where f′_i changes sign (a discontinuity of the
MVC) and vanishes at rest; the samples of the trajectory are checked with their own
direction (`friction_terms(..., s_dot)`).

The velocity limit curve (MVC) comes in closed form: joint i admits s̈ in [lo_i, hi_i] and the
intersection is empty once lo_i > hi_j for some pair i != j. Multiplied by |a_i| |a_j| (so
that a_i -> 0, a dynamic singularity, needs no division) each condition reads
g_ij(y) = P + Q y + R y² >= 0 and the MVC is the smallest positive root over the pairs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError, PlanningError

_TINY = 1e-300


@dataclass(frozen=True)
class Bounds:
    """Per-point torque-constraint data (arrays (m, n): m points, n joints):
    tmin <= a u + b x + d y + c <= tmax."""

    s: np.ndarray
    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray
    tmin: np.ndarray
    tmax: np.ndarray

    @property
    def viscous(self) -> bool:
        return bool(np.any(self.d))

    def _rows(self):
        """The limit that bounds s̈ from above (tB) and from below (tA), per joint."""
        pos = self.a >= 0.0
        return pos, np.where(pos, self.tmax, self.tmin), np.where(pos, self.tmin, self.tmax)

    def alpha_beta(self, x):
        """Pointwise s̈ bounds α(s, x), β(s, x) (m,) at x = ṡ² (m,) (finite even where a_i = 0)."""
        x = np.maximum(np.asarray(x, float), 0.0)[:, None]
        y = np.sqrt(x)
        pos, tB, tA = self._rows()
        a = np.where(np.abs(self.a) < _TINY, np.where(pos, _TINY, -_TINY), self.a)
        r = self.b * x + self.d * y + self.c
        beta = np.min((tB - r) / a, axis=1)
        alpha = np.max((tA - r) / a, axis=1)
        return alpha, beta

    def mvc(self) -> np.ndarray:
        """x_mvc = ṡ_lim² at each point (inf where no pair of joints limits ṡ)."""
        return self.mvc_and_control()[0]

    def mvc_and_control(self):
        """(x_mvc, u*): the MVC and the one admissible s̈ on it (0 where the MVC is infinite)."""
        m, n = self.a.shape
        pos, tB, tA = self._rows()
        sgn = np.where(pos, 1.0, -1.0)
        absa = np.abs(self.a)
        y_lim = np.full(m, np.inf)
        pair = np.zeros((m, 2), int)
        for i in range(n):
            for j in range(n):
                if i == j:
                    continue
                # lo_i <= hi_j, both sides multiplied by |a_i| |a_j|
                wi = absa[:, i] * sgn[:, j]
                wj = absa[:, j] * sgn[:, i]
                P = wi * (tB[:, j] - self.c[:, j]) - wj * (tA[:, i] - self.c[:, i])
                Q = -wi * self.d[:, j] + wj * self.d[:, i]
                R = -wi * self.b[:, j] + wj * self.b[:, i]
                y = _first_root(P, Q, R)
                better = y < y_lim
                y_lim = np.where(better, y, y_lim)
                pair[better] = (i, j)
        x = y_lim**2
        # on the MVC lo_i = hi_j for the binding pair: take the row with the larger |a|
        finite = np.isfinite(x)
        idx = np.arange(m)
        i, j = pair[:, 0], pair[:, 1]
        xf = np.where(finite, x, 0.0)
        yf = np.sqrt(xf)
        use_j = absa[idx, j] >= absa[idx, i]
        k = np.where(use_j, j, i)
        lim = np.where(use_j, tB[idx, j], tA[idx, i])
        r = self.b[idx, k] * xf + self.d[idx, k] * yf + self.c[idx, k]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = (lim - r) / self.a[idx, k]
        return x, np.where(finite & np.isfinite(u), u, 0.0)


def _first_root(P, Q, R):
    """Smallest y >= 0 where P + Q y + R y² turns negative (inf if never); P >= 0 assumed."""
    with np.errstate(divide="ignore", invalid="ignore"):
        if not np.any(Q):  # no viscous term: y² = P / (-R) where R < 0
            y = np.where(R < 0.0, np.sqrt(P / -R), np.inf)
        else:
            disc = Q * Q - 4.0 * R * P
            # the smallest positive root, 2P / (-Q + √disc): one when R < 0 (concave), the first
            # of two when R > 0, Q < 0 and the parabola dips below zero; linear if R ~ 0
            lin = np.abs(R) <= 1e-14 * (np.abs(Q) + np.abs(P) + 1e-300)
            root = 2.0 * P / (-Q + np.sqrt(np.maximum(disc, 0.0)))
            dips = (R < 0.0) | ((Q < 0.0) & (disc >= 0.0))
            y = np.where(lin, np.where(Q < 0.0, -P / Q, np.inf), np.where(dips, root, np.inf))
    y = np.where(np.isnan(y), np.inf, y)
    return np.where(P < 0.0, 0.0, np.maximum(y, 0.0))


def hold_check(s, c, tmin, tmax):
    """Raise PlanningError where the limits cannot hold the arm at rest (s̈ = 0, ṡ = 0, τ = c)."""
    for bad, side in ((c > tmax, "above"), (c < tmin, "below")):
        if np.any(bad):
            k, i = np.argwhere(bad)[0]
            raise PlanningError(
                f"torque limits cannot hold the arm still at s={s[k]:.4f} m: joint {i + 1} needs "
                f"{c[k, i]:.4g} N m at rest (gravity), {side} its limits [{tmin[i]:.4g}, {tmax[i]:.4g}] N m")


def limit_arrays(limits, n: int):
    """(tmin, tmax) arrays (n,) from a LimitsConfig-like object, validated."""
    try:
        tmin = np.asarray(limits.torque_min, float).reshape(-1)
        tmax = np.asarray(limits.torque_max, float).reshape(-1)
    except (AttributeError, TypeError, ValueError) as exc:
        raise InputError(f"limits: expected torque_min and torque_max per joint ({exc})") from None
    for name, v in (("torque_max", tmax), ("torque_min", tmin)):
        if v.shape != (n,):
            raise InputError(f"limits.{name}: expected {n} values (one per joint), got {v.tolist()}")
        bad = ~np.isfinite(v)
        if np.any(bad):
            i = int(np.argmax(bad))
            raise InputError(f"limits.{name}[{i}]: expected a finite number, got {float(v[i])!r}")
    for i in range(n):
        if not tmax[i] > 0.0:
            raise InputError(f"limits.torque_max[{i}]: expected a number > 0 N m, got {float(tmax[i])!r}")
        if not tmin[i] < 0.0:
            raise InputError(f"limits.torque_min[{i}]: expected a number < 0 N m, got {float(tmin[i])!r}")
    return tmin, tmax


def friction_terms(friction, dtheta, s_dot=None):
    """Coulomb offset and viscous coefficient d (each (m, n)) of the friction lines along the path.

    The direction of joint i is sign(θ̇_i) = sign(f′_i ṡ): sign(f′_i) while moving (ṡ > 0,
    also the limit used at the rest ends of the grid) or, given `s_dot`, the sign at that
    speed, so T_f = 0 at rest exactly as `LinearFriction.torque` has it.
    """
    fp = np.asarray(dtheta, float)
    v = fp if s_dot is None else fp * np.asarray(s_dot, float)[:, None]
    sign = np.sign(v)
    off = np.where(sign > 0, friction.offset_pos, np.where(sign < 0, friction.offset_neg, 0.0))
    slope = np.where(sign < 0, friction.slope_neg, friction.slope_pos)
    return off, slope * fp


def make_bounds(s, a, b, c, tmin, tmax, friction=None, dtheta=None, s_dot=None) -> Bounds:
    """Bounds at points s from the rigid-body coefficients and, optionally, friction."""
    m, n = a.shape
    tmin = np.broadcast_to(tmin, (m, n))
    tmax = np.broadcast_to(tmax, (m, n))
    if friction is None:
        return Bounds(s, a, b, c, np.zeros_like(a), tmin, tmax)
    off, d = friction_terms(friction, dtheta, s_dot)
    return Bounds(s, a, b, c + off, d, tmin, tmax)
