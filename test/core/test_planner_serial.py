"""The phase-plane planner for arms of any joint count, with joint velocity limits.

Checked against closed forms (decoupled joints on a line: bang-bang and trapezoid), against the
real UR5 and Panda URDFs by an independent inverse dynamics (pinocchio's rnea on the sampled
q, q̇, q̈), against its own convergence in N and against toppra set up here from its own
constraint classes.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from planner_toys import DiagonalInertia, LinePath, ToyModel

from toc_ros.core.errors import InputError
from toc_ros.core.planner import plan

pin = pytest.importorskip("pinocchio")

from toc_ros.core.model.joint_path import JointPath  # noqa: E402
from toc_ros.core.model.serial_arm import SerialArm  # noqa: E402

UR5_PATH = np.array([[0.0, -1.5, 1.5, -1.5, -1.5, 0.0],
                     [0.8, -1.0, 1.0, -1.2, -1.0, 0.5],
                     [1.5, -1.8, 2.0, -0.8, -1.5, 1.0],
                     [0.5, -1.2, 1.2, -1.6, -0.7, 1.8],
                     [-0.5, -1.6, 1.8, -1.0, -1.2, 0.8]])
PANDA_PATH = np.array([[0.0, -0.5, 0.0, -2.0, 0.0, 1.6, 0.8],
                       [0.6, 0.2, -0.4, -1.6, 0.5, 2.0, 0.2],
                       [-0.4, 0.5, 0.3, -1.0, -0.6, 2.4, 1.2],
                       [0.3, -0.2, 0.6, -2.4, 0.3, 1.2, -0.5],
                       [-0.6, 0.0, -0.2, -1.8, -0.4, 1.8, 0.4]])


def _limits(arm, velocity=True, scale=1.0):
    return SimpleNamespace(torque_max=arm.effort_limit * scale, torque_min=-arm.effort_limit * scale,
                           velocity_max=arm.velocity_limit if velocity else None)


@pytest.fixture(scope="module")
def ur5():
    arm = SerialArm.from_robot("ur5")
    return SimpleNamespace(arm=arm, path=JointPath(UR5_PATH, arm.position_lower, arm.position_upper,
                                                   arm.joint_names))


@pytest.fixture(scope="module")
def panda():
    arm = SerialArm.from_robot("panda")
    return SimpleNamespace(arm=arm, path=JointPath(PANDA_PATH, arm.position_lower, arm.position_upper,
                                                   arm.joint_names))


def _usage(model, traj, limits):
    """Worst torque and speed ratios of the samples, torque by pinocchio's rnea directly."""
    pm, data = model.arm.model, model.arm.model.createData()
    tau = np.array([pin.rnea(pm, data, q, qd, qdd)
                    for q, qd, qdd in zip(traj.theta, traj.theta_dot, traj.theta_ddot)])
    torque = np.max(np.maximum(tau / limits.torque_max, tau / limits.torque_min))
    speed = np.max(np.abs(traj.theta_dot) / limits.velocity_max) if limits.velocity_max is not None else None
    return torque, speed


def test_six_decoupled_joints_move_bang_bang_at_the_tightest_joints_acceleration():
    J = np.array([0.3, 0.7, 0.2, 1.1, 0.5, 0.9])
    d = np.array([1.5, -0.8, 0.4, 1.0, -1.2, 0.6])
    tau = np.array([4.0, 3.0, 1.0, 6.0, 5.0, 2.0])
    model = ToyModel(DiagonalInertia(J), LinePath(np.zeros(6), d, 1.2))
    res = plan(model, SimpleNamespace(torque_max=tau, torque_min=-tau), grid_points=400)
    a = np.min(tau / (J * np.abs(d)))  # s̈ the tightest joint allows
    assert res.motion_time == pytest.approx(2.0 * math.sqrt(1.2 / a), rel=1e-9)


def test_a_binding_velocity_limit_gives_the_trapezoid_and_is_kept_between_the_samples():
    J = np.array([0.3, 0.7, 0.2, 1.1, 0.5, 0.9])
    d = np.array([1.5, -0.8, 0.4, 1.0, -1.2, 0.6])
    tau = np.array([4.0, 3.0, 1.0, 6.0, 5.0, 2.0])
    vmax = np.array([2.0, 3.0, 3.0, 3.0, 3.0, 3.0])
    L = 1.2
    model = ToyModel(DiagonalInertia(J), LinePath(np.zeros(6), d, L))
    res = plan(model, SimpleNamespace(torque_max=tau, torque_min=-tau, velocity_max=vmax), grid_points=400)
    a = np.min(tau / (J * np.abs(d)))
    V = np.min(vmax / np.abs(d))
    assert V * V < a * L  # the cruise exists
    assert res.motion_time == pytest.approx(L / V + V / a, rel=1e-9)
    fine = res.sample(model, 1e-5)
    assert np.max(np.abs(fine.theta_dot) / vmax) <= 1.0 + 1e-9
    assert np.max(np.abs(fine.theta_dot) / vmax) >= 1.0 - 1e-9


def test_an_acceleration_limit_tighter_than_the_torques_sets_the_bang_bang():
    J = np.array([0.3, 0.7, 0.2])
    d = np.array([1.5, -0.8, 0.4])
    tau = np.array([4.0, 3.0, 1.0])
    amax = np.array([30.0, 3.0, 30.0])
    model = ToyModel(DiagonalInertia(J), LinePath(np.zeros(3), d, 1.2))
    limits = SimpleNamespace(torque_max=tau, torque_min=-tau, acceleration_max=amax)
    res = plan(model, limits, grid_points=400)
    a = min(np.min(tau / (J * np.abs(d))), np.min(amax / np.abs(d)))
    assert a == pytest.approx(3.0 / 0.8)  # joint 2's acceleration limit binds
    assert res.motion_time == pytest.approx(2.0 * math.sqrt(1.2 / a), rel=1e-9)
    assert np.max(np.abs(res.sample(model, 1e-5).theta_ddot) / amax) <= 1.0 + 1e-9


@pytest.mark.parametrize("velocity", [False, True], ids=["torque", "torque+velocity"])
def test_the_ur5_keeps_its_urdf_limits_at_every_1khz_sample(ur5, velocity):
    limits = _limits(ur5.arm, velocity)
    res = plan(ur5, limits, grid_points=1000)
    torque, speed = _usage(ur5, res.trajectory, limits)
    assert torque <= 1.001
    assert torque >= 0.999  # time-optimal: some joint at its limit
    if velocity:
        assert 0.999 <= speed <= 1.001
        assert res.motion_time > plan(ur5, _limits(ur5.arm, False), grid_points=1000).motion_time


def test_the_ur5_motion_time_at_1000_intervals_is_within_1e4_of_20000(ur5):
    limits = _limits(ur5.arm)
    coarse = plan(ur5, limits, grid_points=1000).motion_time
    fine = plan(ur5, limits, grid_points=20_000).motion_time
    assert abs(coarse / fine - 1.0) <= 1e-4


def test_a_plan_does_not_depend_on_what_the_grid_cache_holds(ur5):
    """The same path planned on a new grid, again on the cached one, and with other limits in
    between: the trajectories are equal to the last bit (a node and the offline tools must agree)."""
    limits = _limits(ur5.arm)
    arm = ur5.arm
    new = SimpleNamespace(arm=arm, path=JointPath(UR5_PATH, arm.position_lower, arm.position_upper,
                                                  arm.joint_names))
    first = plan(new, limits, grid_points=600).trajectory
    plan(new, _limits(ur5.arm, scale=0.7), grid_points=600)
    again = plan(new, limits, grid_points=600).trajectory
    for key in ("t", "theta", "theta_dot", "theta_ddot", "torque"):
        np.testing.assert_array_equal(getattr(first, key), getattr(again, key), err_msg=key)


def test_the_panda_keeps_torque_and_speed_limits(panda):
    limits = _limits(panda.arm)
    res = plan(panda, limits, grid_points=1000)
    torque, speed = _usage(panda, res.trajectory, limits)
    assert torque <= 1.001 and speed <= 1.001
    assert max(torque, speed) >= 0.999


def test_the_ur5_keeps_joint_acceleration_limits_at_every_sample(ur5):
    limits = _limits(ur5.arm)
    limits.acceleration_max = np.full(6, 5.0)
    res = plan(ur5, limits, grid_points=1000)
    fine = res.sample(ur5, 1e-4)
    assert 0.999 <= np.max(np.abs(fine.theta_ddot) / 5.0) <= 1.001
    torque, speed = _usage(ur5, res.trajectory, limits)
    assert torque <= 1.001 and speed <= 1.001


def _toppra_time(model, limits, n):
    """toppra's motion time on its own spline of the same waypoints and its own constraints."""
    import toppra
    import toppra.algorithm
    import toppra.constraint

    path = toppra.SplineInterpolator(model.path.knots_s, model.path.waypoints, bc_type="natural")
    pm, data = model.arm.model, model.arm.model.createData()

    def inv_dyn(q, qd, qdd):
        return pin.rnea(pm, data, np.asarray(q, float), np.asarray(qd, float), np.asarray(qdd, float))

    cons = [toppra.constraint.JointTorqueConstraint(
                inv_dyn, np.column_stack([limits.torque_min, limits.torque_max]), np.zeros(model.arm.n),
                discretization_scheme=toppra.constraint.DiscretizationType.Collocation),
            toppra.constraint.JointVelocityConstraint(np.column_stack([-limits.velocity_max,
                                                                       limits.velocity_max]))]
    if getattr(limits, "acceleration_max", None) is not None:
        amax = limits.acceleration_max
        cons.append(toppra.constraint.JointAccelerationConstraint(
            np.column_stack([-amax, amax]),
            discretization_scheme=toppra.constraint.DiscretizationType.Collocation))
    grid = np.linspace(0.0, model.path.length, n + 1)
    algo = toppra.algorithm.TOPPRA(cons, path, gridpoints=grid, solver_wrapper="seidel")
    _, sd, _ = algo.compute_parameterization(0.0, 0.0)
    return float(np.sum(2.0 * np.diff(grid) / (sd[1:] + sd[:-1])))


@pytest.mark.slow
def test_the_ur5_motion_time_agrees_with_toppras_own_setup(ur5):
    limits = _limits(ur5.arm)
    ours = plan(ur5, limits, grid_points=2000).motion_time
    theirs = _toppra_time(ur5, limits, 4000)
    assert abs(theirs / ours - 1.0) <= 1e-4
    limits.acceleration_max = np.full(6, 5.0)
    ours = plan(ur5, limits, grid_points=2000).motion_time
    theirs = _toppra_time(ur5, limits, 4000)
    assert abs(theirs / ours - 1.0) <= 1e-4


def test_a_velocity_limit_of_the_wrong_length_or_sign_is_refused(ur5):
    bad = SimpleNamespace(torque_max=ur5.arm.effort_limit, torque_min=-ur5.arm.effort_limit,
                          velocity_max=[1.0] * 5)
    with pytest.raises(InputError, match=r"limits.velocity_max: expected 6 values"):
        plan(ur5, bad, grid_points=1000)
    bad.velocity_max = [1.0, 1.0, -1.0, 1.0, 1.0, 1.0]
    with pytest.raises(InputError, match=r"limits.velocity_max\[2\]: expected a number > 0"):
        plan(ur5, bad, grid_points=1000)


def _mvc_by_bisection(arm, path, s, tmin, tmax):
    """ṡ² on the MVC at s, by bisection on the existence of an s̈ that every joint's torque
    admits (the coefficients from pinocchio's rnea directly)."""
    pm, data = arm.model, arm.model.createData()
    ps = path.sample(np.array([s]))
    q, d1, d2 = ps.theta[0], ps.dtheta[0], ps.ddtheta[0]
    c = pin.rnea(pm, data, q, 0 * q, 0 * q)
    a = pin.rnea(pm, data, q, 0 * q, d1) - c
    b = pin.rnea(pm, data, q, d1, d2) - c

    def feasible(x):
        lo, hi = -np.inf, np.inf
        for i in range(len(a)):
            r0, r1 = tmin[i] - b[i] * x - c[i], tmax[i] - b[i] * x - c[i]
            if abs(a[i]) < 1e-12:
                if r0 > 0 or r1 < 0:
                    return False
                continue
            e0, e1 = sorted((r0 / a[i], r1 / a[i]))
            lo, hi = max(lo, e0), min(hi, e1)
        return lo <= hi

    lo, hi = 0.0, 1.0
    while feasible(hi):
        hi *= 2.0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if feasible(mid) else (lo, mid)
    return lo


@pytest.mark.parametrize("robot", ["ur5", "panda"])
def test_the_singular_switching_points_of_six_and_seven_joints_lie_on_the_mvc(robot, ur5, panda):
    model = {"ur5": ur5, "panda": panda}[robot]
    limits = _limits(model.arm, velocity=False)
    res = plan(model, limits, grid_points=2000)
    points = [p for p in res.phase.switching_points if p.kind == "singular"]
    assert any(p.on_profile for p in points)
    for p in points:
        x = _mvc_by_bisection(model.arm, model.path, p.s, limits.torque_min, limits.torque_max)
        assert p.s_dot**2 == pytest.approx(x, rel=2e-3), p


def test_the_ur5_with_friction_lines_keeps_the_total_motor_torque_within_its_limits(ur5):
    from toc_ros.core.model.friction import LinearFriction

    friction = LinearFriction(np.array([6.0, 6.0, 4.0, 1.0, 1.0, 1.0]),   # N m, offset⁺
                              np.array([10.0, 10.0, 8.0, 1.5, 1.5, 1.5]),  # N m s/rad, slope⁺
                              -np.array([5.0, 6.0, 4.0, 1.2, 1.0, 1.0]),
                              np.array([9.0, 10.0, 8.0, 1.5, 1.5, 1.5]))
    limits = _limits(ur5.arm, velocity=False)
    rigid = plan(ur5, limits, grid_points=1000).motion_time
    res = plan(ur5, limits, grid_points=1000, friction=friction)
    traj = res.trajectory
    pm, data = ur5.arm.model, ur5.arm.model.createData()
    tau = np.array([pin.rnea(pm, data, q, qd, qdd) for q, qd, qdd in
                    zip(traj.theta, traj.theta_dot, traj.theta_ddot)]) + friction.torque(traj.theta_dot)
    assert np.max(np.maximum(tau / limits.torque_max, tau / limits.torque_min)) <= 1.001
    assert res.motion_time > rigid  # friction takes torque from the motion


def test_a_joint_without_a_velocity_or_acceleration_limit_is_inf_and_plans_as_a_huge_one(ur5):
    limits = _limits(ur5.arm)
    limits.velocity_max = np.array([np.inf, 3.15, 3.15, np.inf, 3.2, 3.2])
    limits.acceleration_max = np.array([5.0, np.inf, 5.0, 5.0, np.inf, 5.0])
    huge = _limits(ur5.arm)
    huge.velocity_max = np.where(np.isinf(limits.velocity_max), 1e6, limits.velocity_max)
    huge.acceleration_max = np.where(np.isinf(limits.acceleration_max), 1e6, limits.acceleration_max)
    with np.errstate(all="raise"):
        t_inf = plan(ur5, limits, grid_points=1000).motion_time
    assert t_inf == pytest.approx(plan(ur5, huge, grid_points=1000).motion_time, rel=1e-12)


def test_the_joint_speed_inside_coarse_cells_keeps_its_limit():
    """A 74 rad random UR5 path on 1000 intervals: the speed cap is a chord over cells 0.07 rad
    long, which bulges 0.5 % above the limit between the nodes unless the cells are checked."""
    from toc_ros.core.studies.planners import arm_limits
    from toc_ros.core.studies.robustness import random_path

    arm = SerialArm.from_robot("ur5")
    path, _ = random_path(arm, 0, 0, 0)
    assert path.length > 70.0
    model = SimpleNamespace(arm=arm, path=path)
    limits = arm_limits(arm)
    res = plan(model, limits, grid_points=1000)
    fine = res.sample(model, 1e-4)
    speed = np.max(np.abs(fine.theta_dot) / np.asarray(limits.velocity_max))
    assert 0.999 <= speed <= 1.001


def test_a_refusal_on_a_joint_path_gives_the_path_position_in_rad(ur5):
    from toc_ros.core.errors import PlanningError

    weak = SimpleNamespace(torque_max=np.full(6, 5.0), torque_min=np.full(6, -5.0))  # gravity needs more
    with pytest.raises(PlanningError, match=r"cannot hold the arm still at s=\d+\.\d+ rad: joint 2"):
        plan(ur5, weak, grid_points=1000)
