"""Motion checks of a trajectory against the arm (core.model.motion_check), with the bounds
taken from the default config: joint ranges, the five-bar's assembly, the motors' rated speed,
the spacing of consecutive points, the count of points; and the preshaper's refusal of a plan
too large to preshape (a non-finite reference), without numpy warnings."""

import dataclasses
import math
import warnings

import numpy as np
import pytest

from toc_ros.core.config import load_config
from toc_ros.core.errors import InputError
from toc_ros.core.model.model import build_model
from toc_ros.core.model.motion_check import (
    SPACING_MARGIN,
    MotionLimits,
    check_motion,
    check_point_count,
)
from toc_ros.core.planner import plan
from toc_ros.core.sim.runner import make_preshaper
from toc_ros.core.trajectory import Trajectory

T = 1e-3
WHERE = "reference_trajectory"


@pytest.fixture(scope="module")
def config():
    return load_config()


@pytest.fixture(scope="module")
def limits(config):
    return MotionLimits.from_config(config)


@pytest.fixture(scope="module")
def planned(model):
    return plan(model).trajectory


def at_rest(theta, n=20):
    """t, positions, velocities of n points holding `theta`, every T."""
    return np.arange(n) * T, np.repeat(np.asarray(theta, float)[None], n, axis=0), np.zeros((n, 2))


@pytest.mark.parametrize("torque", [10.0, 30.0])
@pytest.mark.parametrize("mode", ["pd", "preshape", "preshape-friction"])
def test_the_default_motion_and_its_references_pass(config, mode, torque):
    """±10 N m (the paper's) and ±30 N m (the motors' peak torque, the fastest motion)."""
    cfg = dataclasses.replace(config, limits=dataclasses.replace(
        config.limits, torque_max=(torque, torque), torque_min=(-torque, -torque)))
    model = build_model(cfg)
    traj = plan(model).trajectory
    check_motion(cfg, traj.t, traj.theta, traj.theta_dot, "planned_trajectory")
    ref = make_preshaper(model, mode).shape(traj, cfg.runner.settle_time)
    check_motion(cfg, ref.t, ref.y, ref.theta_dot_d, WHERE)


def test_the_issue_case_is_refused_at_the_first_bad_point(config, planned):
    """First five points valid, the later positions 1e308."""
    pos = planned.theta.copy()
    pos[5:] = 1e308
    lo, hi = config.arm.joint_min[0], config.arm.joint_max[0]
    with pytest.raises(InputError, match=rf"^{WHERE}: points\[5\]\.positions\[0\]: 1e\+308 rad is outside "
                       rf"joint 1's range \[{lo:g}, {hi:g}\] rad \(arm\.joint_min, arm\.joint_max\)$"):
        check_motion(config, planned.t, pos, planned.theta_dot, WHERE)


@pytest.mark.parametrize("joint", [0, 1])
@pytest.mark.parametrize("side", ["min", "max"])
def test_a_position_just_outside_a_joint_range_is_refused(config, limits, joint, side):
    start = limits.arm.inverse_kinematics(config.path.waypoints[0])
    t, pos, vel = at_rest(start)
    bound = getattr(config.arm, f"joint_{side}")[joint]
    # the bound itself is accepted (a range whose end is the held angle), a hair beyond is not
    edge = dataclasses.replace(limits, **{f"joint_{side}": np.where(np.arange(2) == joint, start[joint],
                                                                   getattr(limits, f"joint_{side}"))})
    check_motion(edge, t, pos, vel, WHERE)
    eps = 1e-9 * (1 if side == "max" else -1)
    pos[7, joint] = bound + eps
    with pytest.raises(InputError,
                       match=rf"points\[7\]\.positions\[{joint}\]: .* outside joint {joint + 1}'s"):
        check_motion(config, t, pos, vel, WHERE)
    pos[7, joint] = math.nan  # NaN is no number in range either
    with pytest.raises(InputError, match=rf"points\[7\]\.positions\[{joint}\]: nan rad is outside"):
        check_motion(config, t, pos, vel, WHERE)


def test_the_field_named_is_the_senders_column(config):
    """A message with the joints in the other order: the check sees configured order, the
    refusal names the message's column."""
    t, pos, vel = at_rest(MotionLimits.from_config(config).arm.inverse_kinematics(config.path.waypoints[0]))
    pos[3, 1] = 1e308  # joint 2, which the sender wrote first
    with pytest.raises(InputError, match=r"points\[3\]\.positions\[0\]: 1e\+308 rad is outside joint 2's"):
        check_motion(config, t, pos, vel, WHERE, columns=[1, 0])


def test_angles_where_the_five_bar_cannot_be_assembled_are_refused(config):
    """Default arm: base separation d, proximal links l1 = l2, distal l3 = l4. The elbows
    coincide at (0, sqrt(l1² − (d/2)²)), where the distal links cannot close the chain (no
    triangle, the tip is undetermined)."""
    arm = config.arm
    d, l1 = arm.base_separation, arm.links[0].length
    assert arm.links[1].length == l1
    th1 = math.atan2(math.sqrt(l1**2 - (d / 2) ** 2), d / 2)
    theta = [th1, math.pi - th1]
    assert all(lo <= x <= hi for lo, x, hi in zip(arm.joint_min, theta, arm.joint_max))
    lim = MotionLimits.from_config(config)
    start = lim.arm.inverse_kinematics(config.path.waypoints[0])
    t, pos, vel = at_rest(start, 40)
    pos[13:] = theta  # a jump, but spacing is not what is checked here
    lim = dataclasses.replace(lim, peak_speed=np.array([1e6, 1e6]))
    with pytest.raises(InputError, match=r"points\[13\]\.positions: \[.*\] rad is outside the assembled "
                       r"workspace \(forward kinematics: distal links cannot meet"):
        check_motion(lim, t, pos, vel, WHERE)


def test_elbows_farther_apart_than_the_distal_links_reach_are_refused(config):
    """An arm with shorter distal links (0.3 m each): at θ = (π, 0) the elbows are
    d + l1 + l2 = 1.0 m apart, beyond l3 + l4 = 0.6 m; at the path's middle they are not."""
    links = list(config.arm.links)
    links[2:] = [dataclasses.replace(lk, length=0.3, com=0.1) for lk in links[2:]]
    cfg = dataclasses.replace(config, arm=dataclasses.replace(config.arm, links=tuple(links)))
    lim = dataclasses.replace(MotionLimits.from_config(cfg), peak_speed=np.array([1e6, 1e6]))
    ok = [math.pi / 2 + 0.3, math.pi / 2 - 0.3]  # elbows 0.2 + 2 · 0.4 sin(0.3) = 0.436 m apart
    t, pos, vel = at_rest(ok, 10)
    check_motion(lim, t, pos, vel, WHERE)
    pos[6] = [math.pi, 0.0]
    with pytest.raises(InputError, match=r"points\[6\]\.positions: \[3\.14159.*, 0\.0\] rad is outside the "
                       r"assembled workspace"):
        check_motion(lim, t, pos, vel, WHERE)


@pytest.mark.parametrize("joint", [0, 1])
def test_a_velocity_beyond_the_rated_speed_is_refused(config, limits, joint):
    t, pos, vel = at_rest(limits.arm.inverse_kinematics(config.path.waypoints[0]))
    rated = config.motor.peak_speed[joint]
    vel[4, joint] = -rated  # the rating itself is allowed
    check_motion(config, t, pos, vel, WHERE)
    vel[4, joint] = -rated * (1 + 1e-9)
    with pytest.raises(InputError, match=rf"points\[4\]\.velocities\[{joint}\]: -15\.0796 rad/s is beyond "
                       rf"joint {joint + 1}'s rated speed {rated:g} rad/s \(motor\.peak_speed\)"):
        check_motion(config, t, pos, vel, WHERE)


@pytest.mark.parametrize("joint", [0, 1])
def test_consecutive_points_farther_apart_than_the_rated_speed_allows_are_refused(config, limits, joint):
    """A ramp of joint `joint` at just under and just over rated speed × (1 + margin); the
    velocities stay zero so that only the spacing is checked."""
    start = limits.arm.inverse_kinematics(config.path.waypoints[0])
    most = config.motor.peak_speed[joint] * (1 + SPACING_MARGIN)
    for speed, ok in ((most * (1 - 1e-6), True), (most * (1 + 1e-6), False)):
        t, pos, vel = at_rest(start, 30)
        pos[10:, joint] += speed * (t[10:] - t[9])
        if ok:
            check_motion(config, t, pos, vel, WHERE)
        else:
            with pytest.raises(InputError, match=rf"points\[10\]\.positions\[{joint}\]: a step of .* rad "
                               rf"from points\[9\] in 0\.001 s; joint {joint + 1} can move at most "):
                check_motion(config, t, pos, vel, WHERE)


def test_a_plan_with_a_lost_stretch_of_points_is_refused(config, planned):
    """The plan with 50 points around its speed peak taken out and the times kept in step: the
    arm would have to jump 50 periods' motion in one."""
    k = int(np.argmax(np.abs(planned.theta_dot).max(axis=1)))
    keep = np.r_[0:k, k + 50:len(planned)]
    with pytest.raises(InputError, match=rf"points\[{k}\]\.positions\[.\]: a step of"):
        check_motion(config, planned.t[: len(keep)], planned.theta[keep], planned.theta_dot[keep], WHERE)


def test_the_count_of_points_is_bounded(config, limits):
    most = config.trajectory.max_points
    assert most == round(10 * 60 / config.controller.period)  # 10 minutes at 1 kHz
    check_point_count(most, config, WHERE)
    with pytest.raises(InputError, match=rf"^{WHERE}: points: {most + 1} points, more than the {most} "
                       r"allowed \(trajectory\.max_points\)$"):
        check_point_count(most + 1, config, WHERE)
    # and check_motion applies it too
    small = dataclasses.replace(limits, max_points=10)
    t, pos, vel = at_rest(limits.arm.inverse_kinematics(config.path.waypoints[0]), 10)
    check_motion(small, t, pos, vel, WHERE)
    t, pos, vel = at_rest(pos[0], 11)
    with pytest.raises(InputError, match=r"points: 11 points, more than the 10 allowed"):
        check_motion(small, t, pos, vel, WHERE)


@pytest.mark.parametrize("mode", ["preshape", "preshape-friction"])
def test_the_preshaper_refuses_a_plan_too_large_to_preshape_without_warnings(model, planned, mode):
    """Positions 1e308 from point 5 on: the velocity the driver would estimate overflows; the
    preshaper names the first non-finite value of the reference and numpy stays quiet."""
    theta = planned.theta.copy()
    theta[5:] = 1e308
    bad = Trajectory(planned.t, theta, planned.theta_dot, planned.theta_ddot, planned.torque,
                     joint_names=planned.joint_names)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InputError, match=r"^preshaper: reference positions y at sample 5, joint 1: "
                           r"non-finite value inf"):
            make_preshaper(model, mode).shape(bad, model.config.runner.settle_time)


def test_starts_at_tells_a_plan_from_the_path_start_to_rounding():
    from toc_ros.core.model.motion_check import starts_at

    p = np.array([2.9, 1.4])
    assert starts_at(p + 1e-12, p) and not starts_at(p + [0.0, 1e-6], p)
    assert not starts_at([2.9], p)  # another joint count
