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
from . import mvc as mvc_kernel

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
        with np.errstate(over="ignore"):  # a row with a ~ 0 (a joint at rest) bounds s̈ by ±inf
            beta = np.min((tB - r) / a, axis=1)
            alpha = np.max((tA - r) / a, axis=1)
        return alpha, beta

    def mvc(self) -> np.ndarray:
        """x_mvc = ṡ_lim² at each point (inf where no pair of joints limits ṡ)."""
        return self.mvc_and_control()[0]

    def mvc_and_control(self):
        """(x_mvc, u*): the MVC and the one admissible s̈ on it (0 where the MVC is infinite);
        the closed form of the module docstring, compiled (`mvc.py`)."""
        m, n = self.a.shape
        rows = (np.require(np.broadcast_to(v, (m, n)), float, ["C", "W"])  # one kernel signature
                for v in (self.a, self.b, self.c, self.d, self.tmin, self.tmax))
        return mvc_kernel.mvc_and_control(*rows)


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


def speed_limit(dtheta, velocity_max):
    """The joint velocity limits |θ̇_i| = |f′_i| ṡ <= v_i (velocity_max (n,), or (m, n) per
    point) as a bound on x = ṡ² (m,): min over the joints of (v_i / f′_i)², inf where every
    f′_i = 0."""
    fp = np.abs(np.asarray(dtheta, float))
    with np.errstate(divide="ignore"):
        return np.min((np.asarray(velocity_max, float) / fp) ** 2, axis=1)


def per_joint_limit(limits, name: str, n: int):
    """The optional per-joint limit `name` of `limits` (velocity_max, acceleration_max); see
    `joint_limit`."""
    return joint_limit(getattr(limits, name, None), name, n)


def joint_limit(value, name: str, n: int):
    """A symmetric per-joint limit as an array (n,) of numbers > 0 (inf: no limit on that
    joint), or None for None or all inf; InputError naming limits.<name> otherwise."""
    if value is None:
        return None
    try:
        arr = np.asarray(value, float).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"limits.{name}: expected {n} numbers (one per joint), got {value!r}") from None
    if arr.shape != (n,):
        raise InputError(f"limits.{name}: expected {n} values (one per joint), got {arr.tolist()}")
    bad = ~(arr > 0.0)  # nan too
    if np.any(bad):
        i = int(np.argmax(bad))
        raise InputError(f"limits.{name}[{i}]: expected a number > 0 (inf: none), got {float(arr[i])!r}")
    return None if np.all(np.isinf(arr)) else arr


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
    """Bounds at points s from the rigid-body coefficients (m, r) and, optionally, friction
    (on the first n rows, the joint torques)."""
    m, n = a.shape
    tmin = np.broadcast_to(tmin, (m, n))
    tmax = np.broadcast_to(tmax, (m, n))
    if friction is None:
        return Bounds(s, a, b, c, np.zeros_like(a), tmin, tmax)
    off, d = friction_terms(friction, dtheta, s_dot)
    if n > off.shape[1]:  # rows after the torques (joint accelerations) have no friction
        pad = np.zeros((m, n - off.shape[1]))
        off, d = np.concatenate([off, pad], axis=1), np.concatenate([d, pad], axis=1)
    return Bounds(s, a, b, c + off, d, tmin, tmax)
