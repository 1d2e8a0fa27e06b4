"""Planner on small models with exact answers, the singular-point case, and bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from planner_toys import (
    VERTICAL_2R_LIMITS,
    LinePath,
    Serial2R,
    ToyModel,
    decoupled,
    double_integrator,
    limits,
    vertical_2r,
)

from toc_ros.core.errors import InputError, PlanningError
from toc_ros.core.planner import limit_usage, plan


def torque_ratio(model, traj, lim):
    """Worst τ/limit with τ recomputed by the model's inverse dynamics from the samples."""
    tau = model.arm.inverse_dynamics(traj.theta, traj.theta_dot, traj.theta_ddot)
    return limit_usage(traj, lim, torque=tau)


# ---------------------------------------------------------------- exact answers


@pytest.mark.parametrize("n", [10, 100, 1000])
def test_double_integrator_bang_bang_time(n):
    """τ = J θ̈ along θ = s with |τ| <= T: accelerate at a = T/J, decelerate at a: T = 2√(L/a)."""
    model = double_integrator(length=0.8, inertia=0.5)
    res = plan(model, limits=limits(-2.0, 2.0), grid_points=n)
    a = 2.0 / 0.5
    assert res.motion_time == pytest.approx(2.0 * math.sqrt(0.8 / a), rel=1e-12)
    traj = res.trajectory
    assert traj.s_dot.max() == pytest.approx(math.sqrt(a * 0.8), rel=2e-3)  # peak between samples
    usage = torque_ratio(model, traj, limits(-2.0, 2.0))
    assert usage["max_torque_ratio"] <= 1.0 + 1e-9
    # bang-bang: every sample is at a limit but the last, at rest after the end
    assert usage["saturated_fraction"] == pytest.approx(1.0 - 1.0 / len(traj))


def test_asymmetric_limits():
    """Accelerate with T_max/J, decelerate with |T_min|/J: L = v²/2a1 + v²/2a2, T = v/a1 + v/a2."""
    model = double_integrator(length=0.8, inertia=0.5)
    res = plan(model, limits=limits(-1.0, 3.0), grid_points=200)
    a1, a2 = 3.0 / 0.5, 1.0 / 0.5
    v = math.sqrt(2 * 0.8 * a1 * a2 / (a1 + a2))
    assert res.motion_time == pytest.approx(v / a1 + v / a2, rel=1e-12)
    traj = res.trajectory
    assert traj.torque[:5, 0] == pytest.approx(3.0)
    assert traj.torque[-3:-1, 0] == pytest.approx(-1.0)


def test_decoupled_two_joints_tighter_joint_sets_the_time():
    """θ = θ0 + s d, τ_i = J_i d_i s̈: |s̈| <= min_i T_i / (J_i |d_i|) (here joint 2 on the way up,
    joint 1 on the way down with asymmetric limits)."""
    model = decoupled(length=1.2, inertia=(0.3, 0.7), direction=(1.5, -0.8))
    lim = limits((-2.0, -5.0), (4.0, 1.5))
    res = plan(model, limits=lim, grid_points=300)
    J, d = np.array([0.3, 0.7]), np.array([1.5, -0.8])
    # s̈ > 0: joint 1 needs τ1 = J1 d1 s̈ <= 4, joint 2 τ2 = J2 d2 s̈ >= -5 -> s̈ <= 5/0.56
    acc = min(4.0 / (J[0] * d[0]), 5.0 / (J[1] * -d[1]))
    dec = min(2.0 / (J[0] * d[0]), 1.5 / (J[1] * -d[1]))
    v = math.sqrt(2 * 1.2 * acc * dec / (acc + dec))
    assert res.motion_time == pytest.approx(v / acc + v / dec, rel=1e-12)
    usage = torque_ratio(model, res.trajectory, lim)
    assert usage["max_torque_ratio"] <= 1.0 + 1e-9
    assert usage["saturated_fraction"] >= 0.99


def test_output_is_rest_to_rest_on_the_clock():
    model = decoupled()
    res = plan(model, limits=limits((-2.0, -5.0), (4.0, 1.5)), grid_points=100, sample_period=2e-3)
    tr = res.trajectory
    assert np.allclose(np.diff(tr.t), 2e-3, rtol=0, atol=1e-12)
    assert tr.t[-1] >= res.motion_time > tr.t[-2]
    assert tr.s[0] == 0.0 and tr.s[-1] == model.path.length
    assert np.all(tr.theta_dot[[0, -1]] == 0.0)
    assert np.allclose(tr.theta[-1], model.path.sample([model.path.length]).theta[0], atol=1e-12)
    assert np.all(np.diff(tr.s) >= 0)
    for name in ("theta", "theta_dot", "theta_ddot", "torque", "s", "s_dot", "s_ddot"):
        assert np.all(np.isfinite(getattr(tr, name)))


# ---------------------------------------------------------------- a dynamic singularity


def extended_2r(back=0.6):
    """PAPER_NOTES §7's vertical 2R arm and line, started `back` further along -d so that the
    rest-to-rest optimum runs through both zeros of a_i on the MVC."""
    d = np.array([1.0, -2.2])
    return ToyModel(Serial2R(), LinePath(np.array([-1.2, 0.3]) - back * d, d, 1.0 + back))


def test_singular_point_of_the_notes():
    """a_2 = 0 on the MVC near s* = 0.397 with x* = (τ - c)/b near 40.3 (PAPER_NOTES §7)."""
    res = plan(vertical_2r(), limits=VERTICAL_2R_LIMITS, grid_points=1000)
    sing = [p for p in res.phase.switching_points if p.kind == "singular"]
    assert len(sing) == 1 and sing[0].joint == 1
    assert sing[0].s == pytest.approx(0.397, abs=1e-3)
    assert sing[0].s_dot**2 == pytest.approx(40.3, rel=2e-3)
    # the MVC there is x*: the nodes next to s* bracket it
    k = np.searchsorted(res.phase.s, sing[0].s)
    assert res.phase.s_dot_mvc[k - 1] ** 2 == pytest.approx(40.3, rel=1e-2)


@pytest.fixture(scope="module")
def singular_plans():
    model = extended_2r()
    return model, {n: plan(model, limits=VERTICAL_2R_LIMITS, grid_points=n) for n in (500, 8000)}


def test_plan_through_singular_points_respects_limits(singular_plans):
    model, plans = singular_plans
    res = plans[500]
    on = [p for p in res.phase.switching_points if p.kind == "singular" and p.on_profile]
    assert [round(p.s, 2) for p in on] == [0.48, 1.0]  # both zeros of a_i, touched by the optimum
    usage = torque_ratio(model, res.trajectory, VERTICAL_2R_LIMITS)
    assert usage["max_torque_ratio"] <= 1.001
    assert usage["saturated_fraction"] >= 0.98
    # the motion between the samples too (the torque inside every piece, at 1/4, 1/2, 3/4)
    assert res.trajectory.meta["interior_max_torque_ratio"] <= 1.001


def test_plan_through_singular_points_converges(singular_plans):
    _, plans = singular_plans
    assert plans[500].motion_time == pytest.approx(plans[8000].motion_time, rel=1e-4)


def test_plan_through_singular_points_agrees_with_toppra(singular_plans):
    model, plans = singular_plans
    ref = plan(model, limits=VERTICAL_2R_LIMITS, grid_points=2000, method="toppra")
    assert plans[8000].motion_time == pytest.approx(ref.motion_time, rel=1e-3)


# ---------------------------------------------------------------- bad input


@pytest.mark.parametrize("lim, match", [
    (limits((-10.0, -10.0), (np.nan, 10.0)), r"torque_max\[0\]: expected a finite number"),
    (limits((-10.0, -np.inf), (10.0, 10.0)), r"torque_min\[1\]: expected a finite number"),
    (limits((-10.0, -10.0), (0.0, 10.0)), r"torque_max\[0\]: expected a number > 0"),
    (limits((-10.0, -10.0), (10.0, -3.0)), r"torque_max\[1\]: expected a number > 0"),
    (limits((2.0, -10.0), (10.0, 10.0)), r"torque_min\[0\]: expected a number < 0"),
    (limits((-10.0,), (10.0,)), r"torque_max: expected 2 values \(one per joint\), got \[10.0\]"),
])
def test_bad_limits(lim, match):
    with pytest.raises(InputError, match=match):
        plan(decoupled(), limits=lim, grid_points=50)


def test_limits_that_cannot_hold_the_arm_against_gravity():
    """Joint 1 of the vertical arm needs up to 19.6 N m to hold still; ±12 N m cannot."""
    with pytest.raises(PlanningError, match=r"cannot hold the arm still at s=0\.\d+ m: joint 1 needs"):
        plan(vertical_2r(), limits=limits((-12.0, -10.0), (12.0, 10.0)), grid_points=200)


def test_bad_grid_and_options():
    model = decoupled()
    lim = limits((-2.0, -5.0), (4.0, 1.5))
    with pytest.raises(InputError, match=r"grid_points: expected an integer in \[10, "):
        plan(model, limits=lim, grid_points=5)
    with pytest.raises(InputError, match=r"grid_points: expected an integer, got 100.0"):
        plan(model, limits=lim, grid_points=100.0)
    with pytest.raises(InputError, match=r"method: expected one of ni, toppra, got 'rk4'"):
        plan(model, limits=lim, method="rk4")
    with pytest.raises(InputError, match=r"sample_period: expected a number in \(0, 0.1\]"):
        plan(model, limits=lim, sample_period=0.0)


def test_profile_that_cannot_move_is_reported():
    """τ = 0.5 s̈ + 2 N m with τ <= 2 N m: the arm can be held, but never accelerated forward."""
    model = double_integrator()

    class Pushed:
        joint_names = ("j1",)

        def path_coefficients(self, th, fp, fpp):
            fp = np.asarray(fp, float)
            return 0.5 * fp, 0.0 * fp, np.full_like(fp, 2.0)

        def inverse_dynamics(self, q, qd, qdd):
            return 0.5 * np.asarray(qdd) + 2.0

    with pytest.raises(PlanningError, match=r"stalls at s=0\.\d+ m"):
        plan(ToyModel(Pushed(), model.path), limits=limits(-3.0, 2.0), grid_points=100)


def test_path_with_a_joint_space_cusp_is_refused():
    """θ1 = s - s³/2 turns back at s = √(2/3) while θ2 stands still: θ′ = 0, no timing exists."""
    from planner_toys import PolyPath

    from toc_ros.core.errors import PathError

    model = ToyModel(Serial2R(), PolyPath([0.0, 0.0], [[1.0, 0.0], [0.0, 0.0], [-0.5, 0.0]], 1.0))
    with pytest.raises(PathError, match=r"all joints stop at once .* between s=0\.81\d+ and 0\.8\d+ m"):
        plan(model, limits=limits((-30.0, -12.0), (30.0, 12.0)), grid_points=200)


def test_end_knot_rounding_inside_the_path_gives_no_empty_cells():
    # this path's last spline knot lies a few ulps below the path length: kept as an interior
    # edge it would make a zero-length cell, which the integration would divide by
    from toc_ros.core.config import config_from_dict, load_config, to_dict
    from toc_ros.core.model.model import build_model

    data = to_dict(load_config())
    data["path"]["waypoints"] = [[0.5101, 0.2676], [0.5909, 0.4425], [0.4233, 0.4072],
                                 [0.1318, 0.3574], [-0.1217, 0.6861]]
    model = build_model(config_from_dict(data))
    result = plan(model, grid_points=1000)
    assert np.all(np.diff(result.phase.s) > 0.0)
    assert math.isfinite(result.motion_time) and abs(result.trajectory.t[-1] - result.motion_time) < 1e-3


# ---------------------------------------------------------------- dynamic singularities and angle wraps

KNOT_ROUNDING_PATH = [[0.5101, 0.2676], [0.5909, 0.4425], [0.4233, 0.4072], [0.1318, 0.3574],
                      [-0.1217, 0.6861]]


def _five_bar(waypoints):
    """The five-bar with a fixed set of link parameters (pinned here, whatever the default
    config holds) on a path through `waypoints`."""
    from toc_ros.core.config import config_from_dict, load_config, to_dict
    from toc_ros.core.model.model import build_model

    data = to_dict(load_config())
    data["path"]["waypoints"] = waypoints
    arm = data["arm"]
    for link, (mass, inertia) in zip(arm["links"], [(5.4, 0.082), (5.4, 0.082), (3.3, 0.068), (3.3, 0.068)]):
        link["mass"], link["inertia"] = mass, inertia
    arm["rotor_inertia"], arm["payload_mass"], arm["gravity"] = [0.082, 0.082], 1.36, [0.0, 0.0]
    return build_model(config_from_dict(data))


def test_singular_switch_points_on_the_five_bar_respect_the_limits():
    # a sweep that restarts and leaves the MVC at the node beside s* (where the MVC lies above
    # the profile and its control, the other joint's limit, is not the profile's) rings around
    # s*, and a sample above the MVC moved to the midpoint of [β, α] exceeds the limit;
    # the optimum on this path touches the MVC at three dynamic singularities (a_1 = 0 at
    # s = 0.184 and 0.796 m, a_2 = 0 at 0.538 m)
    model = _five_bar(KNOT_ROUNDING_PATH)
    lim = model.config.limits
    res = plan(model, grid_points=1000)
    on = [p for p in res.phase.switching_points if p.kind == "singular" and p.on_profile]
    assert [round(p.s, 3) for p in on] == [0.184, 0.538, 0.796]
    for sample_period in (1e-3, 1e-4):  # the 1 kHz clock and a dense one (not sample luck)
        traj = res.trajectory if sample_period == 1e-3 else plan(
            model, grid_points=1000, sample_period=sample_period).trajectory
        usage = torque_ratio(model, traj, lim)
        assert usage["max_torque_ratio"] <= 1.001
        assert usage["saturated_fraction"] >= 0.98
    # at s = 0.538 and 0.796 m the profile runs through (s*, x*) itself, a node of the refined grid
    for p in on[1:]:
        k = int(np.argmin(np.abs(res.phase.s - p.s)))
        assert res.phase.s[k] == pytest.approx(p.s, abs=1e-9)
        assert res.phase.s_dot[k] == pytest.approx(res.phase.s_dot_mvc[k], rel=1e-9)
    ref = plan(model, grid_points=2000, method="toppra")
    assert res.motion_time == pytest.approx(ref.motion_time, rel=5e-3)


class _WrappedAngles:
    """A path whose sample() wraps θ to [-π, π), as the five-bar's inverse kinematics does."""

    def __init__(self, path):
        self.path, self.length = path, path.length

    def sample(self, s):
        ps = self.path.sample(s)
        return type(ps)(ps.s, np.mod(ps.theta + np.pi, 2 * np.pi) - np.pi, ps.dtheta, ps.ddtheta)


def test_path_whose_angles_wrap_plans_as_the_unwrapped_one():
    # between two nodes either side of the wrap, an interpolant of the wrapped θ would sweep
    # through a whole turn (the trajectory's θ would jump by 2π)
    d = np.array([1.0, -2.2])
    line = LinePath(np.array([3.0, 0.3]), d, 1.0)  # joint 1 crosses π at s = 0.14
    lim = limits((-25.0, -10.0), (25.0, 10.0))
    plain = plan(ToyModel(Serial2R(), line), limits=lim, grid_points=500)
    model = ToyModel(Serial2R(), _WrappedAngles(line))
    res = plan(model, limits=lim, grid_points=500)
    assert res.motion_time == pytest.approx(plain.motion_time, rel=1e-12)
    assert np.max(np.abs(np.diff(res.trajectory.theta, axis=0))) < 0.05  # continuous
    assert torque_ratio(model, res.trajectory, lim)["max_torque_ratio"] <= 1.001


def test_five_bar_path_through_the_angle_wrap_respects_the_limits():
    # both joint angles cross ±π on this path (the inverse kinematics wraps them); samples
    # inside those cells must not be off by 2π, which would put the recomputed torques far
    # beyond the limit
    model = _five_bar([[-0.0201, 0.481], [-0.258, 0.3475], [-0.3469, 0.0896], [-0.4395, -0.167],
                       [-0.3839, -0.4341]])
    res = plan(model, grid_points=1000, sample_period=1e-4)
    assert torque_ratio(model, res.trajectory, model.config.limits)["max_torque_ratio"] <= 1.001
