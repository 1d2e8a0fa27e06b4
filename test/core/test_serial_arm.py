"""Serial arms from URDFs (Pinocchio): the double pendulum against its textbook dynamics, the UR5's
planner coefficients against a mass matrix and a numerical Lagrangian, energy kept by the forward
dynamics, limits read from the URDF's XML; joint-space paths and their refusals."""

import xml.etree.ElementTree as ET

import numpy as np
import pytest

pytest.importorskip("pinocchio")

from arm2_urdf import ARM2, I1, I2, L1, LC1, LC2, M1, M2  # noqa: E402

from toc_ros.core.errors import ConfigError, PathError  # noqa: E402
from toc_ros.core.model.joint_path import JointPath  # noqa: E402
from toc_ros.core.model.serial_arm import SerialArm, robot_urdf  # noqa: E402

G = 9.81


def textbook(q, qd, qdd):
    """Hanging planar 2R: M, Coriolis and gravity in closed form (angles from the downward vertical)."""
    q1, q2 = q
    c2, s2 = np.cos(q2), np.sin(q2)
    m11 = I1 + I2 + M1 * LC1**2 + M2 * (L1**2 + LC2**2 + 2 * L1 * LC2 * c2)
    m12 = I2 + M2 * (LC2**2 + L1 * LC2 * c2)
    m22 = I2 + M2 * LC2**2
    h = M2 * L1 * LC2 * s2
    cor = np.array([-h * (2 * qd[0] * qd[1] + qd[1] ** 2), h * qd[0] ** 2])
    grav = np.array([M1 * G * LC1 * np.sin(q1) + M2 * G * (L1 * np.sin(q1) + LC2 * np.sin(q1 + q2)),
                     M2 * G * LC2 * np.sin(q1 + q2)])
    return np.array([[m11, m12], [m12, m22]]) @ qdd + cor + grav


@pytest.fixture(scope="module")
def pendulum(tmp_path_factory):
    path = tmp_path_factory.mktemp("urdf") / "pendulum.urdf"
    path.write_text(ARM2)
    return SerialArm.from_urdf(path)


@pytest.fixture(scope="module")
def ur5():
    return SerialArm.from_robot("ur5")


def test_the_double_pendulum_has_its_textbook_dynamics(pendulum):
    rng = np.random.default_rng(3)
    q, qd, qdd = (rng.uniform(-2, 2, (20, 2)) for _ in range(3))
    expected = np.array([textbook(*x) for x in zip(q, qd, qdd)])
    np.testing.assert_allclose(pendulum.inverse_dynamics(q, qd, qdd), expected, rtol=1e-10, atol=1e-10)
    assert pendulum.joint_names == ("shoulder", "elbow")
    np.testing.assert_array_equal(pendulum.effort_limit, [40.0, 20.0])
    np.testing.assert_array_equal(pendulum.velocity_limit, [5.0, 6.0])


def lagrangian_b(arm, q, d1, d2, h=1e-6):
    """M q″ + C(q, q′) q′ from the mass matrix alone: C(q, v) v = Ṁ v − ½ ∇_q (vᵀ M v), with
    Ṁ and the gradient by central differences."""
    m = arm.mass_matrix(q[None])[0]
    mdot = (arm.mass_matrix((q + h * d1)[None])[0] - arm.mass_matrix((q - h * d1)[None])[0]) / (2 * h)
    grad = np.empty(arm.n)
    for i in range(arm.n):
        e = np.zeros(arm.n)
        e[i] = h
        plus, minus = arm.mass_matrix((q + e)[None])[0], arm.mass_matrix((q - e)[None])[0]
        grad[i] = (d1 @ plus @ d1 - d1 @ minus @ d1) / (2 * h)
    return m @ d2 + mdot @ d1 - 0.5 * grad


def test_the_ur5_coefficients_match_its_mass_matrix_and_a_numerical_lagrangian(ur5):
    rng = np.random.default_rng(5)
    q, d1, d2 = rng.uniform(-2, 2, (3, 6, 6))
    a, b, c = ur5.path_coefficients(q, d1, d2)
    m = ur5.mass_matrix(q)
    np.testing.assert_allclose(a, np.einsum("kij,kj->ki", m, d1), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(c, ur5.gravity_torque(q), rtol=1e-9, atol=1e-9)
    for k in range(3):
        # central differences with h = 1e-6 of O(1) terms: error ~ 1e-6 N m
        np.testing.assert_allclose(b[k], lagrangian_b(ur5, q[k], d1[k], d2[k]), rtol=0, atol=1e-5)
    # and c is the gradient of the potential energy
    h = 1e-6
    v = ur5.potential_energy
    grad = [(v((q[0] + h * e)[None]) - v((q[0] - h * e)[None]))[0] / (2 * h) for e in np.eye(6)]
    np.testing.assert_allclose(c[0], grad, atol=1e-5)


def test_the_forward_dynamics_keeps_the_energy_of_the_free_ur5(ur5):
    """No torque, no friction: kinetic + potential energy constant; RK4 at 0.1 ms over 0.2 s
    keeps it to ~1e-8 relative (its error goes as h⁴), asserted at 1e-6."""
    q, qd = np.array([0.3, -1.2, 1.0, -0.5, 0.8, 0.1]), np.array([0.5, -0.3, 0.8, 0.2, -0.6, 1.0])

    def f(x):
        return np.concatenate([x[6:], ur5.forward_dynamics(x[None, :6], x[None, 6:], np.zeros((1, 6)))[0]])

    def energy(x):
        return float(ur5.kinetic_energy(x[None, :6], x[None, 6:])[0] + ur5.potential_energy(x[None, :6])[0])

    x, h = np.concatenate([q, qd]), 1e-4
    e0 = energy(x)
    for _ in range(2000):
        k1 = f(x)
        k2 = f(x + 0.5 * h * k1)
        k3 = f(x + 0.5 * h * k2)
        k4 = f(x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    scale = abs(e0) + float(ur5.kinetic_energy(q[None], qd[None])[0])
    assert abs(energy(x) - e0) < 1e-6 * scale


def test_limits_are_the_urdfs(ur5):
    root = ET.parse(robot_urdf("ur5")).getroot()
    by_name = {j.get("name"): j.find("limit") for j in root.iter("joint") if j.get("type") == "revolute"}
    for i, name in enumerate(ur5.joint_names):
        lim = by_name[name]
        assert ur5.effort_limit[i] == float(lim.get("effort"))
        assert ur5.velocity_limit[i] == float(lim.get("velocity"))
        assert ur5.position_lower[i] == pytest.approx(float(lim.get("lower")))


def test_the_panda_arm_has_seven_joints_with_the_fingers_locked():
    panda = SerialArm.from_robot("panda")
    assert panda.joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    assert panda.n == 7
    with pytest.raises(ConfigError, match="not in the URDF"):
        SerialArm.from_robot("panda", joint_names=("panda_joint1", "wrist"))
    with pytest.raises(ConfigError, match="unknown robot"):
        SerialArm.from_robot("r2d2")
    with pytest.raises(ConfigError, match="no file"):
        SerialArm.from_urdf("/nonexistent.urdf")


# ------------------------------------------------------------------------------ joint paths


def test_the_joint_path_passes_its_waypoints_with_consistent_derivatives():
    wp = np.array([[0.0, 0.0, 0.0], [0.5, -0.3, 0.2], [0.9, 0.1, -0.4], [1.2, 0.6, 0.0]])
    path = JointPath(wp)
    np.testing.assert_allclose(path.joint(path.knots_s), wp, atol=1e-12)
    np.testing.assert_allclose(path.knots_s[1], np.linalg.norm(wp[1] - wp[0]))
    s = np.linspace(0.01, path.length - 0.01, 50)
    h = 1e-5
    ps = path.sample(s)
    np.testing.assert_allclose(ps.dtheta, (path.joint(s + h) - path.joint(s - h)) / (2 * h), atol=1e-8)
    np.testing.assert_allclose(ps.ddtheta, (path.joint(s + h) - 2 * path.joint(s) + path.joint(s - h)) / h**2,
                               atol=1e-4)
    np.testing.assert_allclose(path.sample([0.0, path.length]).ddtheta, 0.0, atol=1e-12)  # natural ends


def test_joint_paths_are_refused_naming_the_waypoint_or_position():
    names = ("a", "b")
    with pytest.raises(PathError, match=r"waypoints\[1\]: b = 3 rad is outside"):
        JointPath([[0, 0], [0.5, 3.0]], lower=[-2, -2], upper=[2, 2], joint_names=names)
    with pytest.raises(PathError, match=r"waypoints\[2\]: coincides"):
        JointPath([[0, 0], [0.5, 0.5], [0.5, 0.5]])
    with pytest.raises(PathError, match="finite"):
        JointPath([[0, 0], [np.nan, 0.5]])
    # within the limits at the waypoints, overshooting between them
    with pytest.raises(PathError, match=r"s = .* \(near waypoint .*overshoots"):
        JointPath([[0, 0], [1.0, 1.95], [2.0, 1.95], [2.2, 0.0]], lower=[-3, -3], upper=[3, 2.0],
                  joint_names=names)
    with pytest.raises(PathError, match="3 joints per waypoint"):
        JointPath([[0, 0, 0], [1, 1, 1]], joint_names=names)
