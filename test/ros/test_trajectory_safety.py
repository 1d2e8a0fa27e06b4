"""Trajectories the arm cannot follow, at a running graph: refused by every reader naming the
point and the field, the arm left where it is, and the graph still runs a valid motion after.

The case: a trajectory whose first five points are valid and whose later positions are 1e308
(finite, so only the motion checks of `core.model.motion_check` can refuse it). As a
reference_trajectory it must be refused by the controller and by the evaluator; as a
planned_trajectory by the preshaper (which must then publish no reference, and print no
numpy warning) and the evaluator. Afterwards a valid trajectory runs and is scored with the
offline runner's numbers (lock-step: to rounding, as in test_lockstep.py).
"""

import copy

import numpy as np
import pytest
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from toc_ros.core.control.preshaper import extend_at_rest
from toc_ros.core.control.supervisor import ControllerSettings
from toc_ros.core.planner import plan
from toc_ros.core.sim.metrics import evaluate
from toc_ros.core.sim.runner import make_preshaper, simulate
from toc_ros.nodes import convert, topics
from toc_ros.nodes.launch_tools import params

NAMES = ["joint1", "joint2"]
MODE, LEVEL = "preshape-friction", "ideal"
START_TOLERANCE = ControllerSettings().start_tolerance  # rad, the controller's default
REFUSAL = "points[5].positions[0]: 1e+308 rad is outside joint 1's range"


@pytest.fixture(scope="module")
def messages(model):
    traj = plan(model).trajectory
    settle = model.config.runner.settle_time
    ref = make_preshaper(model, MODE).shape(traj, settle)
    return (convert.trajectory_to_msg(traj),
            convert.reference_to_msg(ref, extend_at_rest(traj, settle).theta_ddot, NAMES))


@pytest.fixture(scope="module")
def offline(model):
    sim = simulate(model, MODE, LEVEL)
    return evaluate(model, sim.trajectory, sim.run, sim.reference)


def far_after_five(msg: JointTrajectory) -> JointTrajectory:
    bad = copy.deepcopy(msg)
    for p in bad.points[5:]:
        p.positions = [1e308, 1e308]
    return bad


def start_graph(graph, probe, nodes):
    path = graph.write_params(params(MODE, None, LEVEL, "lockstep", str(graph.out))["/**"]["ros__parameters"])
    for n in nodes:
        graph.start(n, path)
    states = probe.listen(JointState, topics.JOINT_STATES, topics.LOOP)
    probe.spin_until(lambda: states, 60, "the plant's first state")
    return states


def moved(states) -> float:
    """Largest distance (rad) of any joint from where the first state had it."""
    pos = np.array([convert.read_joint_state(m, NAMES, ("position",), "joint_states")[0] for m in states])
    return float(np.abs(pos - pos[0]).max())


def assert_scored_as_offline(graph, offline):
    got = graph.summary(timeout=120)
    assert abs(got["mean_tracking_error_mm"] - offline["mean_tracking_error_mm"]) < 1e-3  # 1 µm
    assert got["motion_time_s"] == pytest.approx(offline["motion_time_s"], abs=1e-12)


def assert_clean_logs(graph, keys):
    for k in keys:
        assert graph.alive(k), k
        log = graph.log(k)
        assert "Traceback" not in log and "RuntimeWarning" not in log, (k, log[-2000:])


def test_a_reference_far_out_of_range_is_refused_and_the_arm_stays(graph, probe, messages, offline):
    plan_msg, ref_msg = messages
    nodes = ("plant", "controller", "evaluator")
    states = start_graph(graph, probe, nodes)
    plans = probe.publisher(JointTrajectory, topics.PLANNED, topics.LATCHED)
    refs = probe.publisher(JointTrajectory, topics.REFERENCE, topics.LATCHED)
    plans.publish(plan_msg)  # what the evaluator scores against
    probe.spin_for(0.5)
    refs.publish(far_after_five(ref_msg))
    graph.wait_for_log("controller", REFUSAL, 30)
    graph.wait_for_log("evaluator", REFUSAL, 30)
    assert "keeping the last valid one" in graph.log("controller")
    # the arm stays where it was (lock-step: with no reference running the loop idles; a
    # reference accepted would have started at once, its first point being the arm's)
    probe.spin_for(1.0)
    assert moved(states) < START_TOLERANCE
    assert "started reference_trajectory" not in graph.log("controller")

    refs.publish(ref_msg)  # a valid reference afterwards runs and is scored
    graph.wait_for_log("controller", f"reference done after {len(ref_msg.points)} ticks", 120)
    assert_scored_as_offline(graph, offline)
    assert_clean_logs(graph, nodes)


def test_a_plan_far_out_of_range_is_refused_by_the_preshaper(graph, probe, messages, offline):
    plan_msg, _ = messages
    nodes = ("plant", "controller", "evaluator", "preshaper")
    states = start_graph(graph, probe, nodes)
    refs = probe.listen(JointTrajectory, topics.REFERENCE, topics.LATCHED)
    plans = probe.publisher(JointTrajectory, topics.PLANNED, topics.LATCHED)
    plans.publish(far_after_five(plan_msg))
    graph.wait_for_log("preshaper", REFUSAL, 30)
    graph.wait_for_log("evaluator", REFUSAL, 30)
    assert "keeping the last reference" in graph.log("preshaper")
    probe.spin_for(1.0)
    assert not refs  # no reference made from it
    assert moved(states) < START_TOLERANCE

    plans.publish(plan_msg)
    probe.spin_until(lambda: refs, 60, "the reference of the valid plan")
    assert len(refs[-1].points) == len(messages[1].points)
    assert_scored_as_offline(graph, offline)
    assert_clean_logs(graph, nodes)
