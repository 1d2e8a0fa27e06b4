"""Planner and preshaper nodes in one process with a probe: content against the core, parameters.

The plan's duration must equal the core planner's, the reference the core preshaper's (the
same numbers, to rounding of the message times), and parameter changes must be validated
with a reason and acted on (replan, reshape).
"""

from dataclasses import replace

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.parameter import Parameter
from rclpy.time import Time
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from toc_ros.core.control.learning import save_correction
from toc_ros.core.errors import ConfigError
from toc_ros.core.planner import plan
from toc_ros.core.sim.runner import make_preshaper
from toc_ros.nodes import convert, topics
from toc_ros.nodes.planner_node import PlannerNode
from toc_ros.nodes.preshaper_node import PreshaperNode

NAMES = ["joint1", "joint2"]


def _latest(box):
    return box[-1] if box else None


@pytest.fixture
def planner(probe):
    node = PlannerNode(context=probe.context)
    probe.add(node)
    return node


def test_plan_duration_equals_the_core_planner(probe, planner, model):
    plans = probe.listen(JointTrajectory, topics.PLANNED, topics.LATCHED)
    msg = probe.spin_until(lambda: _latest(plans), 20, "planned_trajectory")
    core = plan(model)  # the node's defaults: ni, 1000 grid points, the config's limits
    got = convert.msg_to_trajectory(msg, NAMES)
    assert len(got) == len(core.trajectory)
    assert got.duration == pytest.approx(core.trajectory.duration, abs=1e-12)
    assert np.array_equal(got.theta, core.trajectory.theta)
    assert np.array_equal(got.torque, core.trajectory.torque)


def test_planner_parameters_replan_or_refuse_with_the_reason(probe, planner, model):
    plans = probe.listen(JointTrajectory, topics.PLANNED, topics.LATCHED)
    probe.spin_until(lambda: plans, 20, "first plan")
    ok = planner.set_parameters_atomically([Parameter("limits.torque_max", value=[30, 30]),
                                            Parameter("limits.torque_min", value=[-30.0, -30.0])])
    assert ok.successful, ok.reason
    msg = probe.spin_until(lambda: len(plans) >= 2 and plans[-1], 20, "replanned trajectory")
    limits = replace(model.config.limits, torque_max=(30.0, 30.0), torque_min=(-30.0, -30.0))
    t30 = plan(model, limits=limits).trajectory.duration
    assert convert.msg_to_trajectory(msg, NAMES).duration == pytest.approx(t30, abs=1e-12)
    # the paper's trapezoid cannot reach the optimal ±30 N m time: the planner's reason comes back
    r = planner.set_parameters([Parameter("profile", value="trapezoid")])[0]
    assert not r.successful and "trapezoid.motion_time" in r.reason
    r = planner.set_parameters([Parameter("limits.torque_max", value=[-1.0, 30.0])])[0]
    assert not r.successful and "limits.torque_max[0]" in r.reason
    r = planner.set_parameters([Parameter("method", value="simplex")])[0]
    assert not r.successful and "one of 'ni', 'toppra'" in r.reason
    r = planner.set_parameters([Parameter("config_file", value="/nonexistent.yaml")])[0]
    assert not r.successful and "cannot read" in r.reason
    assert planner.get_parameter("profile").value == "optimal"
    probe.spin_for(0.3)
    assert len(plans) == 2  # refused changes publish nothing


def test_parameters_carry_descriptions_ranges_and_read_only(probe, planner):
    d = planner.describe_parameters(["limits.torque_max", "grid_points", "config_file"])
    assert "upper torque limit per motor [N m]" in d[0].description
    assert d[0].additional_constraints == "2 values" and not d[0].read_only
    assert d[1].integer_range[0].from_value == 10
    pre = PreshaperNode(context=probe.context)
    probe.add(pre)
    d = pre.describe_parameters(["controller.mode", "controller.kp", "runner.settle_time"])[0]
    assert d.read_only and "one of velocity, torque" in d.additional_constraints
    r = pre.set_parameters([Parameter("controller.mode", value="torque")])[0]
    assert not r.successful and "read-only" in r.reason


def test_invalid_start_values_are_refused_naming_the_field(probe):
    bad = [Parameter("limits.torque_max", value=[10.0, 10.0, 10.0])]
    with pytest.raises(ConfigError, match=r"limits\.torque_max: expected a list of 2 items"):
        PlannerNode(context=probe.context, parameter_overrides=bad)
    bad = [Parameter("limits.torque_min", value="minus ten")]
    with pytest.raises(ConfigError, match=r"limits\.torque_min: expected a list, got 'minus ten'"):
        PlannerNode(context=probe.context, parameter_overrides=bad)
    with pytest.raises(ConfigError, match=r"grid_points"):
        PlannerNode(context=probe.context, parameter_overrides=[Parameter("grid_points", value=3)])


def test_params_file_values_apply_and_integers_count_as_floats(probe, tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("/**:\n  ros__parameters:\n    limits.torque_max: [30, 30]\n"
                 "    limits.torque_min: [-30, -30]\n    grid_points: 500\n")
    node = PlannerNode(context=probe.context, cli_args=["--ros-args", "--params-file", str(f)])
    assert node.params.config.limits.torque_max == (30.0, 30.0)
    assert node.params.settings.grid_points == 500
    node.destroy_node()


def test_reference_equals_the_core_preshaper(probe, planner, model):
    pre = PreshaperNode(context=probe.context)
    probe.add(pre)
    refs = probe.listen(JointTrajectory, topics.REFERENCE, topics.LATCHED)
    msg = probe.spin_until(lambda: _latest(refs), 30, "reference_trajectory")
    traj = plan(model).trajectory
    core = make_preshaper(model, "preshape-friction").shape(traj, model.config.runner.settle_time)
    got = convert.read_trajectory(msg, NAMES, "reference_trajectory")
    assert len(got) == len(core)
    assert np.max(np.abs(got.positions - core.y)) == 0.0
    assert np.max(np.abs(got.effort - core.T_d)) == 0.0
    assert np.max(np.abs(got.velocities - core.theta_dot_d)) == 0.0
    assert np.max(np.abs(got.t - core.t)) < 1e-12

    # every stage off: positions and velocities of the plan pass through unchanged
    r = pre.set_parameters_atomically([Parameter(f"preshaper.{k}", value=False) for k in
                                       ("friction_compensation", "feedforward", "invert_controller")])
    assert r.successful, r.reason
    msg = probe.spin_until(lambda: len(refs) >= 2 and refs[-1], 20, "PD-only reference")
    got = convert.read_trajectory(msg, NAMES, "reference_trajectory")
    n = len(traj)
    assert np.array_equal(got.positions[:n], traj.theta)
    assert np.array_equal(got.velocities[:n], traj.theta_dot)
    assert np.all(got.positions[n:] == traj.theta[-1])  # the settle time, at rest at the end


def test_malformed_plan_is_rejected_and_the_last_reference_kept(probe, planner, model):
    pre = PreshaperNode(context=probe.context)
    probe.add(pre)
    refs = probe.listen(JointTrajectory, topics.REFERENCE, topics.LATCHED)
    probe.spin_until(lambda: refs, 30, "reference_trajectory")
    good = convert.read_trajectory(refs[-1], NAMES, "reference_trajectory")
    bad_pub = probe.publisher(JointTrajectory, topics.PLANNED, topics.LATCHED)
    bad = convert.trajectory_to_msg(plan(model, grid_points=300).trajectory)
    bad.points[10].positions = [0.0]
    bad_pub.publish(bad)
    probe.spin_for(1.0)
    assert len(refs) == 1  # nothing new published
    r = pre.set_parameters([Parameter("runner.settle_time", value=0.1)])[0]  # reshapes the last good plan
    assert r.successful, r.reason
    msg = probe.spin_until(lambda: len(refs) >= 2 and refs[-1], 20, "reshaped reference")
    assert len(msg.points) == len(good) - 200


def test_replan_service_republishes(probe, planner):
    plans = probe.listen(JointTrajectory, topics.PLANNED, topics.LATCHED)
    probe.spin_until(lambda: plans, 20, "first plan")
    answer = probe.call(Trigger, "/planner/replan", Trigger.Request())
    assert answer.success and "time-optimal" in answer.message
    probe.spin_until(lambda: len(plans) >= 2, 10, "republished plan")


def test_a_learned_correction_file_is_in_the_published_reference(probe, planner, model, tmp_path):
    """`correction_file`: the reference's positions are the core preshaper's plus the file's
    correction, sample for sample; a file of another motion is refused with the reason."""
    pre = PreshaperNode(context=probe.context)
    probe.add(pre)
    refs = probe.listen(JointTrajectory, topics.REFERENCE, topics.LATCHED)
    probe.spin_until(lambda: refs, 30, "reference_trajectory")
    core = make_preshaper(model, "preshape-friction").shape(plan(model).trajectory,
                                                            model.config.runner.settle_time)
    c = 1e-5 * np.sin(np.linspace(0.0, 7.0, len(core)))[:, None] * np.array([1.0, -2.0])
    good, short = tmp_path / "c.csv", tmp_path / "short.csv"
    save_correction(good, core.t, c, NAMES)
    save_correction(short, core.t[:-5], c[:-5], NAMES)
    r = pre.set_parameters([Parameter("correction_file", value=str(good))])[0]
    assert r.successful, r.reason
    msg = probe.spin_until(lambda: len(refs) >= 2 and refs[-1], 20, "learned reference")
    got = convert.read_trajectory(msg, NAMES, "reference_trajectory")
    assert np.array_equal(got.positions, core.y + c)
    r = pre.set_parameters([Parameter("correction_file", value=str(short))])[0]
    assert not r.successful and "short.csv" in r.reason and "samples" in r.reason
    assert pre.get_parameter("correction_file").value == str(good)


def test_learning_without_every_tick_gives_up_and_shapes_the_next_motion(probe, model):
    """`learn` with controller_state missing: a second motion plan waits `learn_wait` s for the
    ticks, then is shaped with the correction learned so far (none) and published."""
    pre = PreshaperNode(context=probe.context, parameter_overrides=[Parameter("learn", value=True),
                                                                     Parameter("learn_wait", value=0.5)])
    probe.add(pre)
    refs = probe.listen(JointTrajectory, topics.REFERENCE, topics.LATCHED)
    plans = probe.publisher(JointTrajectory, topics.PLANNED, topics.LATCHED)
    motion = convert.trajectory_to_msg(plan(model).trajectory)
    plans.publish(motion)
    probe.spin_until(lambda: refs, 30, "the first reference")
    plans.publish(motion)  # no controller_state came: the preshaper waits, then gives up
    probe.spin_for(0.2)
    assert len(refs) == 1
    probe.spin_until(lambda: len(refs) >= 2, 10, "the second motion's reference")
    first, second = (convert.read_trajectory(m, NAMES, "reference_trajectory") for m in refs[:2])
    assert np.array_equal(first.positions, second.positions)  # nothing learned: the same reference


def controller_completed(count: int):
    """The controller's /diagnostics report after `count` completed references."""
    from diagnostic_msgs.msg import DiagnosticStatus

    return convert.diagnostics(Time().to_msg(), "toc_ros/controller", DiagnosticStatus.OK, "holding",
                               {"state": "idle", "completed": str(count)})


def test_repetitions_alternate_motion_and_return_on_the_controllers_completions(probe, model):
    """repetitions 2: motion; after a completion the return (from the path's end back to its
    start); after the next the motion; then nothing until ~/repeat, which runs return and motion
    again. A report that repeats the count (the controller's periodic one) moves nothing.

    What the planner publishes is counted at its publisher: the probe's subscription to the
    latched topic once received three plans for the two the planner had published (its log
    named two), so the messages received say what the last plan is, not how many there were."""
    node = PlannerNode(context=probe.context, parameter_overrides=[Parameter("repetitions", value=2)])
    sent = []  # what the planner publishes from here on (the motion went out as it was built)
    publish = node.pub.publish
    node.pub.publish = lambda msg: (sent.append(msg), publish(msg))
    probe.add(node)
    plans = probe.listen(JointTrajectory, topics.PLANNED, topics.LATCHED)
    diags = probe.publisher(DiagnosticArray, topics.DIAGNOSTICS, topics.STATUS)
    probe.spin_until(lambda: plans, 20, "the motion")
    start, end = model.path.joint([0.0, model.path.length])

    def first():  # the first point of the last plan received
        return convert.msg_to_trajectory(plans[-1], NAMES).theta[0]

    def completed(count, expect):
        diags.publish(controller_completed(count))
        if expect is None:
            probe.spin_for(0.5)
            return
        probe.spin_until(lambda: len(sent) >= expect and plans[-1] == sent[-1], 10, f"plan {expect + 1}")

    assert np.abs(first() - start).max() < 1e-9
    completed(1, 1)
    assert np.abs(first() - end).max() < 1e-9  # the return
    completed(1, None)  # the same count again: nothing new
    assert len(sent) == 1
    completed(2, 2)
    assert np.abs(first() - start).max() < 1e-9  # the second motion
    completed(3, None)
    assert len(sent) == 2  # two motions done
    answer = probe.call(Trigger, "/planner/repeat", Trigger.Request())
    assert answer.success
    probe.spin_until(lambda: len(sent) >= 3 and plans[-1] == sent[-1], 10, "the return after ~/repeat")
    assert np.abs(first() - end).max() < 1e-9
    completed(4, 4)
    assert np.abs(first() - start).max() < 1e-9
