"""The UR5 (config/ur5.yaml, and on direct drives config/ur5_direct.yaml) through the five node
processes, lock-step: the evaluator's joint-space metrics equal the offline
`serial_runner.simulate_serial` on the same config.

Both sides make the same calls in the same order (plan -> drive torque and preshape -> reset the
PD and the plant -> update/step per tick), so the errors agree to rounding: the mean and the
largest joint-space tracking error within 1 µrad, the per-joint errors and torques to rounding.
"""

import json
import math
from pathlib import Path

import pytest
from rclpy.parameter import Parameter

from toc_ros.core.model.model import load_model
from toc_ros.core.sim.serial_runner import simulate_serial
from toc_ros.nodes.launch_tools import params

CONFIG = Path(__file__).resolve().parents[2] / "config"
UR5 = CONFIG / "ur5.yaml"
URAD = 1e-6  # rad


@pytest.fixture(scope="module")
def ur5():
    return load_model(UR5)


def reference_ticks(sim, model) -> int:
    """Controller ticks of the motion: one per reference sample (the plan's samples and the
    settle time at rest)."""
    period = model.config.controller.period
    return len(sim.trajectory.t) + round(model.config.runner.settle_time / period)


@pytest.mark.parametrize("robot, mode, level", [("ur5", "preshape-friction", "friction"),
                                                ("ur5_direct", "pd", "full")])
def test_ur5_lockstep_metrics_equal_the_offline_runner(graph, robot, mode, level):
    config = CONFIG / f"{robot}.yaml"
    ur5 = load_model(config)
    p = params(mode, None, level, "lockstep", str(graph.out))["/**"]["ros__parameters"]
    p.update(config_file=str(config), diagnostics_period=0.1)
    graph.start_all(graph.write_params(p))
    got = graph.summary(timeout=120)
    want = simulate_serial(ur5, mode, level)
    metrics = want.meta["joint_metrics"]
    assert got["joints"] == list(ur5.arm.joint_names) and got["mode"] == mode
    assert got["timing"] == "lockstep" and got["plant"] == level and got["drive"] == "torque"
    # a plant sample before the first tick and one after each tick: every one is recorded
    assert got["samples"] == reference_ticks(want, ur5) + 1 == len(want.run.t)
    for k in ("mean_tracking_error_rad", "max_tracking_error_rad", "final_tracking_error_rad"):
        assert abs(got[k] - metrics[k]) < URAD, (k, got[k], metrics[k])
    for k in ("mean_joint_error_rad", "max_joint_error_rad"):
        assert got[k] == pytest.approx(metrics[k], abs=URAD), k
    assert got["max_abs_torque_nm"] == pytest.approx(abs(want.run.torque).max(axis=0).tolist(),
                                                     rel=1e-9, abs=1e-9)
    assert got["motion_time_s"] == pytest.approx(metrics["motion_time_s"], abs=1e-12)
    tool = want.meta["tool_metrics"]  # the tool point's errors, in mm: equal within 1 µm
    assert got["tool_frame"] == tool["tool_frame"] == "tool0"
    for k in ("mean_tool_tracking_error_mm", "max_tool_tracking_error_mm", "final_tool_tracking_error_mm",
              "mean_tool_geometric_error_mm", "max_tool_geometric_error_mm"):
        assert abs(got[k] - tool[k]) < 1e-3, (k, got[k], tool[k])
    assert got["refused_commands"] == 0
    # a tracking error worth comparing: the loop ran the arm, not a zero motion
    assert metrics["max_tracking_error_rad"] > 0 and math.isfinite(metrics["mean_tracking_error_rad"])
    lines = (graph.out / "summaries.jsonl").read_text().splitlines()
    assert len(lines) == 1 and json.loads(lines[0])["repetition"] == 1


def test_ur5_controller_rejects_a_two_joint_state_and_velocity_mode(probe, ur5):
    from rclpy.serialization import serialize_message

    from toc_ros.core.errors import ConfigError
    from toc_ros.nodes.controller_node import ControllerNode
    from toc_ros.nodes.convert import joint_state
    from toc_ros.nodes.wire import JointStateEncoder

    given = [Parameter("config_file", value=str(UR5))]
    velocity = r"controller\.mode: expected torque for a serial arm, got 'velocity' \(the five-bar's"
    with pytest.raises(ConfigError, match=velocity):
        ControllerNode(context=probe.context,
                       parameter_overrides=[*given, Parameter("controller.mode", value="velocity")])
    node = ControllerNode(context=probe.context, parameter_overrides=given)
    try:
        names = list(ur5.arm.joint_names)
        assert node.names == names and node.sup.joints == 6
        two = joint_state(names[:2], 1_000_000, [0.0, 0.0], [0.0, 0.0], [0.0, 0.0])
        node.reader.take = _once(serialize_message(two))
        node._take_states()
        assert node.sup.counts["bad_states"] == 1
        reason = node.sup.last_reason
        assert "joint_states: name" in reason and "missing" in reason and names[2] in reason, reason
        # a state with the six joints is taken (it is the arm's last valid state)
        six = JointStateEncoder(names)(2_000_000, [0.1] * 6, [0.0] * 6, [0.0] * 6)
        node.reader.take = _once(six)
        node._take_states()
        assert node.sup.counts["bad_states"] == 1 and node.sup.last.ns == 2_000_000
        assert node.sup.last.position.tolist() == [0.1] * 6
    finally:
        node.destroy_node()


def _once(data):
    """A reader `take` that gives `data` once, then None."""
    box = [data]
    return lambda sub: box.pop() if box else None


def test_ur5_plant_and_preshaper_refuse_what_a_serial_arm_lacks(probe):
    from toc_ros.core.errors import ConfigError
    from toc_ros.nodes.plant_node import PlantNode
    from toc_ros.nodes.preshaper_node import PreshaperNode

    given = [Parameter("config_file", value=str(UR5))]
    full = r"plant\.level: expected one of ideal, friction for the geared drive, got 'full' \(the full level"
    with pytest.raises(ConfigError, match=full):
        PlantNode(context=probe.context, parameter_overrides=[*given, Parameter("plant.level", value="full")])
    with pytest.raises(ConfigError, match=r"learn: a learned correction is the five-bar's"):
        PreshaperNode(context=probe.context, parameter_overrides=[*given, Parameter("learn", value=True)])
    ideal = Parameter("plant.level", value="ideal")
    node = PlantNode(context=probe.context, parameter_overrides=[*given, ideal])
    try:
        assert node.plant.level == "ideal" and node.names == list(load_model(UR5).arm.joint_names)
    finally:
        node.destroy_node()
