"""Fast scalar dynamics of the five-bar at ONE configuration, in plain floats.

`FiveBarArm` is vectorised over sample axes; a single call through numpy costs about
100 µs, which dominates a plant stepped 1000 times per simulated second. This module
computes the same quantities for one configuration with float arithmetic in `arm_terms`,
a kernel compiled by numba (the plant's integrator calls it from its own kernels), and is
tested against the vectorised methods. `ScalarArm` holds the kernel's parameter array.

The Coriolis/centrifugal torques are quadratic in the joint rates, so at a fixed θ they are
held as three vectors:  h(θ, θ̇) = H11 θ̇1² + H12 θ̇1 θ̇2 + H22 θ̇2².
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..errors import KinematicsError
from ..kernel_cache import install as install_kernel_cache
from .arm import FiveBarArm

install_kernel_cache()  # before the kernels below are defined

_TINY = 1e-12
TERMS = 11  # floats `arm_terms` writes
ARM_PARAMS = 33  # floats of `ScalarArm.params`
OK, OUT_OF_REACH, SINGULAR = 0, 1, 2  # statuses of `arm_terms`


@dataclass(frozen=True)
class Snapshot:
    """Dynamics terms of the five-bar at one configuration θ (all plain floats, SI).

    M = [[m11, m12], [m12, m22]] (kg m²); h(θ̇) = H11 θ̇1² + H12 θ̇1 θ̇2 + H22 θ̇2² (N m);
    g: gravity torques (N m).
    """

    m11: float
    m12: float
    m22: float
    h11: tuple[float, float]
    h12: tuple[float, float]
    h22: tuple[float, float]
    g: tuple[float, float]

    def as_tuple(self) -> tuple[float, ...]:
        """Flat 11-tuple (m11, m12, m22, H11, H12, H22, g), as `ScalarArm.terms` gives it."""
        return (self.m11, self.m12, self.m22, *self.h11, *self.h12, *self.h22, *self.g)


class ScalarArm:
    """Scalar twin of a `FiveBarArm` (same geometry, masses and modes).

    Examples
    --------
    >>> from toc_ros.core.config import load_config
    >>> arm = FiveBarArm(load_config().arm)
    >>> fast = ScalarArm(arm)
    >>> theta = arm.inverse_kinematics([0.0, 0.5])
    >>> s = fast.snapshot(*theta)
    >>> bool(abs(s.m11 - arm.mass_matrix(theta)[0, 0]) < 1e-9)
    True
    """

    def __init__(self, arm: FiveBarArm):
        self.arm = arm
        self.bx1 = float(arm.base1[0])
        self.bx2 = float(arm.base2[0])
        self.l = (float(arm.l1), float(arm.l2), float(arm.l3), float(arm.l4))
        self.lc = tuple(float(v) for v in arm.lc)
        self.m = tuple(float(v) for v in arm.mass) + (float(arm.payload),)
        self.inertia = tuple(float(v) for v in arm.inertia)
        self.rotor = tuple(float(v) for v in arm.rotor_inertia)
        self.gx, self.gy = (float(v) for v in arm.g)
        self.sigma = float(arm.sigma)
        self.has_gravity = self.gx != 0.0 or self.gy != 0.0  # else `terms` gives g = (0.0, 0.0)
        # constant factors of `terms`, each formed exactly as the expressions there form them:
        # rotor + link inertia and m lc² of the proximal links, l3² and l3² - l4²,
        # and the mass-length products of the velocity terms
        _, l2, l3, l4 = self.l
        lc0, lc1, lc2, lc3 = self.lc
        m0, m1, m2, m3, m4 = self.m
        self._proximal = (self.rotor[0] + self.inertia[0], self.rotor[1] + self.inertia[1],
                          m0 * lc0 * lc0, m1 * lc1 * lc1)
        self._distal = (l3 * l3, l3 * l3 - l4 * l4)
        self._products = (l2 * m3, lc2 * m2, l3 * m4, lc3 * m3)
        self._gravity_arms = (m0 * lc0, m1 * lc1)
        # the parameter array of `arm_terms` (indices as read there)
        self.params = np.array((self.bx1, self.bx2, *self.l, *self.lc, *self.m, *self.inertia[2:4],
                                *self._proximal, *self._distal, *self._products, *self._gravity_arms,
                                self.gx, self.gy, self.sigma, float(self.has_gravity)))

    def snapshot(self, t1: float, t2: float) -> Snapshot:
        """Mass matrix, quadratic velocity terms and gravity at θ = (t1, t2) rad.

        Raises KinematicsError out of reach or at a parallel singularity.
        """
        t = self.terms(t1, t2)
        return Snapshot(t[0], t[1], t[2], t[3:5], t[5:7], t[7:9], t[9:11])

    def terms(self, t1: float, t2: float) -> tuple[float, ...]:
        """`snapshot` as a flat 11-tuple (m11, m12, m22, H11, H12, H22, g), the fast form."""
        out = np.empty(TERMS)
        check_terms(arm_terms(self.params, t1, t2, out), t1, t2)
        return tuple(out.tolist())


def check_terms(status: int, t1: float, t2: float) -> None:
    """Raise the KinematicsError an `arm_terms` status other than OK names."""
    if status == OUT_OF_REACH:
        raise KinematicsError(f"forward kinematics: distal links cannot meet at theta="
                              f"[{t1}, {t2}] rad: out of reach")
    if status == SINGULAR:
        raise KinematicsError("closed chain at a parallel singularity (distal links aligned) at "
                              f"theta=[{t1}, {t2}] rad")


@njit(cache=True)
def arm_geometry(p, t1, t2):
    """Elbow and tip geometry at θ = (t1, t2): (status, c1, s1, c2, s2, uf1x, uf1y, uf2x, uf2y,
    c1x, c1y, c2x, c2y, det); status OUT_OF_REACH or SINGULAR where the chain cannot close."""
    bx1, bx2, l1, l2, l3, l4 = p[0], p[1], p[2], p[3], p[4], p[5]
    l3sq, l34, sigma = p[21], p[22], p[31]
    c1, s1, c2, s2 = math.cos(t1), math.sin(t1), math.cos(t2), math.sin(t2)
    e1x, e1y = bx1 + l1 * c1, l1 * s1
    e2x, e2y = bx2 + l2 * c2, l2 * s2
    dx, dy = e2x - e1x, e2y - e1y
    d2 = dx * dx + dy * dy
    dist = math.sqrt(d2)
    a = (l34 + d2) / (2.0 * (dist if dist > _TINY else _TINY))
    h2 = l3sq - a * a
    if h2 <= 0.0 or dist < _TINY:
        return (OUT_OF_REACH,) + (0.0,) * 13
    hh = sigma * math.sqrt(h2)
    edx, edy = dx / dist, dy / dist
    tx, ty = e1x + a * edx - hh * edy, e1y + a * edy + hh * edx
    uf1x, uf1y = (tx - e1x) / l3, (ty - e1y) / l3
    uf2x, uf2y = (tx - e2x) / l4, (ty - e2y) / l4
    # distal rates solve l3 p1 nf1 - l4 p2 nf2 = r with nf = (-uy, ux)
    c1x, c1y = -l3 * uf1y, l3 * uf1x
    c2x, c2y = l4 * uf2y, -l4 * uf2x
    det = c1x * c2y - c1y * c2x
    if abs(det) < _TINY:
        return (SINGULAR,) + (0.0,) * 13
    return (OK, c1, s1, c2, s2, uf1x, uf1y, uf2x, uf2y, c1x, c1y, c2x, c2y, det)


@njit(cache=True)
def arm_gravity(p, a2x, a2y, a3x, a3y, a4x, a4y, b2x, b2y, b3x, b3y, b4x, b4y, n1x, n1y, n2x, n2y):
    """Gravity torques from the Jacobian columns of `arm_terms` (skipped there when g = 0)."""
    m2, m3, m4 = p[12], p[13], p[14]
    m0lc0, m1lc1, gx, gy = p[27], p[28], p[29], p[30]
    g1 = -(m0lc0 * (n1x * gx + n1y * gy) + m2 * (a2x * gx + a2y * gy)
           + m3 * (a3x * gx + a3y * gy) + m4 * (a4x * gx + a4y * gy))
    g2 = -(m1lc1 * (n2x * gx + n2y * gy) + m2 * (b2x * gx + b2y * gy)
           + m3 * (b3x * gx + b3y * gy) + m4 * (b4x * gx + b4y * gy))
    return g1, g2


@njit(cache=True)
def arm_terms(p, t1, t2, out):
    """Mass matrix, quadratic velocity terms and gravity at θ = (t1, t2) rad into `out`
    (11 floats: m11, m12, m22, H11, H12, H22, g), for the parameters `p` of
    `ScalarArm.params`; returns OK, or OUT_OF_REACH / SINGULAR (then `out` is untouched)."""
    l1, l2, l3, l4 = p[2], p[3], p[4], p[5]
    lc2, lc3 = p[8], p[9]
    m2, m3, m4 = p[12], p[13], p[14]
    i2, i3 = p[15], p[16]
    j1, j2, k0, k1 = p[17], p[18], p[19], p[20]
    l2m3, lc2m2, l3m4, lc3m3 = p[23], p[24], p[25], p[26]
    (status, c1, s1, c2, s2, uf1x, uf1y, uf2x, uf2y, c1x, c1y, c2x, c2y, det) = arm_geometry(p, t1, t2)
    if status != OK:
        return status
    n1x, n1y, n2x, n2y = -s1, c1, -s2, c2
    nf1x, nf1y, nf2x, nf2y = -uf1y, uf1x, -uf2y, uf2x

    # distal angular rates for a relative elbow velocity (or acceleration) r = (rx, ry):
    # φ1 = A rx + B ry, φ2 = C rx + D ry
    A, B, C, D = c2y / det, -c2x / det, -c1y / det, c1x / det
    p1a, p2a = -l1 * (A * n1x + B * n1y), -l1 * (C * n1x + D * n1y)  # column for θ̇ = e1
    p1b, p2b = l2 * (A * n2x + B * n2y), l2 * (C * n2x + D * n2y)  # column for θ̇ = e2
    # velocity Jacobian columns (a: θ̇ = e1, b: θ̇ = e2) of link COMs 2, 3 and the tip
    a2x, a2y = l1 * n1x + lc2 * p1a * nf1x, l1 * n1y + lc2 * p1a * nf1y
    b2x, b2y = lc2 * p1b * nf1x, lc2 * p1b * nf1y
    a3x, a3y = lc3 * p2a * nf2x, lc3 * p2a * nf2y
    b3x, b3y = l2 * n2x + lc3 * p2b * nf2x, l2 * n2y + lc3 * p2b * nf2y
    a4x, a4y = l1 * n1x + l3 * p1a * nf1x, l1 * n1y + l3 * p1a * nf1y
    b4x, b4y = l3 * p1b * nf1x, l3 * p1b * nf1y
    # (links 0 and 1 COMs: lc0 n1 and lc1 n2, unit vectors n; j: rotor + link inertia,
    # k: m lc²)
    m11 = (j1 + i2 * p1a * p1a + i3 * p2a * p2a + k0
           + m2 * (a2x * a2x + a2y * a2y) + m3 * (a3x * a3x + a3y * a3y) + m4 * (a4x * a4x + a4y * a4y))
    m12 = (i2 * p1a * p1b + i3 * p2a * p2b + m2 * (a2x * b2x + a2y * b2y)
           + m3 * (a3x * b3x + a3y * b3y) + m4 * (a4x * b4x + a4y * b4y))
    m22 = (j2 + i2 * p1b * p1b + i3 * p2b * p2b + k1
           + m2 * (b2x * b2x + b2y * b2y) + m3 * (b3x * b3x + b3y * b3y) + m4 * (b4x * b4x + b4y * b4y))
    if p[32] != 0.0:
        g1, g2 = arm_gravity(p, a2x, a2y, a3x, a3y, a4x, a4y, b2x, b2y, b3x, b3y, b4x, b4y,
                             n1x, n1y, n2x, n2y)
    else:
        g1, g2 = 0.0, 0.0
    # Velocity terms. At zero joint acceleration the point accelerations are linear in
    # the squares (θ̇1², θ̇2², φ̇1², φ̇2²) and in the distal accelerations (φ̈1, φ̈2), which are
    # themselves linear in the squares; project each on the two Jacobian columns (the
    # proximal COMs contribute nothing: their acceleration is radial, their column normal).
    al1 = -(l1 * (m2 * (a2x * c1 + a2y * s1) + m4 * (a4x * c1 + a4y * s1)))
    al2 = -(l1 * (m2 * (b2x * c1 + b2y * s1) + m4 * (b4x * c1 + b4y * s1)))
    be1 = -(l2m3 * (a3x * c2 + a3y * s2))
    be2 = -(l2m3 * (b3x * c2 + b3y * s2))
    ga1 = -(lc2m2 * (a2x * uf1x + a2y * uf1y) + l3m4 * (a4x * uf1x + a4y * uf1y))
    ga2 = -(lc2m2 * (b2x * uf1x + b2y * uf1y) + l3m4 * (b4x * uf1x + b4y * uf1y))
    de1 = -(lc3m3 * (a3x * uf2x + a3y * uf2y))
    de2 = -(lc3m3 * (b3x * uf2x + b3y * uf2y))
    ep1 = lc2m2 * (a2x * nf1x + a2y * nf1y) + l3m4 * (a4x * nf1x + a4y * nf1y) + i2 * p1a
    ep2 = lc2m2 * (b2x * nf1x + b2y * nf1y) + l3m4 * (b4x * nf1x + b4y * nf1y) + i2 * p1b
    ze1 = lc3m3 * (a3x * nf2x + a3y * nf2y) + i3 * p2a
    ze2 = lc3m3 * (b3x * nf2x + b3y * nf2y) + i3 * p2b
    # distal accelerations (φ̈1, φ̈2) per unit square:
    # r = l1 θ̇1² u1 - l2 θ̇2² u2 + l3 φ̇1² uf1 - l4 φ̇2² uf2
    w1a, w1b = l1 * (A * c1 + B * s1), l1 * (C * c1 + D * s1)
    w2a, w2b = -l2 * (A * c2 + B * s2), -l2 * (C * c2 + D * s2)
    q1a, q1b = l3 * (A * uf1x + B * uf1y), l3 * (C * uf1x + D * uf1y)
    q2a, q2b = -l4 * (A * uf2x + B * uf2y), -l4 * (C * uf2x + D * uf2y)
    # torque per unit square, for joint 1 (k1_*) and joint 2 (k2_*)
    k1w1 = al1 + ep1 * w1a + ze1 * w1b
    k2w1 = al2 + ep2 * w1a + ze2 * w1b
    k1w2 = be1 + ep1 * w2a + ze1 * w2b
    k2w2 = be2 + ep2 * w2a + ze2 * w2b
    k1q1 = ga1 + ep1 * q1a + ze1 * q1b
    k2q1 = ga2 + ep2 * q1a + ze2 * q1b
    k1q2 = de1 + ep1 * q2a + ze1 * q2b
    k2q2 = de2 + ep2 * q2a + ze2 * q2b
    # φ̇1 = p1a θ̇1 + p1b θ̇2, φ̇2 = p2a θ̇1 + p2b θ̇2
    out[0], out[1], out[2] = m11, m12, m22
    out[3] = k1w1 + k1q1 * p1a * p1a + k1q2 * p2a * p2a
    out[4] = k2w1 + k2q1 * p1a * p1a + k2q2 * p2a * p2a
    out[5] = 2.0 * (k1q1 * p1a * p1b + k1q2 * p2a * p2b)
    out[6] = 2.0 * (k2q1 * p1a * p1b + k2q2 * p2a * p2b)
    out[7] = k1w2 + k1q1 * p1b * p1b + k1q2 * p2b * p2b
    out[8] = k2w2 + k2q1 * p1b * p1b + k2q2 * p2b * p2b
    out[9], out[10] = g1, g2
    return OK
