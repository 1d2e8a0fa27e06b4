"""Small model objects for the planner tests: anything with `arm.path_coefficients`,
`arm.inverse_dynamics`, `path.sample(s)` and `path.length` can be planned.

- `LinearJoints`: θ = θ0 + s d with constant inertias (decoupled double integrators);
  with one joint and d = 1 this is the textbook double integrator, T = 2√(L/a).
- `Serial2R`: a two-link serial arm in a vertical plane (gravity along -y), on a straight
  joint-space line; PAPER_NOTES §7's test case for a dynamic singularity.
- `PolyPath`: a smooth random joint-space path θ(s) = θ0 + Σ c_k s^k for property tests.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Limits:
    torque_min: tuple
    torque_max: tuple


def limits(lo, hi) -> Limits:
    return Limits(tuple(np.atleast_1d(lo).tolist()), tuple(np.atleast_1d(hi).tolist()))


@dataclass(frozen=True)
class Sample:
    s: np.ndarray
    theta: np.ndarray
    dtheta: np.ndarray
    ddtheta: np.ndarray


class LinePath:
    """θ(s) = θ0 + s d for s in [0, length]."""

    def __init__(self, theta0, direction, length):
        self.theta0 = np.asarray(theta0, float)
        self.d = np.asarray(direction, float)
        self.length = float(length)

    def sample(self, s):
        s = np.atleast_1d(np.asarray(s, float))
        th = self.theta0 + s[:, None] * self.d
        return Sample(s, th, np.broadcast_to(self.d, th.shape).copy(), np.zeros_like(th))


class PolyPath:
    """θ(s) = θ0 + Σ_k coef[k] s^(k+1), coef of shape (K, n)."""

    def __init__(self, theta0, coef, length):
        self.theta0 = np.asarray(theta0, float)
        self.coef = np.asarray(coef, float)
        self.length = float(length)

    def sample(self, s):
        s = np.atleast_1d(np.asarray(s, float))[:, None]
        th, d1, d2 = np.broadcast_to(self.theta0, (len(s), len(self.theta0))).copy(), 0.0, 0.0
        for k, c in enumerate(self.coef, start=1):
            th = th + c * s**k
            d1 = d1 + k * c * s ** (k - 1)
            d2 = d2 + (k * (k - 1) * c * s ** (k - 2) if k >= 2 else 0.0)
        d1 = np.broadcast_to(d1, th.shape).copy()
        d2 = np.broadcast_to(d2, th.shape).copy()
        return Sample(s[:, 0], th, d1, d2)


class DiagonalInertia:
    """τ_i = J_i θ̈_i (no coupling, no gravity)."""

    def __init__(self, inertia):
        self.J = np.asarray(inertia, float)
        self.joint_names = tuple(f"j{i + 1}" for i in range(len(self.J)))

    def inverse_dynamics(self, theta, theta_dot, theta_ddot):
        return self.J * np.asarray(theta_ddot, float)

    def path_coefficients(self, theta, fp, fpp):
        fp, fpp = np.asarray(fp, float), np.asarray(fpp, float)
        return self.J * fp, self.J * fpp, np.zeros_like(fp)


class Serial2R:
    """Two-link serial arm in the vertical plane; q measured from the horizontal, gravity -y."""

    def __init__(self, m=(1.0, 1.0), l=(1.0, 1.0), lc=(0.5, 0.5), inertia=(0.1, 0.1), g=9.81):
        self.m1, self.m2 = m
        self.l1, self.l2 = l
        self.lc1, self.lc2 = lc
        self.I1, self.I2 = inertia
        self.g = g
        self.joint_names = ("shoulder", "elbow")

    def mass_matrix(self, q):
        q = np.asarray(q, float)
        c2 = np.cos(q[..., 1])
        m11 = self.I1 + self.I2 + self.m1 * self.lc1**2 + self.m2 * (
            self.l1**2 + self.lc2**2 + 2 * self.l1 * self.lc2 * c2)
        m12 = self.I2 + self.m2 * (self.lc2**2 + self.l1 * self.lc2 * c2)
        m22 = np.full_like(c2, self.I2 + self.m2 * self.lc2**2)
        return np.stack([np.stack([m11, m12], -1), np.stack([m12, m22], -1)], -2)

    def velocity_terms(self, q, qd):
        q, qd = np.asarray(q, float), np.asarray(qd, float)
        k = self.m2 * self.l1 * self.lc2 * np.sin(q[..., 1])
        w1, w2 = qd[..., 0], qd[..., 1]
        return np.stack([-k * (2 * w1 * w2 + w2**2), k * w1**2], -1)

    def gravity(self, q):
        q = np.asarray(q, float)
        c1, c12 = np.cos(q[..., 0]), np.cos(q[..., 0] + q[..., 1])
        g1 = (self.m1 * self.lc1 + self.m2 * self.l1) * self.g * c1 + self.m2 * self.lc2 * self.g * c12
        return np.stack([g1, self.m2 * self.lc2 * self.g * c12], -1)

    def inverse_dynamics(self, q, qd, qdd):
        M = self.mass_matrix(q)
        qdd = np.broadcast_to(np.asarray(qdd, float), np.shape(q))
        return np.einsum("...ij,...j->...i", M, qdd) + self.velocity_terms(q, qd) + self.gravity(q)

    def path_coefficients(self, q, fp, fpp):
        M = self.mass_matrix(q)
        a = np.einsum("...ij,...j->...i", M, fp)
        b = np.einsum("...ij,...j->...i", M, fpp) + self.velocity_terms(q, fp)
        return a, b, self.gravity(q)


@dataclass(frozen=True)
class ToyModel:
    arm: object
    path: object


def double_integrator(length=0.8, inertia=0.5) -> ToyModel:
    return ToyModel(DiagonalInertia([inertia]), LinePath([0.0], [1.0], length))


def decoupled(length=1.2, inertia=(0.3, 0.7), direction=(1.5, -0.8)) -> ToyModel:
    return ToyModel(DiagonalInertia(inertia), LinePath([0.1, -0.2], direction, length))


def vertical_2r() -> ToyModel:
    """PAPER_NOTES §7: q = (-1.2, 0.3) + s (1, -2.2), s in [0, 1]; limits ±(25, 10) N m."""
    return ToyModel(Serial2R(), LinePath([-1.2, 0.3], [1.0, -2.2], 1.0))


VERTICAL_2R_LIMITS = limits((-25.0, -10.0), (25.0, 10.0))
