"""The published motion keeps the limits by itself: the torque that the positions imply.

Each plan's positions θ(t) are differentiated by central differences (at the published
1 kHz and on the same motion at 100 kHz) and the torque is computed by an inverse dynamics
of this file's own: the Lagrangian of the five-bar from its link poses alone (COM positions
and link angles from `arm.state`, the kinematics), with the mass matrix from finite
differences of those poses, τ = M θ̈ + Ṁ θ̇ - ½ ∂(θ̇ᵀ M θ̇)/∂θ (+ the friction lines of eq.
19-20 at the differenced velocity). No coefficient of the planner is used. The limit
1.001 is the issue's bound for the continuous motion; the truncation error of the
differences is below 1e-5 of the limit at both clocks on these paths.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from body_poses import body_poses

from toc_ros.core.errors import PathError
from toc_ros.core.model.friction import LinearFriction
from toc_ros.core.model.model import build_model, load_model
from toc_ros.core.planner import plan

TOL = 1.001
RANDOM_PATHS = 20


def sym(model, v):
    return replace(model.config.limits, torque_max=(v, v), torque_min=(-v, -v))


def _poses(arm, theta):
    """COM positions (m, 5, 2) and unwrapped link angles (m, 4) of the five-bar at θ (m, 2)."""
    com, ang = body_poses(arm, theta)
    return com, np.unwrap(ang, axis=0)


def _mass_matrix(arm, theta, e=1e-6):
    """M(θ) (m, 2, 2) = Σ m Jᵀ J + I J_ωᵀ J_ω + rotors and the gravity torque -Σ m Jᵀ g (m, 2),
    Jacobians by central differences of the poses."""
    cols_v, cols_w = [], []
    for k in range(2):
        d = np.zeros(2)
        d[k] = e
        (cp, ap), (cm, am) = _poses(arm, theta + d), _poses(arm, theta - d)
        cols_v.append((cp - cm) / (2 * e))
        cols_w.append((ap - am) / (2 * e))
    Jv = np.stack(cols_v, axis=-1)  # (m, 5, 2, 2)
    Jw = np.stack(cols_w, axis=-1)  # (m, 4, 2)
    mass = np.concatenate([arm.mass, [arm.payload]])
    M = np.einsum("b,mbxi,mbxj->mij", mass, Jv, Jv) + np.einsum("b,mbi,mbj->mij", arm.inertia, Jw, Jw)
    return M + np.diag(arm.rotor_inertia), -np.einsum("b,mbxi,x->mi", mass, Jv, arm.g)


def lagrangian_torque(arm, theta, dt, friction=None):
    """Torque (m-2, 2) at the inner samples of θ (m, 2) sampled every dt (central differences)."""
    qd = (theta[2:] - theta[:-2]) / (2 * dt)
    qdd = (theta[2:] - 2 * theta[1:-1] + theta[:-2]) / dt**2
    M, G = _mass_matrix(arm, theta)
    Mdot = (M[2:] - M[:-2]) / (2 * dt)
    q = theta[1:-1]
    grad = []
    e = 1e-5
    for k in range(2):
        d = np.zeros(2)
        d[k] = e
        dM = (_mass_matrix(arm, q + d)[0] - _mass_matrix(arm, q - d)[0]) / (2 * e)
        grad.append(np.einsum("mi,mij,mj->m", qd, dM, qd))
    tau = np.einsum("mij,mj->mi", M[1:-1], qdd) + np.einsum("mij,mj->mi", Mdot, qd) - 0.5 * np.stack(grad, 1)
    tau = tau + G[1:-1]
    if friction is not None:
        tau = tau + friction.torque(qd)
    return tau


def worst_ratio(model, traj, limits, dt, friction):
    tau = lagrangian_torque(model.arm, traj.theta, dt, friction)
    tmax, tmin = np.asarray(limits.torque_max), np.asarray(limits.torque_min)
    return float(np.max(np.maximum(tau / tmax, tau / tmin)))


def random_models(n, seed=18):
    """The default path with its waypoints moved by up to ±3 cm (paths off the workspace skipped)."""
    base = load_model()
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        wp = np.array(base.config.path.waypoints)
        wp = wp + rng.uniform(-0.03, 0.03, wp.shape)
        cfg = replace(base.config, path=replace(base.config.path, waypoints=tuple(map(tuple, wp))))
        try:
            out.append(build_model(cfg))
        except PathError:
            pass
    return out


@pytest.fixture(scope="module")
def friction(model):
    return LinearFriction.from_config(model.config.friction)


def test_the_mass_matrix_of_this_file_is_the_arms(model):
    """The check's own dynamics against the arm's (a check of the check)."""
    theta = model.path.sample(np.linspace(0.0, model.path.length, 7)).theta
    M, G = _mass_matrix(model.arm, theta)
    assert np.allclose(M, model.arm.mass_matrix(theta), rtol=1e-7, atol=1e-9)
    assert np.allclose(G, model.arm.gravity(theta), atol=1e-7)


@pytest.mark.parametrize("limit, aware", [(10.0, False), (30.0, False), (10.0, True), (30.0, True)])
def test_positions_keep_the_limits_default_path(model, friction, limit, aware):
    lim = sym(model, limit)
    fr = friction if aware else None
    res = plan(model, limits=lim, friction=fr)
    assert worst_ratio(model, res.trajectory, lim, 1e-3, fr) <= TOL
    fine = res.sample(model, 1e-5)
    assert worst_ratio(model, fine, lim, 1e-5, fr) <= TOL
    # the columns are the derivatives of the positions: θ̈ against central differences at
    # 100 kHz, O(Δt²) (the s̈ kinks at the switches make single samples differ)
    qdd = (fine.theta[2:] - 2 * fine.theta[1:-1] + fine.theta[:-2]) / 1e-10
    err = np.abs(qdd - fine.theta_ddot[1:-1]).max(axis=1)
    assert np.quantile(err, 0.99) < 1e-3


# the paths also checked at 100 kHz (the Lagrangian at 100 kHz costs ~2 s each): of the
# seed's, 14 is the worst at 100 kHz (friction, near rest), 10 has a Coulomb jump next to
# two dynamic singularities, 16 bends sharply in joint space between two singular points
# (where the grid's interpolated coefficients drift from the dynamics of the interpolated θ)
FINE = (10, 14, 16)


def test_positions_keep_the_limits_random_paths(friction):
    for i, m in enumerate(random_models(RANDOM_PATHS)):
        limit, fr = (10.0, 30.0)[i % 2], friction if i % 4 >= 2 else None
        lim = sym(m, limit)
        res = plan(m, limits=lim, friction=fr)
        assert worst_ratio(m, res.trajectory, lim, 1e-3, fr) <= TOL, i
        if i in FINE:
            assert worst_ratio(m, res.sample(m, 1e-5), lim, 1e-5, fr) <= TOL, i


def test_piece_time_law_is_the_integral_of_the_speed(model):
    """Each piece's duration against ∫ dσ/ṡ(σ) by Gauss-Legendre on x = x0 + 2uσ + qσ²."""
    mo = plan(model).meta["motion"]
    x, w = np.polynomial.legendre.leggauss(40)
    inner = (mo.x0 > 0) & (mo.x1 > 0)
    ell = mo.ell[inner]
    sig = 0.5 * ell[:, None] * (x + 1.0)
    q = ((mo.u_right - mo.u_left) / mo.ell)[inner]
    speed = np.sqrt(mo.x0[inner, None] + 2 * mo.u_left[inner, None] * sig + q[:, None] * sig**2)
    ref = 0.5 * ell * np.sum(w / speed, axis=1)
    assert np.allclose(np.diff(mo.t0)[inner], ref, rtol=1e-12)
