"""Torque limits along the path: the acceleration bounds α, β and the velocity limit curve.

With x = ṡ² and y = ṡ, joint i's torque along the path is

    τ_i = a_i s̈ + b_i x + d_i y + c_i,     τ_min,i <= τ_i <= τ_max,i

where d_i = 0 without friction. With the friction lines of eq. 19-20 and θ̇_i = f′_i ṡ
(ṡ > 0), the Coulomb offset of the direction sign(f′_i) folds into c_i and the slope gives
d_i = slope_i f′_i. Where the Coulomb term is not one value - at rest (T_f(0) = 0) and next
to a sign change of f′_i - the upper limit is checked with the largest and the lower limit
with the smallest candidate (`c_hi`, `c_lo`), so a cell either side of the jump is safe.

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
    """Per-node torque-constraint data (arrays (m, n): m points, n joints).

    Upper rows: a u + b x + d y + c_hi <= tmax; lower rows: a u + b x + d y + c_lo >= tmin.
    """

    s: np.ndarray
    a: np.ndarray
    b: np.ndarray
    c_hi: np.ndarray
    c_lo: np.ndarray
    d: np.ndarray
    tmin: np.ndarray
    tmax: np.ndarray

    @property
    def viscous(self) -> bool:
        return bool(np.any(self.d))

    def _rows(self):
        """(limit, c) of the row that bounds s̈ from above (B) and from below (A), per joint."""
        pos = self.a >= 0.0
        tB = np.where(pos, self.tmax, self.tmin)
        cB = np.where(pos, self.c_hi, self.c_lo)
        tA = np.where(pos, self.tmin, self.tmax)
        cA = np.where(pos, self.c_lo, self.c_hi)
        return pos, tB, cB, tA, cA

    def alpha_beta(self, x):
        """Pointwise s̈ bounds α(s, x), β(s, x) (m,) at x = ṡ² (m,) (finite even where a_i = 0)."""
        x = np.maximum(np.asarray(x, float), 0.0)[:, None]
        y = np.sqrt(x)
        pos, tB, cB, tA, cA = self._rows()
        a = np.where(np.abs(self.a) < _TINY, np.where(pos, _TINY, -_TINY), self.a)
        r = self.b * x + self.d * y
        beta = np.min((tB - cB - r) / a, axis=1)
        alpha = np.max((tA - cA - r) / a, axis=1)
        return alpha, beta

    def mvc(self) -> np.ndarray:
        """x_mvc = ṡ_lim² at each point (inf where no pair of joints limits ṡ)."""
        m, n = self.a.shape
        pos, tB, cB, tA, cA = self._rows()
        sgn = np.where(pos, 1.0, -1.0)
        absa = np.abs(self.a)
        y_lim = np.full(m, np.inf)
        for i in range(n):
            for j in range(n):
                if i == j:
                    continue
                # lo_i <= hi_j, both sides multiplied by |a_i| |a_j|
                wi = absa[:, i] * sgn[:, j]
                wj = absa[:, j] * sgn[:, i]
                P = wi * (tB[:, j] - cB[:, j]) - wj * (tA[:, i] - cA[:, i])
                Q = -wi * self.d[:, j] + wj * self.d[:, i]
                R = -wi * self.b[:, j] + wj * self.b[:, i]
                y_lim = np.minimum(y_lim, _first_root(P, Q, R))
        return y_lim**2

def _first_root(P, Q, R):
    """Smallest y >= 0 where P + Q y + R y² turns negative (inf if never); P >= 0 assumed."""
    y = np.full(P.shape, np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        disc = Q * Q - 4.0 * R * P
        sq = np.sqrt(np.maximum(disc, 0.0))
        # stable smallest positive root: 2P / (-Q + sq) when it is the relevant one
        lin = np.abs(R) <= 1e-14 * (np.abs(Q) + np.abs(P) + 1e-300)
        yl = np.where(Q < 0.0, -P / Q, np.inf)
        conc = (R < 0.0) & ~lin  # concave: one positive root
        yc = 2.0 * P / (-Q + sq)
        conv = (R > 0.0) & ~lin & (Q < 0.0) & (disc >= 0.0)  # convex, dips below zero
        yv = 2.0 * P / (-Q + sq)
        y = np.where(lin, yl, y)
        y = np.where(conc, yc, y)
        y = np.where(conv, yv, y)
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
    for name, v in (("torque_min", tmin), ("torque_max", tmax)):
        if v.shape != (n,):
            raise InputError(f"limits.{name}: expected {n} values (one per joint), got {v.tolist()}")
        bad = ~np.isfinite(v)
        if np.any(bad):
            i = int(np.argmax(bad))
            raise InputError(f"limits.{name}[{i}]: expected a finite number, got {v[i]!r}")
    for i in range(n):
        if not tmax[i] > 0.0:
            raise InputError(f"limits.torque_max[{i}]: expected a number > 0 N m, got {tmax[i]!r}")
        if not tmin[i] < 0.0:
            raise InputError(f"limits.torque_min[{i}]: expected a number < 0 N m, got {tmin[i]!r}")
    return tmin, tmax


def friction_terms(friction, dtheta, zero_at_ends: bool = True):
    """Coulomb candidates (c_hi, c_lo offsets) and viscous d per node for ṡ >= 0.

    dtheta: f′ at the nodes (m, n). Returns (coul_hi, coul_lo, d), each (m, n).
    """
    fp = np.asarray(dtheta, float)
    sign = np.sign(fp)
    off = np.where(sign > 0, friction.offset_pos, np.where(sign < 0, friction.offset_neg, 0.0))
    slope = np.where(sign > 0, friction.slope_pos, friction.slope_neg)
    d = slope * fp
    hi, lo = off.copy(), off.copy()
    # next to a sign change of f′_i both offsets (and 0, at θ̇_i = 0) are possible in the cell
    change = np.diff(sign, axis=0) != 0
    for sl_a, sl_b in ((slice(None, -1), slice(1, None)), (slice(1, None), slice(None, -1))):
        hi[sl_a] = np.where(change, np.maximum(hi[sl_a], np.maximum(off[sl_b], 0.0)), hi[sl_a])
        lo[sl_a] = np.where(change, np.minimum(lo[sl_a], np.minimum(off[sl_b], 0.0)), lo[sl_a])
    if zero_at_ends:  # at rest T_f = 0
        for k in (0, -1):
            hi[k] = np.maximum(hi[k], 0.0)
            lo[k] = np.minimum(lo[k], 0.0)
    return hi, lo, d


def make_bounds(s, a, b, c, tmin, tmax, friction=None, dtheta=None, zero_at_ends=True) -> Bounds:
    """Bounds at points s from the rigid-body coefficients and, optionally, friction."""
    m, n = a.shape
    tmin = np.broadcast_to(tmin, (m, n))
    tmax = np.broadcast_to(tmax, (m, n))
    if friction is None:
        z = np.zeros_like(a)
        return Bounds(s, a, b, c, c, z, tmin, tmax)
    hi, lo, d = friction_terms(friction, dtheta, zero_at_ends)
    return Bounds(s, a, b, c + hi, c + lo, d, tmin, tmax)
