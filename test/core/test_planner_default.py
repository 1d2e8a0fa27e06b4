"""The planner on the default arm and path: the paper's numbers (§6) on our reconstruction.

Torques are recomputed here with the arm's own inverse dynamics from the 1 kHz samples
(θ, θ̇, θ̈), independently of the planner's interpolated path coefficients.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from toc_ros.core.errors import InputError
from toc_ros.core.model.friction import LinearFriction
from toc_ros.core.planner import equivalent_trapezoid, limit_usage, plan, trapezoid


def sym(model, v):
    return replace(model.config.limits, torque_max=(v, v), torque_min=(-v, -v))


def id_usage(model, traj, limits, friction=None):
    tau = model.arm.inverse_dynamics(traj.theta, traj.theta_dot, traj.theta_ddot)
    if friction is not None:
        tau = tau + friction.torque(traj.theta_dot)
    return limit_usage(traj, limits, torque=tau)


@pytest.fixture(scope="module")
def base(model):
    return plan(model, grid_points=1000)


@pytest.fixture(scope="module")
def reference(model):
    """Converged references: ni on 20,000 intervals (second order), and toppra on 5,000 and
    10,000 intervals, with its Richardson extrapolation 2 T(10,000) - T(5,000) (first order)."""
    tp = {n: plan(model, method="toppra", grid_points=n).motion_time for n in (5000, 10000)}
    return {"ni": plan(model, grid_points=20000).motion_time, "toppra_runs": tp,
            "toppra": 2 * tp[10000] - tp[5000]}


def test_optimal_time_and_tip_speed_match_the_paper(model, base):
    """Paper: 1.17 s at ±10 N m, peak tip speed 1.8 m/s, mean about 1 m/s (the default arm was
    calibrated for the time; the speeds follow)."""
    assert base.motion_time == pytest.approx(1.17, rel=0.05)
    tr = base.trajectory
    assert tr.tip_speed.max() == pytest.approx(1.8, abs=0.2)
    assert model.path.length / base.motion_time == pytest.approx(1.0, abs=0.1)
    # tip speed is ṡ (s is tip arc length): check against the tip positions
    v_fd = np.linalg.norm(np.diff(tr.tip, axis=0), axis=1) / np.diff(tr.t)
    assert np.max(np.abs(v_fd - 0.5 * (tr.tip_speed[1:] + tr.tip_speed[:-1]))) < 5e-3


def test_sqrt3_ratio_between_10_and_30_nm(model, base):
    """No gravity, no friction: τ = a s̈ + b ṡ² is homogeneous, so 3x the limits gives √3x the
    speed: T(10)/T(30) = √3 (paper: 1.17 s and 0.67 s)."""
    t30 = plan(model, limits=sym(model, 30.0), grid_points=1000).motion_time
    assert base.motion_time / t30 == pytest.approx(math.sqrt(3.0), rel=1e-3)


def test_samples_respect_the_limits_by_inverse_dynamics(model, base):
    usage = id_usage(model, base.trajectory, model.config.limits)
    assert usage["max_torque_ratio"] <= 1.001
    assert usage["saturated_fraction"] >= 0.98
    # and between the samples: the torque inside every piece of the motion (at 1/4, 1/2, 3/4 of each)
    assert base.trajectory.meta["interior_max_torque_ratio"] <= 1.001


def test_samples_lie_on_the_path(model, base):
    tr = base.trajectory
    ps = model.path.sample(tr.s)
    assert np.max(np.abs(tr.theta - ps.theta)) < 1e-8
    assert np.max(np.abs(tr.theta_dot - ps.dtheta * tr.s_dot[:, None])) < 1e-6
    assert np.max(np.linalg.norm(tr.tip - ps.tip, axis=1)) < 1e-8
    # θ̇ is the time derivative of θ (central differences, O(Δt²) away from the switches)
    fd = (tr.theta[2:] - tr.theta[:-2]) / (tr.t[2:] - tr.t[:-2])[:, None]
    assert np.median(np.abs(fd - tr.theta_dot[1:-1])) < 1e-4


def test_accuracy_at_500_grid_points(model, reference):
    """ni at N = 500 within 1e-4 of converged references (the scheme is second order).

    toppra's error against ni, e(N) = T_toppra(N) - T_ni, must halve with N (its discretisation
    is first order): an observed order log2(e(N/2)/e(N)) within 0.1 of 1 says the two methods
    converge to the same time, to within a tenth of toppra's error at N = 10,000. (On much finer
    grids toppra's own backoff of 1e-8 in ṡ² per node, which grows with N, takes over.)
    """
    t500 = plan(model, grid_points=500).motion_time
    assert t500 == pytest.approx(reference["ni"], rel=1e-4)
    assert t500 == pytest.approx(reference["toppra"], rel=1e-4)
    err = {n: t - reference["ni"] for n, t in reference["toppra_runs"].items()}
    ratio = err[5000] / err[10000]
    assert ratio > 0.0 and abs(math.log2(ratio) - 1.0) < 0.1


def test_ni_and_toppra_agree_at_2000(model):
    ni = plan(model, grid_points=2000)
    tp = plan(model, method="toppra", grid_points=2000)
    assert ni.motion_time == pytest.approx(tp.motion_time, rel=1e-3)


def test_friction_aware_plan_keeps_the_motor_torque_within_limits(model, base):
    friction = LinearFriction.from_config(model.config.friction)
    res = plan(model, grid_points=1000, friction=friction)
    tr = res.trajectory
    usage = id_usage(model, tr, model.config.limits, friction)
    assert usage["max_torque_ratio"] <= 1.001
    assert usage["saturated_fraction"] >= 0.98
    # the trajectory's torque is u_d + T_f, its meta the rigid part u_d
    assert np.allclose(tr.torque - tr.meta["rigid_torque"], friction.torque(tr.theta_dot))
    assert res.motion_time > base.motion_time * 1.05
    # the rigid plan with friction added would exceed the limits by far
    plain = base.trajectory
    over = id_usage(model, plain, model.config.limits, friction)["max_torque_ratio"]
    assert over > 1.5


def test_toppra_refuses_viscous_friction(model):
    friction = LinearFriction.from_config(model.config.friction)
    with pytest.raises(InputError, match="toppra' cannot plan with viscous friction"):
        plan(model, method="toppra", grid_points=300, friction=friction)  # >= 239: 8 steps on a 3.7 cm piece


def test_grid_too_coarse_for_the_path(model):
    with pytest.raises(InputError, match=r"grid_points: 20 is too coarse .* waypoints 1 and 2"):
        plan(model, grid_points=20)


def test_equivalent_trapezoid_overloads_the_arm(model, base):
    """Paper §6.3: the trapezoid with the optimal time crosses the velocity limit curve twice and
    needs torques several times the limit."""
    tr = equivalent_trapezoid(model, base.motion_time)
    info = tr.meta["trapezoid"]
    assert info["motion_time_s"] == pytest.approx(base.motion_time, rel=1e-12)
    assert info["vlc_crossings"] == 2
    assert info["max_torque_ratio"] > 2.0
    tau = model.arm.inverse_dynamics(tr.theta, tr.theta_dot, tr.theta_ddot)
    assert np.abs(tau).max() == pytest.approx(max(info["peak_abs_torque_nm"]), rel=1e-4)


def test_trapezoid_closed_form(model):
    L, A = model.path.length, 8.0
    tr = trapezoid(model, max_speed=0.5, accel=A)
    assert tr.meta["trapezoid"]["motion_time_s"] == pytest.approx(L / 0.5 + 0.5 / A)
    assert tr.s_dot.max() == pytest.approx(0.5)
    assert tr.s[-1] == L and tr.s_dot[-1] == 0.0
    back = trapezoid(model, motion_time=L / 0.5 + 0.5 / A, accel=A)
    assert back.meta["trapezoid"]["max_tip_speed_m_s"] == pytest.approx(0.5, rel=1e-12)
    tri = trapezoid(model, max_speed=100.0, accel=A)  # never reaches it: a triangle
    assert tri.meta["trapezoid"]["motion_time_s"] == pytest.approx(2 * math.sqrt(L / A))
    with pytest.raises(InputError, match=r"motion_time: 0.5 s is too short for accel=8"):
        trapezoid(model, motion_time=0.5)
    with pytest.raises(InputError, match="exactly one of max_speed"):
        trapezoid(model)


@pytest.mark.parametrize("motion_time", [1.17, 10.0, 100.0, 1000.0])
def test_a_trapezoid_of_a_given_motion_time_lasts_exactly_that_long(model, motion_time):
    """ceil(T / dt) + 1 samples, the last at T and at the path's end; the cruise speed v solves
    T = L / v + v / A to rounding also when v ≪ A T (a long cruise)."""
    traj = trapezoid(model, motion_time=motion_time)
    assert len(traj) == round(motion_time / 1e-3) + 1
    assert traj.duration == pytest.approx(motion_time, rel=1e-12)
    assert traj.s[-1] == model.path.length and traj.s_dot[-1] == 0.0
    v, L, A = traj.s_dot.max(), model.path.length, 8.0
    assert L / v + v / A == pytest.approx(motion_time, rel=1e-12)
