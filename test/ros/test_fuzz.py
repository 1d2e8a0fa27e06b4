"""Malformed trajectories and commands published at a running graph (the arm at rest).

The plant, the controller, the preshaper and the evaluator run in lock-step with the arm at
the path start and no planner, so nothing moves unless a message is accepted. Each
malformed planned_trajectory, reference_trajectory and joint_commands message must be
refused with a log line naming its field; no node may go down, the arm may not move more
than the controller's start tolerance, and no log may hold a traceback. Afterwards the graph
still runs a valid motion.
"""

import copy

import numpy as np
import pytest
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from toc_ros.core.control.preshaper import extend_at_rest
from toc_ros.core.control.supervisor import ControllerSettings
from toc_ros.core.planner import plan
from toc_ros.core.sim.runner import make_preshaper
from toc_ros.nodes import convert, topics

NAMES = ["joint1", "joint2"]
NODES = ("plant", "controller", "preshaper", "evaluator")


@pytest.fixture(scope="module")
def messages(model):
    traj = plan(model).trajectory
    settle = model.config.runner.settle_time
    ref = make_preshaper(model, "preshape-friction").shape(traj, settle)
    return (convert.trajectory_to_msg(traj),
            convert.reference_to_msg(ref, extend_at_rest(traj, settle).theta_ddot, NAMES))


def edited(msg, edit):
    m = copy.deepcopy(msg)
    edit(m)
    return m


def point(k, field, value):
    return lambda m: setattr(m.points[k], field, value)


def from_point(k, field, value):
    def edit(m):
        for p in m.points[k:]:
            setattr(p, field, value)
    return edit


def shift(k, dq):
    """Move points k.. by dq (rad) on joint 1: a jump between points k-1 and k."""
    def edit(m):
        for p in m.points[k:]:
            p.positions = [p.positions[0] + dq, p.positions[1]]
    return edit


def set_time(k, sec):
    return lambda m: setattr(m.points[k], "time_from_start", convert.duration(sec))


def trajectory_cases(model):
    """(name, edit, text the refusal must contain), applied to a valid plan or reference."""
    cfg = model.config
    nan, inf = float("nan"), float("inf")
    beyond = cfg.arm.joint_max[0] + 0.1
    fast = 1.5 * cfg.motor.peak_speed[0]
    jump = 3.0 * cfg.motor.peak_speed[0] * cfg.controller.period  # 3x what the rated speed allows
    common = [
        ("unknown joint", lambda m: setattr(m, "joint_names", ["joint1", "elbow"]), "joint_names"),
        ("one joint", lambda m: setattr(m, "joint_names", ["joint1"]), "joint_names"),
        ("joint twice", lambda m: setattr(m, "joint_names", ["joint1", "joint1"]), "joint_names"),
        ("no points", lambda m: setattr(m, "points", []), "points"),
        ("one point", lambda m: setattr(m, "points", m.points[:1]), "points"),
        ("short positions", point(3, "positions", [1.0]), "points[3].positions"),
        ("long velocities", point(7, "velocities", [0.0, 0.0, 0.0]), "points[7].velocities"),
        ("no accelerations", point(2, "accelerations", []), "points[2].accelerations"),
        ("short effort", point(10, "effort", [0.0]), "points[10].effort"),
        ("nan position", point(4, "positions", [nan, 0.0]), "points[4].positions"),
        ("inf velocity", point(6, "velocities", [0.0, inf]), "points[6].velocities"),
        ("-inf effort", point(8, "effort", [-inf, 0.0]), "points[8].effort"),
        ("nan acceleration", point(9, "accelerations", [0.0, nan]), "points[9].accelerations"),
        ("time goes back", set_time(9, 0.002), "points[9].time_from_start"),
        ("1e308 from point 5", from_point(5, "positions", [1e308, 1e308]), "points[5].positions"),
        ("beyond the joint range", point(20, "positions", [beyond, 1.0]), "points[20].positions"),
        ("beyond the rated speed", point(30, "velocities", [fast, 0.0]), "points[30].velocities"),
        ("a jump", shift(40, jump), "points[40].positions"),
    ]
    reference_only = [
        ("uneven samples", set_time(12, 0.0115), "points[12].time_from_start"),
        ("late start", lambda m: [setattr(p, "time_from_start", convert.duration(0.5 + 1e-3 * k))
                                  for k, p in enumerate(m.points)], "points[0].time_from_start"),
        ("away from the arm", shift(0, 0.05), "first point"),
    ]
    return common, reference_only


def command(stamp_ns, names=NAMES, position=(), velocity=(0.0, 0.0), effort=()):
    msg = JointState()
    msg.header.stamp = convert.stamp(stamp_ns)
    msg.name = list(names)
    msg.position, msg.velocity, msg.effort = list(position), list(velocity), list(effort)
    return msg


def command_cases(ns):
    """(name, message, text the plant's refusal must contain) for the step stamped `ns`."""
    nan, inf = float("nan"), float("inf")
    return [
        ("nan velocity", command(ns, velocity=(nan, 0.0)), "velocity: non-finite"),
        ("inf velocity", command(ns, velocity=(0.0, inf)), "velocity: non-finite"),
        ("inf effort in velocity mode", command(ns, effort=(inf, 0.0)), "effort: non-finite"),
        ("nan position", command(ns, position=(nan, nan)), "position: non-finite"),
        ("-inf velocity", command(ns, velocity=(-inf, -inf)), "velocity: non-finite"),
        ("unknown joint", command(ns, names=["joint1", "elbow"]), "joint_commands"),
        ("one joint", command(ns, names=["joint1"], velocity=(0.0,)), "joint_commands"),
        ("short velocity", command(ns, velocity=(0.0,)), "velocity"),
        ("no velocity", command(ns, velocity=()), "velocity"),
        ("stale stamp", command(ns - 1_000_000), "stale"),
        ("future stamp", command(ns + 5_000_000), "stale"),
    ]


def rejections(graph, key):
    text = graph.log(key)
    return [line for line in text.splitlines() if "rejected" in line or "refused" in line or "stale" in line]


def wait_for_new_line(graph, probe, key, before, expect, what):
    def got():
        lines = rejections(graph, key)
        return lines[before:] if len(lines) > before else None
    new = probe.spin_until(got, 20, f"{key} refusing {what}")
    assert any(expect in line for line in new), f"{key} refused {what} without naming {expect!r}: {new}"


def test_malformed_messages_are_refused_and_the_arm_stays(graph, probe, model, messages):
    plan_msg, reference_msg = messages
    params = graph.write_params({"plant.level": "ideal", "output_dir": str(graph.out)})
    for node in NODES:
        graph.start(node, params)
    states = probe.listen(JointState, topics.JOINT_STATES, topics.LOOP)
    probe.spin_until(lambda: states, 60, "the plant's first state")
    start = convert.read_joint_state(states[0], NAMES, ("position",), "joint_states")[0]
    plan_pub = probe.publisher(JointTrajectory, topics.PLANNED, topics.LATCHED)
    ref_pub = probe.publisher(JointTrajectory, topics.REFERENCE, topics.LATCHED)
    cmd_pub = probe.publisher(JointState, topics.JOINT_COMMANDS, topics.LOOP)
    for pub, node in ((plan_pub, "preshaper"), (ref_pub, "controller")):
        probe.spin_until(lambda p=pub: p.get_subscription_count() >= 2, 30,
                         f"{node} and the evaluator subscribed")

    common, reference_only = trajectory_cases(model)
    sent = {"plan": 0, "reference": 0, "command": 0}
    for name, edit, expect in common:
        before = len(rejections(graph, "preshaper"))
        plan_pub.publish(edited(plan_msg, edit))
        wait_for_new_line(graph, probe, "preshaper", before, expect, f"a plan with {name}")
        sent["plan"] += 1
    for name, edit, expect in common + reference_only:
        before = len(rejections(graph, "controller"))
        ref_pub.publish(edited(reference_msg, edit))
        wait_for_new_line(graph, probe, "controller", before, expect, f"a reference with {name}")
        sent["reference"] += 1
    # each command is stamped for the step the plant waits on (a refused one with that stamp
    # makes the plant step holding its last valid command, zero: the arm stays at rest)
    for k in range(len(command_cases(0))):
        probe.spin_for(0.3)  # the state of the step the plant now waits on has come
        name, msg, expect = command_cases(convert.to_ns(states[-1].header.stamp))[k]
        before = len(rejections(graph, "plant"))
        cmd_pub.publish(msg)
        wait_for_new_line(graph, probe, "plant", before, expect, f"a command with {name}")
        sent["command"] += 1
    assert sent["plan"] + sent["reference"] >= 30 and sent["command"] >= 10
    # the evaluator reads both trajectories with the same checks (the sample spacing and the
    # arm's position are the controller's own)
    probe.spin_until(lambda: len(rejections(graph, "evaluator")) >= 2 * len(common), 20,
                     "the evaluator's refusals")

    probe.spin_for(0.5)
    moved = max(np.max(np.abs(convert.read_joint_state(s, NAMES, ("position",), "joint_states")[0] - start))
                for s in states)
    assert moved <= ControllerSettings().start_tolerance, f"the arm moved {moved} rad during the fuzz"
    assert all(graph.alive(node) for node in NODES)
    assert not any("Traceback" in graph.log(node) for node in NODES)
    assert "started reference_trajectory" not in graph.log("controller")

    # the graph still works: the valid plan is shaped, followed and scored
    plan_pub.publish(plan_msg)
    summary = graph.summary(timeout=90)
    assert summary["samples"] > len(plan_msg.points)
    assert not any("Traceback" in graph.log(node) for node in NODES)
