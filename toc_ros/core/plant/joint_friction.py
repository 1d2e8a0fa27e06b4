"""The plant's TRUE joint friction: stiction, Stribeck fall-off, Coulomb and viscous terms.

For a joint moving in direction d = ±1 at velocity v (d v ≥ 0), with per-direction
magnitudes S (break-away), C (Coulomb), σ (viscous) and Stribeck speed v_s:

    T_f = d [C + (S − C) exp(−(v / v_s)²)] + σ v

At rest the joint sticks while the torque it would need to stay at rest lies within
[−S⁻, S⁺], and breaks away in the direction of that torque otherwise (the stick/slip switch
lives in `mechanics.py`). This is not the controller-side model: `friction.LinearFriction`
holds the paper's eq. 19-20 lines, and `JointFriction.from_linear` turns those lines into a
true friction with break-away equal to the line offsets (the `friction` plant level).

`kinetic_friction` and `breakaway_side` are the law as compiled kernels (numba) on one
joint's parameter row (`JointFriction.params`); the integrator's kernels call them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numba import njit

from ..config import JointFrictionConfig
from ..model.friction import LinearFriction

FRICTION_PARAMS = 7  # floats per joint of `JointFriction.params`


@dataclass(frozen=True)
class JointFriction:
    """Per-joint, per-direction parameters; each field is a pair (joint 1, joint 2) of floats.

    Magnitudes: `breakaway_*` and `coulomb_*` in N m, `viscous_*` in N m s/rad,
    `stribeck_velocity` in rad/s.

    Examples
    --------
    >>> f = JointFriction.from_linear(LinearFriction.paper())
    >>> round(f.kinetic(0, 1.0, 1), 3), round(f.kinetic(1, -1.0, -1), 3)
    (3.808, -4.718)
    """

    breakaway_pos: tuple[float, float]
    breakaway_neg: tuple[float, float]
    coulomb_pos: tuple[float, float]
    coulomb_neg: tuple[float, float]
    viscous_pos: tuple[float, float]
    viscous_neg: tuple[float, float]
    stribeck_velocity: tuple[float, float]

    @classmethod
    def from_config(cls, joints: tuple[JointFrictionConfig, ...]) -> JointFriction:
        """From the `plant.friction` config section (the `full` plant's true friction)."""
        def pair(get):
            return tuple(float(get(j)) for j in joints)
        return cls(pair(lambda j: j.positive.breakaway), pair(lambda j: j.negative.breakaway),
                   pair(lambda j: j.positive.coulomb), pair(lambda j: j.negative.coulomb),
                   pair(lambda j: j.positive.viscous), pair(lambda j: j.negative.viscous),
                   pair(lambda j: j.stribeck_velocity))

    @classmethod
    def from_linear(cls, lines: LinearFriction) -> JointFriction:
        """The eq. 19-20 lines as a true friction: kinetic friction exactly the lines,
        break-away equal to the line offsets (so at rest the joint sticks while the torque
        lies between the two offsets, and no Stribeck fall-off)."""
        pos = tuple(float(v) for v in np.abs(lines.offset_pos))
        neg = tuple(float(v) for v in np.abs(lines.offset_neg))
        return cls(pos, neg, pos, neg, tuple(float(v) for v in lines.slope_pos),
                   tuple(float(v) for v in lines.slope_neg), (1.0, 1.0))

    @classmethod
    def zero(cls) -> JointFriction:
        z = (0.0, 0.0)
        return cls(z, z, z, z, z, z, (1.0, 1.0))

    @property
    def is_zero(self) -> bool:
        return not any(any(p) for p in (self.breakaway_pos, self.breakaway_neg, self.coulomb_pos,
                                        self.coulomb_neg, self.viscous_pos, self.viscous_neg))

    def breakaway(self, j: int, d: int) -> float:
        """Break-away magnitude (N m) of joint j in direction d = ±1."""
        return self.breakaway_pos[j] if d > 0 else self.breakaway_neg[j]

    def kinetic(self, j: int, v: float, d: int) -> float:
        """Friction torque (N m, signed) of joint j moving in direction d at velocity v."""
        return kinetic_friction(self.params[j], float(v), int(d))

    @cached_property
    def params(self) -> np.ndarray:
        """Per joint (rows), the parameter row of the kernels: S⁺, S⁻, C⁺, C⁻, σ⁺, σ⁻, v_s."""
        return np.array([(self.breakaway_pos[j], self.breakaway_neg[j], self.coulomb_pos[j],
                          self.coulomb_neg[j], self.viscous_pos[j], self.viscous_neg[j],
                          self.stribeck_velocity[j]) for j in range(2)], dtype=float)

    def torque(self, velocity) -> np.ndarray:
        """Kinetic friction (..., 2) in N m at velocities (..., 2) rad/s; 0 where v = 0."""
        v = np.asarray(velocity, float)
        out = np.zeros(v.shape)
        for j in range(2):
            vj = v[..., j]
            r = vj / self.stribeck_velocity[j]
            for d, s, c, sig in ((1.0, self.breakaway_pos[j], self.coulomb_pos[j], self.viscous_pos[j]),
                                 (-1.0, self.breakaway_neg[j], self.coulomb_neg[j], self.viscous_neg[j])):
                f = d * (c + (s - c) * np.exp(-r * r)) + sig * vj
                out[..., j] = np.where(d * vj > 0.0, f, out[..., j])
        return out


@njit(cache=True)
def kinetic_friction(f, v, d):
    """Friction torque (N m, signed) of a joint with parameter row f (`JointFriction.params`)
    moving in direction d = ±1 at velocity v: d [C + (S − C) exp(−(v/v_s)²)] + σ v."""
    if d > 0:
        s, c, sig = f[0], f[2], f[4]
    else:
        s, c, sig = f[1], f[3], f[5]
    if s != c:
        r = v / f[6]
        c += (s - c) * math.exp(-r * r)
    return d * c + sig * v


@njit(cache=True)
def breakaway_side(f, torque):
    """Direction a joint at rest (parameter row f) breaks away in under the holding torque
    `torque`: +1 beyond S⁺, −1 below −S⁻, 0 while stiction holds it."""
    if torque > f[0]:
        return 1
    if torque < -f[1]:
        return -1
    return 0
