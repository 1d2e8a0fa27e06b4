"""Five-bar kinematics and dynamics, each checked against an independent computation."""

import numpy as np
import pytest
from body_poses import body_poses
from scipy.integrate import solve_ivp

from toc_ros.core.config import config_from_dict, load_config, to_dict
from toc_ros.core.errors import KinematicsError
from toc_ros.core.model.arm import FiveBarArm


def workspace_tips(arm, n=15, min_margin=0.15):
    """Tip positions on a grid over the reachable workspace, away from singularities."""
    xs = np.linspace(-0.8, 0.8, n)
    ys = np.linspace(0.05, 0.9, n)
    pts = np.array([[x, y] for x in xs for y in ys])
    keep = []
    for p in pts:
        if arm.workspace_margin(p) <= 0.02:
            continue
        try:
            th = arm.inverse_kinematics(p)
            if arm.singularity_margin(th) > min_margin:
                keep.append(p)
        except KinematicsError:
            pass
    return np.array(keep)


@pytest.fixture(scope="module")
def tips(arm):
    t = workspace_tips(arm)
    assert len(t) > 60  # the grid must cover a real workspace
    return t


def test_ik_fk_round_trip(arm, tips):
    theta = arm.inverse_kinematics(tips)
    assert np.max(np.abs(arm.forward_kinematics(theta) - tips)) < 1e-12
    theta2 = arm.inverse_kinematics(arm.forward_kinematics(theta))
    assert np.max(np.abs(theta2 - theta)) < 1e-9


def test_link_lengths_hold(arm, tips):
    st = arm.state(arm.inverse_kinematics(tips))
    assert np.allclose(np.linalg.norm(st.tip - st.elbow1, axis=-1), arm.l3, atol=1e-12)
    assert np.allclose(np.linalg.norm(st.tip - st.elbow2, axis=-1), arm.l4, atol=1e-12)


def test_out_of_reach_is_named(arm):
    with pytest.raises(KinematicsError, match=r"tip \[0.0, 2.0\] m is out of reach"):
        arm.inverse_kinematics([0.0, 2.0])
    # both elbows at the same point: the distal links' circles are concentric
    d, l1 = arm.config.base_separation, arm.l1
    y = np.sqrt(l1**2 - (d / 2) ** 2)
    with pytest.raises(KinematicsError, match="distal links cannot meet"):
        arm.forward_kinematics([np.arctan2(y, d / 2), np.arctan2(y, -d / 2)])


def test_tip_jacobian_matches_finite_differences(arm, tips):
    theta = arm.inverse_kinematics(tips)
    h = 1e-6
    J = arm.tip_jacobian(theta)
    for k in range(2):
        e = np.zeros(2)
        e[k] = h
        fd = (arm.forward_kinematics(theta + e) - arm.forward_kinematics(theta - e)) / (2 * h)
        assert np.max(np.abs(J[..., :, k] - fd)) < 1e-8


def test_tip_acceleration_bias_matches_finite_differences(arm, tips):
    # along θ(t) = θ0 + θ̇ t the tip acceleration is exactly J̇ θ̇
    theta = arm.inverse_kinematics(tips)
    qd = np.array([0.7, -1.3])
    h = 1e-4
    fd = (arm.forward_kinematics(theta + qd * h) - 2 * arm.forward_kinematics(theta)
          + arm.forward_kinematics(theta - qd * h)) / h**2
    assert np.max(np.abs(arm.tip_acceleration_bias(theta, qd) - fd)) < 1e-5


def test_mass_matrix_symmetric_positive_definite(arm, tips):
    M = arm.mass_matrix(arm.inverse_kinematics(tips))
    assert np.max(np.abs(M - np.swapaxes(M, -1, -2))) < 1e-12
    assert np.min(np.linalg.eigvalsh(M)) > 0.0


# ---- an independent Lagrangian: kinetic energy from link velocities by finite differences


_D1 = (np.array([1.0, -8.0, 8.0, -1.0]), np.array([-2, -1, 1, 2]), 12.0)  # 4th-order stencil


def _ddt(f, h):
    w, k, den = _D1
    return sum(wi * f(ki * h) for wi, ki in zip(w, k)) / (den * h)


def kinetic_energy_fd(arm, theta, qd):
    """Σ ½ m |v|² + ½ I ω² + rotors, velocities by differencing poses along θ + qd t."""
    vel = _ddt(lambda t: body_poses(arm, theta + qd * t)[0], 1e-3)
    omega = _ddt(lambda t: np.unwrap(body_poses(arm, theta + qd * t)[1]), 1e-3)
    m = np.concatenate([arm.mass, [arm.payload]])
    return (0.5 * np.sum(m * np.sum(vel**2, axis=-1)) + 0.5 * np.sum(arm.inertia * omega**2)
            + 0.5 * np.sum(arm.rotor_inertia * qd**2))


def lagrange_torque(arm, theta, qd, qdd):
    """τ = d/dt ∂T/∂θ̇ − ∂T/∂θ by finite differences of the kinetic energy."""
    def dT_dqd(th, v):
        return np.array([_ddt(lambda e, k=k: kinetic_energy_fd(arm, th, v + e * np.eye(2)[k]), 1e-2)
                         for k in range(2)])

    def dT_dq(th, v):
        return np.array([_ddt(lambda e, k=k: kinetic_energy_fd(arm, th + e * np.eye(2)[k], v), 1e-3)
                         for k in range(2)])

    traj = lambda t: (theta + qd * t + 0.5 * qdd * t**2, qd + qdd * t)  # noqa: E731
    return _ddt(lambda t: dT_dqd(*traj(t)), 1e-3) - dT_dq(theta, qd)


@pytest.mark.parametrize("tip, qd, qdd", [
    ([0.0, 0.55], [1.2, -0.8], [3.0, 5.0]),
    ([-0.4, 0.45], [-2.0, 0.5], [-4.0, 1.0]),
    ([0.35, 0.6], [0.3, 2.2], [0.0, -6.0]),
])
def test_inverse_dynamics_matches_lagrangian(arm, tip, qd, qdd):
    theta = arm.inverse_kinematics(tip)
    qd, qdd = np.array(qd), np.array(qdd)
    tau = arm.inverse_dynamics(theta, qd, qdd)
    ref = lagrange_torque(arm, theta, qd, qdd)
    assert np.max(np.abs(tau - ref)) < 1e-6 * (1.0 + np.max(np.abs(ref)))


def test_gravity_is_gradient_of_potential():
    data = to_dict(load_config())
    data["arm"]["gravity"] = [0.0, -9.81]  # the arm stood up in a vertical plane
    arm = FiveBarArm(config_from_dict(data).arm)
    theta = arm.inverse_kinematics([0.1, 0.5])
    h = 1e-6
    grad = [(arm.potential_energy(theta + h * e) - arm.potential_energy(theta - h * e)) / (2 * h)
            for e in np.eye(2)]
    assert np.allclose(arm.gravity(theta), grad, atol=1e-7)
    # and inverse dynamics at rest is exactly the gravity torque
    assert np.allclose(arm.inverse_dynamics(theta, np.zeros(2), np.zeros(2)), arm.gravity(theta))


def test_forward_inverse_round_trip(arm, tips):
    theta = arm.inverse_kinematics(tips)
    rng = np.random.default_rng(1)
    qd = rng.normal(0, 2, theta.shape)
    tau = rng.normal(0, 10, theta.shape)
    qdd = arm.forward_dynamics(theta, qd, tau)
    assert np.max(np.abs(arm.inverse_dynamics(theta, qd, qdd) - tau)) < 1e-10


def test_path_coefficients_reproduce_inverse_dynamics(model):
    s = np.linspace(0, model.path.length, 50)
    smp = model.path.sample(s)
    a, b, c = model.arm.path_coefficients(smp.theta, smp.dtheta, smp.ddtheta)
    sd, sdd = 1.3, -2.1
    tau = model.arm.inverse_dynamics(smp.theta, smp.dtheta * sd, smp.dtheta * sdd + smp.ddtheta * sd**2)
    assert np.max(np.abs(a * sdd + b * sd**2 + c - tau)) < 1e-10


def _simulate(arm, theta0, qd0, torque, t_end):
    def rhs(t, y):
        return np.concatenate([y[2:], arm.forward_dynamics(y[:2], y[2:], torque(t, y))])

    return solve_ivp(rhs, (0, t_end), np.concatenate([theta0, qd0]), method="DOP853",
                     rtol=1e-12, atol=1e-12, dense_output=True)


def test_torque_free_motion_conserves_energy(arm):
    theta0 = arm.inverse_kinematics([0.0, 0.55])
    sol = _simulate(arm, theta0, np.array([0.4, -0.25]), lambda t, y: np.zeros(2), 2.0)
    assert sol.success
    E = [arm.kinetic_energy(y[:2], y[2:]) for y in sol.y.T]
    assert abs(E[-1] - E[0]) / E[0] < 1e-6
    assert max(abs(e - E[0]) for e in E) / E[0] < 1e-6


def test_powered_motion_energy_balance(arm):
    # work done by the motors, ∫ τ·θ̇ dt, equals the change in kinetic energy
    theta0 = arm.inverse_kinematics([-0.1, 0.5])
    torque = lambda t, y: np.array([3.0 * np.sin(5 * t), -2.0 * np.cos(3 * t)])  # noqa: E731

    def rhs(t, y):
        tau = torque(t, y[:4])
        return np.concatenate([y[2:4], arm.forward_dynamics(y[:2], y[2:4], tau), [tau @ y[2:4]]])

    sol = solve_ivp(rhs, (0, 1.0), np.concatenate([theta0, [0.1, 0.0], [0.0]]), method="DOP853",
                    rtol=1e-12, atol=1e-12)
    y0, y1 = sol.y[:, 0], sol.y[:, -1]
    dE = arm.kinetic_energy(y1[:2], y1[2:4]) - arm.kinetic_energy(y0[:2], y0[2:4])
    assert abs(y1[4] - dE) < 1e-8 * max(1.0, abs(dE))
    # the test moved the arm for real: the balance above, good to 1e-8 J, then holds to 1e-6 of dE
    assert abs(dE) > 0.01
