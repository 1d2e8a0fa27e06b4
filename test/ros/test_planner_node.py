"""Planner node: a friction-aware plan uses the config's friction lines and is refused, with
the offline runner's reason, when the config has none."""

import numpy as np
import pytest
import yaml
from rclpy.parameter import Parameter
from trajectory_msgs.msg import JointTrajectory

from toc_ros.core.config import default_config_path
from toc_ros.core.errors import ConfigError
from toc_ros.core.model.friction import LinearFriction
from toc_ros.core.planner import plan
from toc_ros.nodes import convert, topics
from toc_ros.nodes.planner_node import PlannerNode

NAMES = ["joint1", "joint2"]
REASON = "friction_aware: no friction model"


@pytest.fixture
def bare_config(tmp_path):
    """The default config without its friction section."""
    data = yaml.safe_load(default_config_path().read_text())
    del data["friction"]
    path = tmp_path / "no_friction.yaml"
    path.write_text(yaml.safe_dump(data))
    return str(path)


def test_friction_aware_start_without_friction_lines_is_refused(probe, bare_config):
    params = [Parameter("config_file", value=bare_config), Parameter("friction_aware", value=True)]
    with pytest.raises(ConfigError, match=REASON):
        PlannerNode(context=probe.context, parameter_overrides=params)


def test_friction_aware_change_without_friction_lines_is_refused(probe, bare_config):
    params = [Parameter("config_file", value=bare_config)]
    node = PlannerNode(context=probe.context, parameter_overrides=params)
    probe.add(node)
    plans = probe.listen(JointTrajectory, topics.PLANNED, topics.LATCHED)
    probe.spin_until(lambda: plans, 20, "the rigid-body plan")
    r = node.set_parameters([Parameter("friction_aware", value=True)])[0]
    assert not r.successful and REASON in r.reason
    assert node.get_parameter("friction_aware").value is False
    probe.spin_for(0.3)
    assert len(plans) == 1  # the refused change published nothing


def test_friction_aware_plan_keeps_the_friction_lines_inside_the_limits(probe, model):
    node = PlannerNode(context=probe.context, parameter_overrides=[Parameter("friction_aware", value=True)])
    probe.add(node)
    plans = probe.listen(JointTrajectory, topics.PLANNED, topics.LATCHED)
    msg = probe.spin_until(lambda: plans and plans[-1], 20, "the friction-aware plan")
    got = convert.msg_to_trajectory(msg, NAMES)
    lines = LinearFriction.from_config(model.config.friction)
    aware, rigid = plan(model, friction=lines), plan(model)
    assert got.duration == pytest.approx(aware.trajectory.duration, abs=1e-12)
    assert got.duration > rigid.trajectory.duration  # friction takes part of the torque
    assert np.array_equal(got.theta, aware.trajectory.theta)
    # the message carries u_d; u_d + T_f, what the motors must give, is within the ±10 N m limits
    total = got.torque + lines.torque(got.theta_dot)
    assert np.abs(total).max() <= 10.0 * (1 + 1e-3)  # the inverse dynamics of the samples
