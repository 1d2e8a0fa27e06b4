"""Planar five-bar arm (UCLA Direct Drive Arm): kinematics and closed-chain dynamics.

Geometry. Motor 1 turns at B1 = (-d/2, 0), motor 2 at B2 = (+d/2, 0); the motor angles
θ = (θ1, θ2) are measured from +x, counter-clockwise. Proximal link i (length l_i) runs from
B_i to elbow E_i; distal link 3 runs from E1 to the tip P at angle φ1, distal link 4 from E2
to P at angle φ2. The tip is where the two chains meet.

Dynamics. With the motor angles as independent coordinates, every body point velocity is
v = J(θ) θ̇ and its acceleration J θ̈ + (J̇ θ̇). Kane's equations then give, exactly,

    τ = M(θ) θ̈ + h(θ, θ̇) + G(θ)
    M = Σ m J_cᵀ J_c + I J_ωᵀ J_ω + diag(I_rotor),
    h = Σ m J_cᵀ (J̇_c θ̇) + I J_ωᵀ (J̇_ω θ̇),   G = -Σ m J_cᵀ g

All functions take arrays with any leading sample shape: θ of shape (..., 2) gives M of
shape (..., 2, 2). Units: m, kg, rad, s, N m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config import ArmConfig
from ..errors import KinematicsError

_TINY = 1e-12


def _u(a):
    return np.stack([np.cos(a), np.sin(a)], axis=-1)


def _n(a):
    return np.stack([-np.sin(a), np.cos(a)], axis=-1)


def _cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


@dataclass(frozen=True)
class ArmState:
    """Positions of the five-bar at one or many configurations (shapes (..., 2) or (...))."""

    elbow1: np.ndarray
    elbow2: np.ndarray
    tip: np.ndarray
    phi1: np.ndarray  # distal link 1 angle, rad
    phi2: np.ndarray  # distal link 2 angle, rad


class FiveBarArm:
    """Stateless model of the planar five-bar with two base-mounted motors.

    Parameters
    ----------
    config : ArmConfig
        Geometry, masses and inertias (validated).

    Examples
    --------
    >>> from toc_ros.core.config import load_config
    >>> arm = FiveBarArm(load_config().arm)
    >>> theta = arm.inverse_kinematics([0.0, 0.5])
    >>> bool(np.allclose(arm.forward_kinematics(theta), [0.0, 0.5]))
    True
    """

    def __init__(self, config: ArmConfig):
        self.config = config
        d = config.base_separation
        self.base1 = np.array([-d / 2.0, 0.0])
        self.base2 = np.array([d / 2.0, 0.0])
        self.l1, self.l2, self.l3, self.l4 = (lk.length for lk in config.links)
        self.lc = np.array([lk.com for lk in config.links])
        self.mass = np.array([lk.mass for lk in config.links])
        self.inertia = np.array([lk.inertia for lk in config.links])
        self.rotor_inertia = np.asarray(config.rotor_inertia, float)
        self.payload = float(config.payload_mass)
        self.g = np.asarray(config.gravity, float)
        self.sigma = 1.0 if config.assembly_mode == "elbow_out" else -1.0
        self.working_mode = np.asarray(config.working_mode, float)
        self.joint_names = tuple(config.joint_names)

    # ---------------------------------------------------------------- kinematics

    def state(self, theta) -> ArmState:
        """Elbows, tip and distal angles for motor angles `theta` (..., 2).

        Raises KinematicsError where the two distal links cannot meet.
        """
        theta = np.asarray(theta, float)
        e1 = self.base1 + self.l1 * _u(theta[..., 0])
        e2 = self.base2 + self.l2 * _u(theta[..., 1])
        dvec = e2 - e1
        dist = np.linalg.norm(dvec, axis=-1)
        a = (self.l3**2 - self.l4**2 + dist**2) / (2.0 * np.maximum(dist, _TINY))
        h2 = self.l3**2 - a**2
        bad = (h2 <= 0.0) | (dist < _TINY)
        if np.any(bad):
            i = int(np.argmax(np.ravel(bad)))
            raise KinematicsError(
                f"forward kinematics: distal links cannot meet at theta="
                f"{theta.reshape(-1, 2)[i].tolist()} rad (elbow distance "
                f"{float(np.ravel(dist)[i]):.4f} m, links {self.l3} and {self.l4} m): out of reach")
        ed = dvec / dist[..., None]
        perp = np.stack([-ed[..., 1], ed[..., 0]], axis=-1)
        tip = e1 + a[..., None] * ed + (self.sigma * np.sqrt(h2))[..., None] * perp
        r1 = tip - e1
        r2 = tip - e2
        return ArmState(e1, e2, tip, np.arctan2(r1[..., 1], r1[..., 0]),
                        np.arctan2(r2[..., 1], r2[..., 0]))

    def forward_kinematics(self, theta) -> np.ndarray:
        """Tip position (..., 2) in m for motor angles (..., 2) in rad."""
        return self.state(theta).tip

    def inverse_kinematics(self, tip) -> np.ndarray:
        """Motor angles (..., 2) for tip positions (..., 2), for the configured working mode.

        Raises KinematicsError naming the first tip position out of reach.
        """
        tip = np.asarray(tip, float)
        out = []
        for base, lp, ld, mode in ((self.base1, self.l1, self.l3, self.working_mode[0]),
                                   (self.base2, self.l2, self.l4, self.working_mode[1])):
            r = tip - base
            dist = np.linalg.norm(r, axis=-1)
            c = (lp**2 + dist**2 - ld**2) / (2.0 * lp * np.maximum(dist, _TINY))
            bad = (np.abs(c) > 1.0) | (dist < _TINY)
            if np.any(bad):
                flat = np.atleast_2d(tip.reshape(-1, 2))[int(np.argmax(np.ravel(bad)))]
                raise KinematicsError(
                    f"inverse kinematics: tip {flat.tolist()} m is out of reach of the chain at "
                    f"base {base.tolist()} (links {lp} m and {ld} m)")
            out.append(np.arctan2(r[..., 1], r[..., 0]) + mode * np.arccos(c))
        theta = np.stack(out, axis=-1)
        st = self.state(theta)
        if not np.allclose(st.tip, tip, atol=1e-7):
            # the IK branch is consistent with the other assembly mode at this tip
            raise KinematicsError("inverse kinematics: the working mode "
                                  f"{self.config.working_mode} does not meet the assembly mode "
                                  f"{self.config.assembly_mode!r} at tip {np.ravel(tip)[:2].tolist()} m")
        return theta

    def singularity_margin(self, theta) -> np.ndarray:
        """Angle (rad, shape (...)) to the nearest singular configuration.

        Serial (workspace-boundary) singularities: proximal and distal link of one chain
        aligned, |sin(φ_i - θ_i)| = 0. Parallel singularity: the distal links aligned,
        |sin(φ2 - φ1)| = 0, where the closed chain gains a degree of freedom.
        """
        st = self.state(theta)
        theta = np.asarray(theta, float)
        s = np.stack([np.abs(np.sin(st.phi1 - theta[..., 0])),
                      np.abs(np.sin(st.phi2 - theta[..., 1])),
                      np.abs(np.sin(st.phi2 - st.phi1))], axis=-1)
        return np.arcsin(np.clip(s.min(axis=-1), 0.0, 1.0))

    def workspace_margin(self, tip) -> np.ndarray:
        """Distance (m) of the tip from the boundary of the reachable workspace (annuli)."""
        tip = np.asarray(tip, float)
        margins = []
        for base, lp, ld in ((self.base1, self.l1, self.l3), (self.base2, self.l2, self.l4)):
            r = np.linalg.norm(tip - base, axis=-1)
            margins += [lp + ld - r, r - abs(lp - ld)]
        return np.min(np.stack(margins, axis=-1), axis=-1)

    def _distal_rates(self, st: ArmState, rhs):
        """Solve l3 x1 n(φ1) - l4 x2 n(φ2) = rhs for (x1, x2)."""
        c1 = self.l3 * _n(st.phi1)
        c2 = -self.l4 * _n(st.phi2)
        det = _cross(c1, c2)
        if np.any(np.abs(det) < _TINY):
            raise KinematicsError("closed chain at a parallel singularity (distal links aligned): "
                                  "joint rates are not defined")
        return _cross(rhs, c2) / det, _cross(c1, rhs) / det

    def _velocities(self, theta, st, qd):
        """Elbow, tip and distal-angle rates for motor rates qd (..., 2)."""
        e1d = self.l1 * qd[..., :1] * _n(theta[..., 0])
        e2d = self.l2 * qd[..., 1:] * _n(theta[..., 1])
        p1, p2 = self._distal_rates(st, e2d - e1d)
        tipd = e1d + self.l3 * p1[..., None] * _n(st.phi1)
        return e1d, e2d, p1, p2, tipd

    def _point_kinematics(self, theta, qd, qdd):
        """COM velocities/accelerations of the four links and the tip.

        Returns (vel, acc, w, wd): vel, acc of shape (..., 5, 2) for links 1-4 and the tip;
        w, wd angular rates and accelerations (..., 4).
        """
        theta = np.asarray(theta, float)
        qd = np.broadcast_to(np.asarray(qd, float), theta.shape)
        qdd = np.broadcast_to(np.asarray(qdd, float), theta.shape)
        st = self.state(theta)
        e1d, e2d, p1, p2, tipd = self._velocities(theta, st, qd)
        u1, u2 = _u(theta[..., 0]), _u(theta[..., 1])
        n1, n2 = _n(theta[..., 0]), _n(theta[..., 1])
        uf1, uf2, nf1, nf2 = _u(st.phi1), _u(st.phi2), _n(st.phi1), _n(st.phi2)
        w1, w2 = qd[..., 0], qd[..., 1]
        a1, a2 = qdd[..., 0], qdd[..., 1]
        e1dd = self.l1 * (a1[..., None] * n1 - (w1**2)[..., None] * u1)
        e2dd = self.l2 * (a2[..., None] * n2 - (w2**2)[..., None] * u2)
        rhs = e2dd - e1dd + self.l3 * (p1**2)[..., None] * uf1 - self.l4 * (p2**2)[..., None] * uf2
        p1d, p2d = self._distal_rates(st, rhs)
        lc = self.lc
        vel = np.stack([
            lc[0] * w1[..., None] * n1,
            lc[1] * w2[..., None] * n2,
            e1d + lc[2] * p1[..., None] * nf1,
            e2d + lc[3] * p2[..., None] * nf2,
            tipd,
        ], axis=-2)
        acc = np.stack([
            lc[0] * (a1[..., None] * n1 - (w1**2)[..., None] * u1),
            lc[1] * (a2[..., None] * n2 - (w2**2)[..., None] * u2),
            e1dd + lc[2] * (p1d[..., None] * nf1 - (p1**2)[..., None] * uf1),
            e2dd + lc[3] * (p2d[..., None] * nf2 - (p2**2)[..., None] * uf2),
            e1dd + self.l3 * (p1d[..., None] * nf1 - (p1**2)[..., None] * uf1),
        ], axis=-2)
        w = np.stack([w1, w2, p1, p2], axis=-1)
        wd = np.stack([a1, a2, p1d, p2d], axis=-1)
        return vel, acc, w, wd

    def _terms(self, theta, qd, qdd):
        """One pass over the kinematics for the dynamics.

        Returns (jc, jw, acc, wd): point Jacobians (..., 5, 2, 2), angular Jacobians
        (..., 4, 2), and the point and angular accelerations (..., 5, 2), (..., 4) of the
        motion (θ, qd, qdd). The Jacobian columns are the velocities for θ̇ = e_k, computed in
        the same vectorised call as the motion itself.
        """
        theta = np.asarray(theta, float)
        lead = theta.shape[:-1]
        qd = np.broadcast_to(np.asarray(qd, float), theta.shape)
        qdd = np.broadcast_to(np.asarray(qdd, float), theta.shape)
        th3 = np.broadcast_to(theta[..., None, :], lead + (3, 2))
        qd3 = np.concatenate([np.broadcast_to(np.eye(2), lead + (2, 2)), qd[..., None, :]], axis=-2)
        qdd3 = np.concatenate([np.zeros(lead + (2, 2)), qdd[..., None, :]], axis=-2)
        vel, acc, w, wd = self._point_kinematics(th3, qd3, qdd3)
        jc = np.moveaxis(vel[..., :2, :, :], -3, -1)  # (..., 5, 2, k)
        jw = np.moveaxis(w[..., :2, :], -2, -1)  # (..., 4, k)
        return jc, jw, acc[..., 2, :, :], wd[..., 2, :]

    def _jacobians(self, theta):
        theta = np.asarray(theta, float)
        jc, jw, _, _ = self._terms(theta, np.zeros_like(theta), np.zeros_like(theta))
        return jc, jw

    def tip_jacobian(self, theta) -> np.ndarray:
        """dP/dθ, shape (..., 2, 2) (rows x, y; columns θ1, θ2)."""
        return self._jacobians(theta)[0][..., 4, :, :]

    def tip_acceleration_bias(self, theta, theta_dot) -> np.ndarray:
        """J̇(θ, θ̇) θ̇: tip acceleration (..., 2) at zero motor acceleration."""
        theta = np.asarray(theta, float)
        _, acc, _, _ = self._point_kinematics(theta, theta_dot, np.zeros_like(theta))
        return acc[..., 4, :]

    def tip_velocity(self, theta, theta_dot) -> np.ndarray:
        """Tip velocity (..., 2) in m/s."""
        theta = np.asarray(theta, float)
        v, _, _, _ = self._point_kinematics(theta, theta_dot, np.zeros_like(theta))
        return v[..., 4, :]

    # ---------------------------------------------------------------- dynamics

    @property
    def _point_masses(self):
        return np.concatenate([self.mass, [self.payload]])

    def _mass_from(self, jc, jw):
        M = np.einsum("p,...pik,...pil->...kl", self._point_masses, jc, jc)
        M += np.einsum("p,...pk,...pl->...kl", self.inertia, jw, jw)
        M[..., 0, 0] += self.rotor_inertia[0]
        M[..., 1, 1] += self.rotor_inertia[1]
        return M

    def _force_from(self, jc, jw, acc, wd, qdd, gravity=True):
        a = acc - self.g if gravity else acc
        tau = np.einsum("p,...pik,...pi->...k", self._point_masses, jc, a)
        tau += np.einsum("p,...pk,...p->...k", self.inertia, jw, wd)
        return tau + self.rotor_inertia * qdd

    def mass_matrix(self, theta) -> np.ndarray:
        """M(θ), shape (..., 2, 2), kg m^2; symmetric positive definite away from singularities."""
        return self._mass_from(*self._jacobians(theta))

    def coriolis(self, theta, theta_dot) -> np.ndarray:
        """Velocity-product torques h(θ, θ̇) (..., 2) in N m; quadratic in θ̇."""
        theta = np.asarray(theta, float)
        zero = np.zeros_like(theta)
        jc, jw, acc, wd = self._terms(theta, theta_dot, zero)
        return self._force_from(jc, jw, acc, wd, zero, gravity=False)

    def gravity(self, theta) -> np.ndarray:
        """Gravity torques G(θ) (..., 2) in N m (zero for a horizontal arm)."""
        theta = np.asarray(theta, float)
        if not np.any(self.g):
            return np.zeros_like(theta)
        jc, _ = self._jacobians(theta)
        return -np.einsum("p,...pik,i->...k", self._point_masses, jc, self.g)

    def inverse_dynamics(self, theta, theta_dot, theta_ddot) -> np.ndarray:
        """Motor torques τ (..., 2) in N m for motion (θ, θ̇, θ̈)."""
        theta = np.asarray(theta, float)
        qdd = np.broadcast_to(np.asarray(theta_ddot, float), theta.shape)
        jc, jw, acc, wd = self._terms(theta, theta_dot, qdd)
        return self._force_from(jc, jw, acc, wd, qdd)

    def path_coefficients(self, theta, dtheta_ds, d2theta_ds2):
        """Coefficients of the torque along a path, τ = a s̈ + b ṡ² + c (each (..., 2)).

        a = M f′, b = M f″ + h(θ, f′) (h is quadratic in θ̇), c = G(θ). One pass.
        """
        theta = np.asarray(theta, float)
        fp = np.asarray(dtheta_ds, float)
        fpp = np.asarray(d2theta_ds2, float)
        jc, jw, acc, wd = self._terms(theta, fp, fpp)
        M = self._mass_from(jc, jw)
        a = np.einsum("...kl,...l->...k", M, fp)
        b = self._force_from(jc, jw, acc, wd, fpp, gravity=False)  # = M f″ + h(θ, f′)
        c = self._force_from(jc, jw, np.zeros_like(acc), np.zeros_like(wd), np.zeros_like(fpp))
        return a, b, c

    def forward_dynamics(self, theta, theta_dot, tau) -> np.ndarray:
        """Motor accelerations θ̈ (..., 2) in rad/s^2 under motor torques τ (..., 2)."""
        theta = np.asarray(theta, float)
        zero = np.zeros_like(theta)
        jc, jw, acc, wd = self._terms(theta, theta_dot, zero)
        rhs = np.asarray(tau, float) - self._force_from(jc, jw, acc, wd, zero)
        return np.linalg.solve(self._mass_from(jc, jw), rhs[..., None])[..., 0]

    def kinetic_energy(self, theta, theta_dot) -> np.ndarray:
        """Kinetic energy (...) in J."""
        M = self.mass_matrix(theta)
        qd = np.asarray(theta_dot, float)
        return 0.5 * np.einsum("...k,...kl,...l->...", qd, M, qd)

    def potential_energy(self, theta) -> np.ndarray:
        """Gravitational potential energy (...) in J (zero for a horizontal arm)."""
        theta = np.asarray(theta, float)
        st = self.state(theta)
        lc = self.lc
        pts = np.stack([self.base1 + lc[0] * _u(theta[..., 0]),
                        self.base2 + lc[1] * _u(theta[..., 1]),
                        st.elbow1 + lc[2] * _u(st.phi1),
                        st.elbow2 + lc[3] * _u(st.phi2),
                        st.tip], axis=-2)
        return -np.einsum("p,...pi,i->...", self._point_masses, pts, self.g)

    def link_points(self, theta) -> np.ndarray:
        """Polyline B1, E1, P, E2, B2 (..., 5, 2) for drawing the arm."""
        st = self.state(theta)
        b1 = np.broadcast_to(self.base1, st.tip.shape)
        b2 = np.broadcast_to(self.base2, st.tip.shape)
        return np.stack([b1, st.elbow1, st.tip, st.elbow2, b2], axis=-2)
