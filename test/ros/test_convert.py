"""Messages <-> arrays: exact round trips, and every malformed trajectory refused naming the field;
with the config, the motion checks (the count of points before any point is read)."""

import math
from types import SimpleNamespace

import numpy as np
import pytest
from builtin_interfaces.msg import Duration
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from toc_ros.core.errors import InputError
from toc_ros.core.planner import plan
from toc_ros.nodes import convert

NAMES = ["joint1", "joint2"]


@pytest.fixture(scope="module")
def trajectory(model):
    return plan(model, grid_points=300).trajectory


def test_plan_round_trip_is_exact(trajectory):
    msg = convert.trajectory_to_msg(trajectory)
    back = convert.msg_to_trajectory(msg, NAMES)
    for f in ("theta", "theta_dot", "theta_ddot", "torque"):
        assert np.array_equal(getattr(back, f), getattr(trajectory, f)), f
    # times go through integer ns: within one rounding of k ms
    assert np.max(np.abs(back.t - trajectory.t)) < 1e-15 * len(trajectory)
    assert back.duration == pytest.approx(trajectory.duration, abs=1e-12)


def test_permuted_joint_names_are_put_in_configured_order(trajectory):
    msg = convert.trajectory_to_msg(trajectory)
    msg.joint_names = ["joint2", "joint1"]
    for p in msg.points:
        p.positions = [p.positions[1], p.positions[0]]
    back = convert.read_trajectory(msg, NAMES, "planned_trajectory")
    assert np.array_equal(back.positions, trajectory.theta)
    assert np.array_equal(back.velocities[:, 0], trajectory.theta_dot[:, 1])  # not swapped back


def _bad(trajectory, edit):
    msg = convert.trajectory_to_msg(trajectory)
    edit(msg)
    return msg


def _set_time(msg, k, seconds):
    msg.points[k].time_from_start = Duration(sec=int(seconds), nanosec=int(round((seconds % 1) * 1e9)))


@pytest.mark.parametrize("edit, match", [
    (lambda m: setattr(m, "joint_names", ["joint1", "elbow"]), r"joint_names: .*unknown \['elbow'\]"),
    (lambda m: setattr(m, "joint_names", ["joint1"]), r"joint_names: .*missing \['joint2'\]"),
    (lambda m: setattr(m, "points", []), r"points: expected at least 2 points, got 0"),
    (lambda m: setattr(m.points[3], "positions", [0.1]), r"points\[3\]\.positions: expected 2 values"),
    (lambda m: setattr(m.points[4], "effort", []), r"points\[4\]\.effort: expected 2 values .*got 0"),
    (lambda m: setattr(m.points[5], "velocities", [math.nan, 0.0]), r"points\[5\]\.velocities: non-finite"),
    (lambda m: setattr(m.points[6], "accelerations", [math.inf, 0.0]),
     r"points\[6\]\.accelerations: non-finite"),
    (lambda m: _set_time(m, 7, 0.005), r"points\[7\]\.time_from_start: expected a time after points\[6\]"),
    (lambda m: _set_time(m, 2, 0.001), r"points\[2\]\.time_from_start: .*increase strictly"),
])
@pytest.mark.parametrize("form", [lambda m: m, serialize_message], ids=["message", "bytes"])
def test_malformed_trajectory_is_refused_naming_the_field(trajectory, edit, match, form):
    with pytest.raises(InputError, match=match):
        convert.msg_to_trajectory(form(_bad(trajectory, edit)), NAMES, "planned_trajectory")


def test_trajectory_bytes_read_as_the_message_does(trajectory, model):
    msg = convert.trajectory_to_msg(trajectory, stamp_ns=1_700_000_000_123_456_789)
    msg.joint_names = ["joint2", "joint1"]  # (the columns are put back in the configured order)
    a = convert.read_trajectory(msg, NAMES, "planned_trajectory", model.config)
    b = convert.read_trajectory(serialize_message(msg), NAMES, "planned_trajectory", model.config)
    assert b.stamp_ns == a.stamp_ns == 1_700_000_000_123_456_789
    for f in ("t", "positions", "velocities", "accelerations", "effort"):
        assert np.array_equal(getattr(a, f), getattr(b, f)), f


def test_with_the_config_the_plan_passes_the_motion_checks(trajectory, model):
    back = convert.msg_to_trajectory(convert.trajectory_to_msg(trajectory), NAMES, "planned_trajectory",
                                     model.config)
    assert np.array_equal(back.theta, trajectory.theta)


def test_with_the_config_positions_out_of_range_are_refused_naming_the_senders_field(trajectory, model):
    msg = convert.trajectory_to_msg(trajectory)
    for p in msg.points[5:]:
        p.positions = [1e308, 1e308]
    lo, hi = model.config.arm.joint_min[0], model.config.arm.joint_max[0]
    with pytest.raises(InputError, match=rf"^reference_trajectory: points\[5\]\.positions\[0\]: 1e\+308 rad "
                       rf"is outside joint 1's range \[{lo:g}, {hi:g}\] rad"):
        convert.read_trajectory(msg, NAMES, "reference_trajectory", model.config)
    assert len(convert.read_trajectory(msg, NAMES, "reference_trajectory")) == len(msg.points)  # no limits
    # the joints in the other order: joint 2 is the sender's column 0
    msg = convert.trajectory_to_msg(trajectory)
    msg.joint_names = ["joint2", "joint1"]
    for p in msg.points:
        p.positions = [p.positions[1], p.positions[0]]
        p.velocities = [p.velocities[1], p.velocities[0]]
    msg.points[9].velocities = [-20.0, msg.points[9].velocities[1]]
    with pytest.raises(InputError, match=r"points\[9\]\.velocities\[0\]: -20 rad/s is beyond joint 2's "
                       r"rated"):
        convert.read_trajectory(msg, NAMES, "reference_trajectory", model.config)


class _Points:
    """A points list of `n` entries that fails if any entry is read."""

    def __init__(self, n):
        self.n = n

    def __len__(self):
        return self.n

    def __getitem__(self, k):
        raise AssertionError("a point was read")

    def __iter__(self):
        raise AssertionError("a point was read")


def test_the_count_of_points_is_checked_before_any_point_is_read(model):
    most = model.config.trajectory.max_points
    msg = SimpleNamespace(joint_names=NAMES, points=_Points(10_000_000), header=None)
    with pytest.raises(InputError, match=rf"^planned_trajectory: points: 10000000 points, more than the "
                       rf"{most} allowed \(trajectory\.max_points\)$"):
        convert.msg_to_trajectory(msg, NAMES, "planned_trajectory", model.config)
    with pytest.raises(AssertionError, match="a point was read"):  # within the bound, the points are read
        convert.read_trajectory(SimpleNamespace(joint_names=NAMES, points=_Points(most), header=None), NAMES,
                                "planned_trajectory", model.config)


def test_joint_state_reader_checks_names_sizes_and_values():
    msg = convert.joint_state(NAMES, 5, position=[1.0, 2.0], velocity=[0.5, -0.5])
    pos, vel = convert.read_joint_state(msg, NAMES, ("position", "velocity"), "joint_states")
    assert pos.tolist() == [1.0, 2.0] and vel.tolist() == [0.5, -0.5]
    swapped = convert.joint_state(["joint2", "joint1"], 5, position=[2.0, 1.0])
    assert convert.read_joint_state(swapped, NAMES, ("position",), "x")[0].tolist() == [1.0, 2.0]
    with pytest.raises(InputError, match=r"joint_states: effort: expected 2 values .*got 0"):
        convert.read_joint_state(msg, NAMES, ("effort",), "joint_states")
    nan = JointState(name=NAMES, position=[math.nan, 0.0])
    with pytest.raises(InputError, match=r"joint_commands: position: non-finite"):
        convert.read_joint_state(nan, NAMES, ("position",), "joint_commands")
    assert math.isnan(convert.read_joint_state(nan, NAMES, ("position",), "x", finite=False)[0][0])
    with pytest.raises(InputError, match=r"name: .*unknown \['wrist'\]"):
        convert.read_joint_state(JointState(name=["joint1", "wrist"], position=[0.0, 0.0]), NAMES,
                                 ("position",), "joint_states")


def test_plant_records_read_back():
    batch = convert.PlantRecord(NAMES, 3)
    assert batch.take() is None
    one, no = np.array([1.0, 2.0]), np.array([False, False])
    assert not batch.add(7_000_000, -1, one, 0.1 * one, np.array([5.0, -5.0]), np.array([False, True]),
                         (0.0, 0.0))
    assert not batch.add(7_000_000, -1, one, one, one, no, (0.0, 0.0))  # the same state again
    assert not batch.add(8_000_000, 7_000_000, 2 * one, one, one, no, (0.5, -0.5))
    assert batch.add(9_000_000, 8_000_000, 3 * one, one, one, np.array([True, True]), (1.5, 2.5))  # full
    msg = batch.take()
    assert batch.take() is None
    rows = convert.read_record(msg, NAMES)
    assert rows.shape == (3, 12) and rows[:, 0].tolist() == [7e6, 8e6, 9e6] and rows[2, 1] == 8e6
    assert rows[0, 2:4].tolist() == [1.0, 2.0] and rows[0, 6:8].tolist() == [5.0, -5.0]
    assert rows[0, 8:10].tolist() == [0.0, 1.0] and rows[2, 10:12].tolist() == [1.5, 2.5]
    assert msg.layout.dim[1].label.split(",")[2:4] == ["theta.joint1", "theta.joint2"]
    with pytest.raises(InputError, match=r"plant_state: layout: expected the columns stamp_ns"):
        convert.read_record(msg, ["joint2", "joint1"])
    cs = convert.ControllerStateWriter(NAMES, "velocity")(
        9_000_000, 0.002, [1.0, 2.0], [0.0, 0.0], [3.0, 4.0], [0.9, 2.1], [0.1, 0.1], [5.0, 6.0],
        [True, False])
    cs = deserialize_message(cs, JointTrajectory)
    since, ns, y, pos, vel, cmd, sat = convert.read_controller_state(cs)
    assert (since, ns) == (2_000_000, 9_000_000)
    assert y.tolist() == [1.0, 2.0] and cmd.tolist() == [5.0, 6.0] and sat.tolist() == [True, False]
    assert np.allclose(list(cs.points[2].positions), [0.1, -0.1])  # error = y - encoder


def test_a_refusal_names_its_topic_once():
    exc = InputError("planned_trajectory: points[5].positions[0]: non-finite value")
    assert convert.rejected("planned_trajectory", exc, "keeping the last plan") == (
        "rejected planned_trajectory: points[5].positions[0]: non-finite value; keeping the last plan")
    other = InputError("preshaper: reference positions y at sample 5: non-finite value")
    assert convert.rejected("planned_trajectory", other, "keeping it").startswith(
        "rejected planned_trajectory: preshaper: reference positions")
