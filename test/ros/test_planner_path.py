"""Planner node as a time parameteriser: a geometric path on `path` (or through ~/plan_path) is
planned along the configured limits and published on planned_trajectory; a malformed or
unplannable path is refused with its reason (log, /diagnostics, the service's answer) and
the node keeps its last trajectory and keeps answering.

The expected trajectories are the offline planner's (`core.planner.plan`) on a `JointPath`
built here through the same waypoints, with the model's joint ranges; the node goes through
the message conversion, its own path construction and `nominal_plan`. Positions within
1e-9 rad and times within 1e-6 s (the message carries times as integer nanoseconds:
within 0.5 ns of the plan's).
"""

import math
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.parameter import Parameter
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from toc_ros.core.model.joint_path import JointPath
from toc_ros.core.model.model import load_model
from toc_ros.core.model.serial_model import position_limits
from toc_ros.core.planner import plan
from toc_ros.nodes import topics
from toc_ros.nodes.planner_node import STATUS_NAME, PlannerNode

UR5 = Path(__file__).resolve().parents[2] / "config" / "ur5.yaml"
GRID = 1000  # the node's default grid_points
POS_TOL, TIME_TOL = 1e-9, 1e-6  # rad, s


@pytest.fixture(scope="module")
def ur5():
    return load_model(UR5)


def ur5_waypoints(model):
    """4 waypoints inside the UR5's joint ranges, from the configured path's start."""
    q0 = np.asarray(model.path.waypoints[0])
    steps = np.array([[0.0] * 6, [0.4, 0.25, -0.2, 0.05, 0.0, 0.3], [0.9, 0.45, -0.45, 0.1, 0.1, 0.5],
                      [1.3, 0.3, -0.3, 0.0, 0.1, 0.2]])
    return q0 + steps


def path_msg(names, waypoints) -> JointTrajectory:
    return JointTrajectory(joint_names=list(names),
                           points=[JointTrajectoryPoint(positions=[float(v) for v in q]) for q in waypoints])


def offline(model, lower, upper, waypoints, period):
    """The offline plan of `model` along the joint path through `waypoints`."""
    jp = JointPath(np.asarray(waypoints, float), lower, upper, model.arm.joint_names)
    return plan(replace(model, path=jp), grid_points=GRID, sample_period=period)


def assert_same_trajectory(msg: JointTrajectory, traj, names) -> None:
    assert list(msg.joint_names) == list(names)
    assert len(msg.points) == len(traj)
    got = np.array([p.positions for p in msg.points])
    t = np.array([p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec for p in msg.points])
    assert np.abs(got - traj.theta).max() <= POS_TOL
    assert np.abs(t - traj.t).max() <= TIME_TOL


class Watch:
    """The probe's view of a planner node: its plans, its /diagnostics status and its log."""

    def __init__(self, probe, capfd):
        self.probe, self.capfd, self.log = probe, capfd, ""
        self.plans = probe.listen(JointTrajectory, topics.PLANNED, topics.LATCHED)
        self.diags = probe.listen(DiagnosticArray, topics.DIAGNOSTICS, topics.STATUS)
        self.pub = probe.publisher(JointTrajectory, topics.PATH, topics.PATH_QOS)

    def statuses(self, level):
        return [s for d in self.diags for s in d.status if s.name == STATUS_NAME and s.level == level]

    def lines(self, text):
        """The lines of the in-process node's log (stderr) holding `text`."""
        self.log += self.capfd.readouterr().err
        return [line for line in self.log.splitlines() if "[planner]" in line and text in line]

    def send(self, msg) -> None:
        self.probe.spin_until(lambda: self.pub.get_subscription_count() > 0, 10, "the planner on path")
        self.pub.publish(msg)

    def next_plan(self, msg) -> JointTrajectory:
        n = len(self.plans)
        self.send(msg)
        return self.probe.spin_until(lambda: len(self.plans) > n and self.plans[-1], 30, "the path's plan")

    def refusal(self, msg) -> str:
        """Send `msg`; the reason on /diagnostics, once the log has the same line. Nothing published."""
        n_plans, n_warn = len(self.plans), len(self.statuses(DiagnosticStatus.WARN))
        self.send(msg)
        status = self.probe.spin_until(lambda: self.statuses(DiagnosticStatus.WARN)[n_warn:], 30,
                                       "the refusal on /diagnostics")[0]
        values = {kv.key: kv.value for kv in status.values}
        reason = values["last_reason"]
        assert reason and reason in status.message
        self.probe.spin_until(lambda: any(reason in line for line in self.lines("rejected path: ")), 10,
                              "the refusal in the log")
        self.probe.spin_for(0.2)
        assert len(self.plans) == n_plans  # the last trajectory stays
        return reason


def start_node(probe, **params):
    node = PlannerNode(context=probe.context,
                       parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])
    probe.add(node)
    return node


def test_a_path_on_the_ur5_node_is_the_offline_plan_and_the_next_must_start_at_its_end(graph, probe, ur5,
                                                                                      capfd):
    graph.start("planner", ros_args=["-p", f"config_file:={UR5}"])
    watch = Watch(probe, capfd)
    first = probe.spin_until(lambda: watch.plans and watch.plans[0], 60, "the configured plan")
    names = ur5.arm.joint_names
    assert list(first.joint_names) == list(names)
    lower, upper = position_limits(ur5.arm)
    wp = ur5_waypoints(ur5)
    msg = watch.next_plan(path_msg(names, wp))
    assert_same_trajectory(msg, offline(ur5, lower, upper, wp, ur5.config.planner.sample_period).trajectory,
                           names)

    # the arm is now at the path's end: the same path again starts away from it
    d = np.abs(wp[0] - wp[-1])
    j = int(np.argmax(d))
    r = probe.call(Trigger, "/planner/plan_path", Trigger.Request())
    assert not r.success
    m = re.search(rf"{names[j]} is (\S+) rad from the arm's position", r.message)
    assert m, r.message
    assert float(m.group(1)) == pytest.approx(d[j], abs=1e-5)  # (6 significant digits)
    graph.wait_for_log("planner", "rejected path: path.waypoints[0]", 10)
    assert graph.alive("planner")


def test_plan_path_service_plans_the_last_path_received(probe, ur5, capfd):
    node = start_node(probe, config_file=str(UR5), plan_on_receipt=False)
    watch = Watch(probe, capfd)
    probe.spin_until(lambda: watch.plans, 30, "the configured plan")
    names = ur5.arm.joint_names
    lower, upper = position_limits(ur5.arm)

    def received(msg) -> None:
        n = len(watch.lines("received a path"))
        watch.send(msg)
        probe.spin_until(lambda: len(watch.lines("received a path")) > n, 10, "the path kept")

    wp = ur5_waypoints(ur5)
    received(path_msg(names, np.vstack([wp[:2], wp[1:2], wp[2:]])))  # waypoint 2 repeats waypoint 1
    probe.spin_for(0.2)
    assert len(watch.plans) == 1  # kept, not planned
    r = probe.call(Trigger, "/planner/plan_path", Trigger.Request())
    assert not r.success and "path.waypoints[2]: coincides with waypoint 1" in r.message

    received(path_msg(names, wp))
    r = probe.call(Trigger, "/planner/plan_path", Trigger.Request())
    assert r.success, r.message
    msg = probe.spin_until(lambda: len(watch.plans) > 1 and watch.plans[-1], 10, "the path's plan")
    expected = offline(ur5, lower, upper, wp, ur5.config.planner.sample_period)
    assert_same_trajectory(msg, expected.trajectory, names)
    m = re.search(r"time-optimal (\S+) s", r.message)  # the answer names the motion time
    assert m and float(m.group(1)) == pytest.approx(expected.motion_time, abs=5e-5), r.message
    assert node.get_parameter("plan_on_receipt").value is False


@pytest.fixture
def weak_shoulder(tmp_path):
    """config/ur5.yaml with ±40 N m on the shoulder lift: enough to hold the arm on the configured
    path, not with the upper arm near horizontal (the hold torque checked in the test)."""
    data = yaml.safe_load(UR5.read_text())
    data["limits"]["torque_max"][1], data["limits"]["torque_min"][1] = 40.0, -40.0
    path = tmp_path / "ur5_weak_shoulder.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_path_refusals_name_the_reason_and_the_node_keeps_planning(probe, ur5, weak_shoulder, capfd):
    node = start_node(probe, config_file=str(weak_shoulder))
    watch = Watch(probe, capfd)
    probe.spin_until(lambda: watch.plans, 30, "the configured plan")
    names = list(ur5.arm.joint_names)
    wp = ur5_waypoints(ur5)

    reason = watch.refusal(path_msg(["joint1", "joint2"], wp[:, :2]))
    assert "joint_names: expected the joints" in reason and "unknown ['joint1', 'joint2']" in reason

    short = path_msg(names, wp)
    short.points[1].positions = short.points[1].positions[:5]
    assert "points[1].positions: expected 6 values (one per joint), got 5" in watch.refusal(short)

    bad = wp.copy()
    bad[2, 3] = math.nan
    assert "points[2].positions[3]: non-finite value nan" in watch.refusal(path_msg(names, bad))

    assert "expected 2 to" in watch.refusal(path_msg(names, wp[:1]))

    outside = wp.copy()
    outside[1, 2] = 3.3  # the elbow's range is ±π
    reason = watch.refusal(path_msg(names, outside))
    assert "path.waypoints[1]: elbow_joint = 3.3 rad is outside its limits" in reason

    # the shoulder lift swung to -0.3 rad: gravity needs more than its 40 N m there
    horizontal = wp[0] + 0.0
    horizontal[1], horizontal[2] = -0.3, 0.3
    hold = np.ravel(ur5.arm.inverse_dynamics(horizontal[None], np.zeros((1, 6)), np.zeros((1, 6))))
    assert abs(hold[1]) > 40.0
    reason = watch.refusal(path_msg(names, [wp[0], wp[1], horizontal]))
    assert "cannot hold the arm still" in reason and "joint 2" in reason and "[-40, 40] N m" in reason

    away = wp.copy()
    away[0, 3] += 0.05
    reason = watch.refusal(path_msg(names, away))
    m = re.search(r"wrist_1_joint is (\S+) rad from the arm's position", reason)
    assert m and float(m.group(1)) == pytest.approx(0.05, abs=1e-6), reason

    assert len(watch.statuses(DiagnosticStatus.WARN)) == 7
    # a wider start tolerance acts on the next path (nothing is republished), and the node plans it
    n = len(watch.plans)
    assert node.set_parameters([Parameter("start_tolerance", value=0.1)])[0].successful
    probe.spin_for(0.3)
    assert len(watch.plans) == n
    msg = watch.next_plan(path_msg(names, away))
    assert np.abs(np.array(msg.points[0].positions) - away[0]).max() <= POS_TOL


def test_a_path_for_the_five_bar_is_the_offline_plan_and_the_trapezoid_is_refused(probe, model, capfd):
    node = start_node(probe)
    watch = Watch(probe, capfd)
    first = probe.spin_until(lambda: watch.plans and watch.plans[0], 30, "the configured plan")
    names = model.config.arm.joint_names
    q0 = np.array(first.points[0].positions)
    wp = q0 + np.array([[0.0, 0.0], [0.1, 0.05], [0.2, 0.15], [0.3, 0.1]])
    msg = watch.next_plan(path_msg(names, wp))
    arm = model.config.arm
    expected = offline(model, arm.joint_min, arm.joint_max, wp, model.config.controller.period)
    assert_same_trajectory(msg, expected.trajectory, names)

    assert node.set_parameters([Parameter("profile", value="trapezoid")])[0].successful
    probe.spin_until(lambda: len(watch.plans) > 2, 30, "the configured path's trapezoid")
    back = wp[::-1]  # from where the arm is now, back to the start
    assert "the trapezoid is a tip-speed profile" in watch.refusal(path_msg(names, back))


def test_repetitions_of_a_path_return_along_it_reversed(probe, model, capfd):
    start_node(probe, repetitions=2)
    watch = Watch(probe, capfd)
    first = probe.spin_until(lambda: watch.plans and watch.plans[0], 30, "the configured plan")
    names = model.config.arm.joint_names
    q0 = np.array(first.points[0].positions)
    wp = q0 + np.array([[0.0, 0.0], [0.15, 0.05], [0.25, -0.05]])
    motion = watch.next_plan(path_msg(names, wp))
    arm, period = model.config.arm, model.config.controller.period
    assert_same_trajectory(motion, offline(model, arm.joint_min, arm.joint_max, wp, period).trajectory, names)

    # the controller reports the motion completed: the planner publishes the return
    done = DiagnosticArray(status=[DiagnosticStatus(name="toc_ros/controller",
                                                    values=[KeyValue(key="completed", value="1")])])
    report = probe.publisher(DiagnosticArray, topics.DIAGNOSTICS, topics.STATUS)
    n = len(watch.plans)
    report.publish(done)
    back = probe.spin_until(lambda: len(watch.plans) > n and watch.plans[-1], 30, "the return")
    expected = offline(model, arm.joint_min, arm.joint_max, wp[::-1], period).trajectory
    assert_same_trajectory(back, expected, names)


def test_a_change_of_config_kind_is_refused(probe):
    node = start_node(probe)
    r = node.set_parameters([Parameter("config_file", value=str(UR5))])[0]
    assert not r.successful and "is a serial arm's config, the node runs a five-bar config" in r.reason
    r = node.set_parameters([Parameter("start_tolerance", value=-0.1)])[0]
    assert not r.successful and "start_tolerance" in r.reason
    assert node.get_parameter("config_file").value == ""
    assert node.get_parameter("start_tolerance").value == 0.01
