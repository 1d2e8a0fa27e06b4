"""Node parameters carry their ROS type; integers are accepted and stored where floats are expected.

`ros2 param describe` shows each parameter's type (no dynamic typing), and what people
write for a float, `10` or `[400, 400]`, is converted to floats: at start (params file,
``-p``) and on set (what `ros2 param set` sends). Any other mismatch is refused with a
reason that names the parameter.
"""

from dataclasses import replace

import numpy as np
import pytest
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import DescribeParameters, GetParameters, SetParameters
from rclpy.parameter import Parameter, get_parameter_value
from trajectory_msgs.msg import JointTrajectory

from toc_ros.core.errors import ConfigError
from toc_ros.core.model.model import build_model
from toc_ros.core.planner import plan
from toc_ros.core.sim.runner import make_preshaper
from toc_ros.nodes import convert, planner_node, preshaper_node, topics
from toc_ros.nodes.params import node_leaves
from toc_ros.nodes.planner_node import PlannerNode
from toc_ros.nodes.preshaper_node import PreshaperNode

NAMES = ["joint1", "joint2"]
T = ParameterType


def _call(probe, node_name: str, srv_type, service: str, request, timeout: float = 20.0):
    return probe.call(srv_type, f"/{node_name}/{service}", request, timeout)


def test_descriptors_carry_the_type_of_each_field(probe):
    planner = PlannerNode(context=probe.context)
    pre = PreshaperNode(context=probe.context)
    # the types of the fields as config.py writes them: tuple[float, ...], int, str, bool, float
    declared = {planner: planner_node.PARAMETERS, pre: preshaper_node.PARAMETERS}
    expected = {planner: {"limits.torque_max": T.PARAMETER_DOUBLE_ARRAY, "grid_points": T.PARAMETER_INTEGER,
                          "profile": T.PARAMETER_STRING, "config_file": T.PARAMETER_STRING},
                pre: {"controller.kp": T.PARAMETER_DOUBLE_ARRAY, "runner.settle_time": T.PARAMETER_DOUBLE,
                      "preshaper.feedforward": T.PARAMETER_BOOL, "controller.mode": T.PARAMETER_STRING}}
    for node, types in expected.items():
        d = node.describe_parameters(list(types))
        assert [x.type for x in d] == list(types.values())
        # and every parameter the node declares from its config is statically typed
        names = [leaf.name for leaf in node_leaves(**declared[node])]
        for x in node.describe_parameters(names):
            assert not x.dynamic_typing, x.name
            assert x.type == node.get_parameter(x.name).type_.value != T.PARAMETER_NOT_SET, x.name
        node.destroy_node()


def test_start_values_written_as_integers_become_floats(probe, tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("/**:\n  ros__parameters:\n    controller.kp: [400, 400]\n    runner.settle_time: 1\n")
    node = PreshaperNode(context=probe.context, cli_args=["--ros-args", "--params-file", str(f)])
    kp, settle = node.get_parameters(["controller.kp", "runner.settle_time"])
    assert kp.type_ == Parameter.Type.DOUBLE_ARRAY and list(kp.value) == [400.0, 400.0]
    assert settle.type_ == Parameter.Type.DOUBLE and settle.value == 1.0
    assert node.params.config.controller.kp == (400.0, 400.0) and node.params.config.runner.settle_time == 1.0
    node.destroy_node()
    node = PreshaperNode(context=probe.context,
                         cli_args=["--ros-args", "-p", "controller.kp:=[400,400]",
                                   "-p", "controller.kv:=[3,4]"])
    kv = node.get_parameter("controller.kv")
    assert kv.type_ == Parameter.Type.DOUBLE_ARRAY and list(kv.value) == [3.0, 4.0]
    assert node.params.config.controller.kp == (400.0, 400.0)
    node.destroy_node()


def test_start_values_of_another_type_are_refused_naming_the_parameter(probe):
    with pytest.raises(ConfigError, match=r"runner\.settle_time: expected a number, got 'soon'"):
        PreshaperNode(context=probe.context, cli_args=["--ros-args", "-p", "runner.settle_time:=soon"])
    with pytest.raises(ConfigError, match=r"controller\.kp: expected a list of numbers, got \['a', 'b'\]"):
        PreshaperNode(context=probe.context, cli_args=["--ros-args", "-p", "controller.kp:=[a,b]"])
    # a float is not silently truncated to an integer
    with pytest.raises(ConfigError, match=r"grid_points: expected an integer, got 500\.5"):
        PlannerNode(context=probe.context, cli_args=["--ros-args", "-p", "grid_points:=500.5"])


def test_integer_gains_set_on_the_preshaper_are_stored_as_floats_and_used(probe, model):
    planner, pre = PlannerNode(context=probe.context), PreshaperNode(context=probe.context)
    probe.add(planner)
    probe.add(pre)
    refs = probe.listen(JointTrajectory, topics.REFERENCE, topics.LATCHED)
    probe.spin_until(lambda: refs, 30, "reference_trajectory")
    r = pre.set_parameters([Parameter("controller.kp", value=[400, 400])])[0]  # an integer array
    assert r.successful, r.reason
    kp = pre.get_parameter("controller.kp")
    assert kp.type_ == Parameter.Type.DOUBLE_ARRAY and list(kp.value) == [400.0, 400.0]
    msg = probe.spin_until(lambda: len(refs) >= 2 and refs[-1], 20, "reshaped reference")
    # the core preshaper with K_p = 400 1/s: the reference inverts that controller, not the default
    cfg = model.config
    model400 = build_model(replace(cfg, controller=replace(cfg.controller, kp=(400.0, 400.0))))
    traj = plan(model).trajectory
    settle = cfg.runner.settle_time
    core400 = make_preshaper(model400, "preshape-friction").shape(traj, settle)
    default = make_preshaper(model, "preshape-friction").shape(traj, settle)
    got = convert.read_trajectory(msg, NAMES, "reference_trajectory")
    assert np.max(np.abs(got.positions - core400.y)) == 0.0
    assert np.max(np.abs(core400.y - default.y)) > 1e-4  # the gain changes the reference


def test_a_value_of_another_type_is_refused_naming_the_parameter(probe):
    pre = PreshaperNode(context=probe.context)
    r = pre.set_parameters([Parameter("runner.settle_time", value="long")])[0]
    assert not r.successful
    assert "runner.settle_time: expected a number, got 'long'" in r.reason
    r = pre.set_parameters_atomically([Parameter("controller.kv", value=[4.0, 4.0]),
                                       Parameter("controller.kp", value=[True, False])])
    assert not r.successful and "controller.kp: expected a list of numbers" in r.reason
    assert list(pre.get_parameter("controller.kv").value) == list(pre.params.config.controller.kv) \
        != [4.0, 4.0]  # atomic: nothing changed
    assert pre.get_parameter("runner.settle_time").type_ == Parameter.Type.DOUBLE
    pre.destroy_node()


def test_ros2_param_requests_to_the_controller_process(probe, graph, model):
    """What `ros2 param describe / set / get` send, over the services of a controller process."""
    graph.start("controller", ros_args=["-p", "lockstep_timeout:=5"])
    d = _call(probe, "controller", DescribeParameters, "describe_parameters",
              DescribeParameters.Request(names=["controller.kp", "lockstep_timeout", "timing"]))
    assert [x.type for x in d.descriptors] == [T.PARAMETER_DOUBLE_ARRAY, T.PARAMETER_DOUBLE,
                                               T.PARAMETER_STRING]
    assert not any(x.dynamic_typing for x in d.descriptors)
    # `ros2 param set /controller controller.kp "[400, 400]"`: yaml gives an integer array
    value = get_parameter_value("[400, 400]")
    assert value.type == T.PARAMETER_INTEGER_ARRAY
    r = _call(probe, "controller", SetParameters, "set_parameters",
              SetParameters.Request(parameters=[ParameterMsg(name="controller.kp", value=value)]))
    assert r.results[0].successful, r.results[0].reason
    r = _call(probe, "controller", SetParameters, "set_parameters", SetParameters.Request(parameters=[
        ParameterMsg(name="controller.kv", value=get_parameter_value("stiff"))]))
    refused = r.results[0]
    assert not refused.successful and "controller.kv: expected a list, got 'stiff'" in refused.reason
    g = _call(probe, "controller", GetParameters, "get_parameters",
              GetParameters.Request(names=["controller.kp", "lockstep_timeout", "controller.kv"]))
    kp, timeout, kv = g.values
    assert kp.type == T.PARAMETER_DOUBLE_ARRAY and list(kp.double_array_value) == [400.0, 400.0]
    assert timeout.type == T.PARAMETER_DOUBLE and timeout.double_value == 5.0  # `-p ...:=5` at start
    assert kv.type == T.PARAMETER_DOUBLE_ARRAY and tuple(kv.double_array_value) == model.config.controller.kv


def _refusal(graph, key: str, node: str, params_file=None, ros_args=(), timeout: float = 90.0) -> str:
    """Start `node` with these arguments; it must exit with 2 and say why in one line."""
    p = graph.start(node, params_file, ros_args, key=key)
    code = p.wait(timeout=timeout)
    lines = [line for line in graph.log(key).splitlines() if line.strip()]
    assert code == 2, graph.log(key)[-3000:]
    assert len(lines) == 1 and "Traceback" not in lines[0], lines
    return lines[0]


@pytest.mark.parametrize("arg, name, close", [("bogus:=1.0", "bogus", None),
                                              ("kp:=[1.0]", "kp", "controller.kp"),
                                              ("controller.kpp:=[1.0, 1.0]", "controller.kpp",
                                               "controller.kp"),
                                              ("controller:start_tolerence:=0.01", "start_tolerence",
                                               "start_tolerance")])
def test_an_unknown_name_on_the_command_line_is_refused_with_the_close_ones(graph, arg, name, close):
    line = _refusal(graph, "controller", "controller", ros_args=["-p", arg])
    assert f"unknown parameter {name!r} on the command line" in line
    if close is None:
        assert "no known name is close" in line
    else:
        assert "close known names: " in line and close in line.split("close known names: ")[1]


def test_unknown_names_under_the_nodes_own_section_are_refused_and_under_the_wildcard_kept(graph, probe):
    own = graph.out / "own.yaml"
    own.write_text("/**:\n  ros__parameters:\n    profile: optimal\n"  # a planner's name: fine here
                   "/controller:\n  ros__parameters:\n    controller:\n      kpp: [1.0, 1.0]\n")
    line = _refusal(graph, "controller", "controller", params_file=own)
    assert "unknown parameter 'controller.kpp' in" in line and "controller.kp" in line
    assert "'profile'" not in line
    # the launch.sh layout: one /** section with names only some nodes declare
    shared = graph.write_params({"profile": "optimal", "mode_label": "pd", "lockstep_timeout": 5.0})
    graph.start("controller", shared, key="controller2")
    d = _call(probe, "controller", DescribeParameters, "describe_parameters",
              DescribeParameters.Request(names=["lockstep_timeout"]), timeout=90.0)
    assert [x.type for x in d.descriptors] == [T.PARAMETER_DOUBLE]
    assert graph.alive("controller2")


def test_a_params_file_rcl_cannot_parse_is_refused_in_one_line(graph):
    bad = graph.out / "bad.yaml"
    bad.write_text("/**:\n  ros__parameters:\n    [kp]: 1.0\n")
    line = _refusal(graph, "planner", "planner", params_file=bad)
    assert str(bad) in line and "parse" in line


def test_a_config_file_that_is_not_utf8_is_refused_in_one_line(graph):
    cfg = graph.out / "latin1.yaml"
    cfg.write_bytes("arm:\n  name: bras \u00e0 cinq barres\n".encode("latin-1"))
    line = _refusal(graph, "planner", "planner", ros_args=["-p", f"config_file:={cfg}"])
    assert "config_file" in line and str(cfg) in line and "UTF-8" in line
