"""Fast scalar dynamics of the five-bar at ONE configuration, in plain Python floats.

`FiveBarArm` is vectorised over sample axes; a single call through numpy costs about
100 µs, which dominates a plant stepped 1000 times per simulated second. This module
computes the same quantities for one configuration with float arithmetic (about 10x faster)
and is tested against the vectorised methods.

The Coriolis/centrifugal torques are quadratic in the joint rates, so at a fixed θ they are
held as three vectors:  h(θ, θ̇) = H11 θ̇1² + H12 θ̇1 θ̇2 + H22 θ̇2².
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .arm import FiveBarArm
from .errors import KinematicsError

_TINY = 1e-12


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
        """Flat 13-tuple (m11, m12, m22, H11, H12, H22, g) for interpolation."""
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

    def _geometry(self, t1: float, t2: float):
        l1, l2, l3, l4 = self.l
        c1, s1, c2, s2 = math.cos(t1), math.sin(t1), math.cos(t2), math.sin(t2)
        e1x, e1y = self.bx1 + l1 * c1, l1 * s1
        e2x, e2y = self.bx2 + l2 * c2, l2 * s2
        dx, dy = e2x - e1x, e2y - e1y
        d2 = dx * dx + dy * dy
        dist = math.sqrt(d2)
        a = (l3 * l3 - l4 * l4 + d2) / (2.0 * max(dist, _TINY))
        h2 = l3 * l3 - a * a
        if h2 <= 0.0 or dist < _TINY:
            raise KinematicsError(f"forward kinematics: distal links cannot meet at theta="
                                  f"[{t1}, {t2}] rad: out of reach")
        hh = self.sigma * math.sqrt(h2)
        edx, edy = dx / dist, dy / dist
        tx, ty = e1x + a * edx - hh * edy, e1y + a * edy + hh * edx
        uf1x, uf1y = (tx - e1x) / l3, (ty - e1y) / l3
        uf2x, uf2y = (tx - e2x) / l4, (ty - e2y) / l4
        # distal rates solve l3 p1 nf1 - l4 p2 nf2 = r with nf = (-uy, ux)
        c1x, c1y = -l3 * uf1y, l3 * uf1x
        c2x, c2y = l4 * uf2y, -l4 * uf2x
        det = c1x * c2y - c1y * c2x
        if abs(det) < _TINY:
            raise KinematicsError("closed chain at a parallel singularity (distal links aligned) at "
                                  f"theta=[{t1}, {t2}] rad")
        return (c1, s1, c2, s2, uf1x, uf1y, uf2x, uf2y, c1x, c1y, c2x, c2y, det)

    def snapshot(self, t1: float, t2: float) -> Snapshot:
        """Mass matrix, quadratic velocity terms and gravity at θ = (t1, t2) rad.

        Raises KinematicsError out of reach or at a parallel singularity.
        """
        l1, l2, l3, l4 = self.l
        lc0, lc1, lc2, lc3 = self.lc
        m0, m1, m2, m3, m4 = self.m
        i2, i3 = self.inertia[2], self.inertia[3]
        (c1, s1, c2, s2, uf1x, uf1y, uf2x, uf2y, c1x, c1y, c2x, c2y, det) = self._geometry(t1, t2)
        n1x, n1y, n2x, n2y = -s1, c1, -s2, c2
        nf1x, nf1y, nf2x, nf2y = -uf1y, uf1x, -uf2y, uf2x

        def rates(rx, ry):
            return (rx * c2y - ry * c2x) / det, (c1x * ry - c1y * rx) / det

        p1a, p2a = rates(-l1 * n1x, -l1 * n1y)  # column for θ̇ = e1
        p1b, p2b = rates(l2 * n2x, l2 * n2y)  # column for θ̇ = e2
        # velocity Jacobian columns of the link COMs (0-3) and the tip (4): (ax, ay, bx, by)
        cols = (
            (lc0 * n1x, lc0 * n1y, 0.0, 0.0),
            (0.0, 0.0, lc1 * n2x, lc1 * n2y),
            (l1 * n1x + lc2 * p1a * nf1x, l1 * n1y + lc2 * p1a * nf1y, lc2 * p1b * nf1x, lc2 * p1b * nf1y),
            (lc3 * p2a * nf2x, lc3 * p2a * nf2y, l2 * n2x + lc3 * p2b * nf2x, l2 * n2y + lc3 * p2b * nf2y),
            (l1 * n1x + l3 * p1a * nf1x, l1 * n1y + l3 * p1a * nf1y, l3 * p1b * nf1x, l3 * p1b * nf1y),
        )
        masses = (m0, m1, m2, m3, m4)
        m11 = self.rotor[0] + self.inertia[0] + i2 * p1a * p1a + i3 * p2a * p2a
        m12 = i2 * p1a * p1b + i3 * p2a * p2b
        m22 = self.rotor[1] + self.inertia[1] + i2 * p1b * p1b + i3 * p2b * p2b
        g1 = g2 = 0.0
        for mp, (ax, ay, bx, by) in zip(masses, cols):
            m11 += mp * (ax * ax + ay * ay)
            m12 += mp * (ax * bx + ay * by)
            m22 += mp * (bx * bx + by * by)
            g1 -= mp * (ax * self.gx + ay * self.gy)
            g2 -= mp * (bx * self.gx + by * self.gy)

        def bias(w1, w2):
            # accelerations at zero joint acceleration for joint rates (w1, w2), projected on J
            q1, q2 = p1a * w1 + p1b * w2, p2a * w1 + p2b * w2
            ww1, ww2, qq1, qq2 = w1 * w1, w2 * w2, q1 * q1, q2 * q2
            e1x, e1y = -l1 * ww1 * c1, -l1 * ww1 * s1
            e2x, e2y = -l2 * ww2 * c2, -l2 * ww2 * s2
            rx = e2x - e1x + l3 * qq1 * uf1x - l4 * qq2 * uf2x
            ry = e2y - e1y + l3 * qq1 * uf1y - l4 * qq2 * uf2y
            d1, d2 = rates(rx, ry)
            accs = (
                (-lc0 * ww1 * c1, -lc0 * ww1 * s1),
                (-lc1 * ww2 * c2, -lc1 * ww2 * s2),
                (e1x + lc2 * (d1 * nf1x - qq1 * uf1x), e1y + lc2 * (d1 * nf1y - qq1 * uf1y)),
                (e2x + lc3 * (d2 * nf2x - qq2 * uf2x), e2y + lc3 * (d2 * nf2y - qq2 * uf2y)),
                (e1x + l3 * (d1 * nf1x - qq1 * uf1x), e1y + l3 * (d1 * nf1y - qq1 * uf1y)),
            )
            h1 = i2 * p1a * d1 + i3 * p2a * d2
            h2 = i2 * p1b * d1 + i3 * p2b * d2
            for mp, (ax, ay, bx, by), (gx, gy) in zip(masses, cols, accs):
                h1 += mp * (ax * gx + ay * gy)
                h2 += mp * (bx * gx + by * gy)
            return h1, h2

        h11 = bias(1.0, 0.0)
        h22 = bias(0.0, 1.0)
        hs = bias(1.0, 1.0)
        h12 = (hs[0] - h11[0] - h22[0], hs[1] - h11[1] - h22[1])
        return Snapshot(m11, m12, m22, h11, h12, h22, (g1, g2))
