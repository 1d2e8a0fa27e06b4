"""JointState and JointTrajectory bytes of toc_ros.nodes.wire against rclpy's own serializer."""

import math

import numpy as np
import pytest
from builtin_interfaces.msg import Duration
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from toc_ros.core.errors import InputError
from toc_ros.nodes import convert
from toc_ros.nodes.wire import (
    JointStateDecoder,
    JointStateEncoder,
    TrajectoryEncoder,
    decode_joint_state,
    decode_multiarray,
    decode_trajectory,
    encode_clock,
    trajectory_times,
)

# names of odd lengths and sequences of every size exercise each alignment case of CDR
LAYOUTS = [(["joint1", "joint2"], "", (2, 2, 2)), (["joint1", "joint2"], "", (0, 2, 0)),
           (["a", "bb", "ccc"], "base_link", (3, 0, 1)), ([], "x", (0, 0, 0)), (["j"], "", (1, 1, 0)),
           (["wrist_with_a_long_name"], "tool0", (0, 0, 5))]


def _values(sizes, seed):
    rng = np.random.default_rng(seed)
    return [(rng.normal(size=n) * 10.0 ** rng.integers(-8, 8, size=n)).tolist() for n in sizes]


def _message(names, frame, ns, vals):
    m = convert.joint_state(names, ns, *vals)
    m.header.frame_id = frame
    return m


@pytest.mark.parametrize("names, frame, sizes", LAYOUTS)
def test_encoded_bytes_deserialize_to_the_same_message(names, frame, sizes):
    vals = _values(sizes, len(names))
    data = JointStateEncoder(names, frame)(12_345_678_901, *vals)
    assert deserialize_message(data, JointState) == _message(names, frame, 12_345_678_901, vals)


@pytest.mark.parametrize("names, frame, sizes", LAYOUTS)
def test_rclpy_bytes_decode_to_the_same_values(names, frame, sizes):
    vals = _values(sizes, 7 + len(names))
    d = decode_joint_state(serialize_message(_message(names, frame, 3_000_000_007, vals)))
    assert (d.ns, d.name, d.frame_id) == (3_000_000_007, names, frame)
    assert [list(d.position), list(d.velocity), list(d.effort)] == vals


def test_fast_decoder_agrees_with_the_general_one_on_every_layout():
    dec = JointStateDecoder(["joint1", "joint2"], (0, 2, 0))
    enc = JointStateEncoder(["joint1", "joint2"])
    for vals in ([[], [1.5, -2.5], []], [[1.0, 2.0], [3.0, 4.0], []], [[], [math.nan, math.inf], []]):
        data = enc(5_000_000, *vals)
        assert repr(dec(data)) == repr(decode_joint_state(data))
    swapped = serialize_message(_message(["joint2", "joint1"], "", 9, [[], [1.0, 2.0], []]))
    d = dec(swapped)  # another layout: the general path, names as sent
    assert d.name == ["joint2", "joint1"] and convert.read_joint_state(d, ["joint1", "joint2"], ("velocity",),
                                                                         "x")[0].tolist() == [2.0, 1.0]


def test_bytes_that_are_not_a_joint_state_are_refused_naming_the_topic():
    data = JointStateEncoder(["joint1", "joint2"])(1, [0.0, 0.0])
    for bad in (data[:20], data[:4] + b"\xff" * 40):
        with pytest.raises(InputError, match=r"joint_commands: not a serialized sensor_msgs/JointState"):
            JointStateDecoder(["joint1", "joint2"])(bad, "joint_commands")
    big_endian = b"\x00\x00\x00\x00" + b"\x00" * 8
    with pytest.raises(InputError, match=r"joint_states: not a serialized"):
        decode_joint_state(big_endian)


def test_clock_bytes_deserialize_to_the_time():
    from rosgraph_msgs.msg import Clock

    for ns in (0, 1_000_000, 3_999_999_999, 86_400 * 10**9 + 7):
        c = deserialize_message(encode_clock(ns), Clock).clock
        assert c.sec * 10**9 + c.nanosec == ns


@pytest.mark.parametrize("names, sizes", [
    (["joint1", "joint2"], ((2, 2, 0, 2), (2, 2, 0, 0), (2, 0, 0, 0), (0, 0, 2, 2))),
    (["a", "bb", "ccc"], ((3, 0, 3, 0), (0, 0, 0, 0), (1, 3, 0, 2))),
    (["wrist_with_a_long_name"], ((1, 1, 1, 1),)), ([], ())])
def test_trajectory_bytes_deserialize_to_the_message_built_field_by_field(names, sizes):
    since_ns, ns = 1_234_567_891, 9_876_543_210
    points = [_values(point, seed) for seed, point in enumerate(sizes)]
    expected = JointTrajectory(joint_names=names)
    expected.header.stamp.sec, expected.header.stamp.nanosec = 9, 876_543_210
    since = Duration(sec=1, nanosec=234_567_891)
    for p in points:
        expected.points.append(JointTrajectoryPoint(positions=p[0], velocities=p[1], accelerations=p[2],
                                                    effort=p[3], time_from_start=since))
    data = TrajectoryEncoder(names, sizes)(ns, since_ns, points)
    assert deserialize_message(data, JointTrajectory) == expected


def test_trajectory_encoder_refuses_a_sequence_of_another_size():
    encode = TrajectoryEncoder(["joint1"], ((1, 0, 0, 0),))
    with pytest.raises(ValueError, match="a sequence of 2 values where the layout has 1"):
        encode(0, 0, [([1.0, 2.0], (), (), ())])


@pytest.mark.parametrize("mode", ["velocity", "torque"])
def test_controller_state_bytes_hold_each_quantity_where_the_layout_says(mode):
    w = convert.ControllerStateWriter(["joint1", "joint2"], mode)
    msg = deserialize_message(w(9_000_000, 0.002, [1.0, 2.0], [0.5, 0.6], [3.0, 4.0], np.array([0.9, 2.1]),
                                [0.1, 0.2], np.array([5.0, 6.0]), np.array([True, False])), JointTrajectory)
    ref, fb, err, out = msg.points
    assert msg.joint_names == ["joint1", "joint2"] and len(msg.points) == 4
    assert [list(ref.positions), list(ref.velocities), list(ref.effort)] == [[1.0, 2.0], [0.5, 0.6],
                                                                             [3.0, 4.0]]
    assert (list(fb.positions), list(fb.velocities)) == ([0.9, 2.1], [0.1, 0.2])
    assert np.allclose(list(err.positions), [0.1, -0.1], rtol=0, atol=1e-15)  # y - encoder
    command = out.velocities if mode == "velocity" else out.effort
    assert list(command) == [5.0, 6.0] and list(out.accelerations) == [1.0, 0.0]
    assert len(out.effort if mode == "velocity" else out.velocities) == 0
    assert all(p.time_from_start == Duration(sec=0, nanosec=2_000_000) for p in msg.points)


def test_controller_state_times_read_from_the_bytes_as_from_the_message():
    w = convert.ControllerStateWriter(["joint1", "joint2"], "velocity")
    one = np.array([0.1, -0.2])
    for t_since, ns in ((0.0, 5_000_000), (1.234, 9_876_543_210), (0.001, 10**9)):
        data = w(ns, t_since, one, one, one, one, one, one, np.array([False, True]))
        since_ns, stamp_ns = convert.read_controller_state(deserialize_message(data, JointTrajectory))[:2]
        assert trajectory_times(data) == (since_ns, stamp_ns) == (round(t_since * 1e9), ns)
    with pytest.raises(InputError, match=r"controller_state: .*JointTrajectory with a point"):
        trajectory_times(serialize_message(JointTrajectory(joint_names=["joint1"])))


def test_plant_records_read_from_the_bytes_as_from_the_message():
    rec = convert.PlantRecord(["joint1", "joint2"], 3)
    rng = np.random.default_rng(3)
    for k in range(3):
        rec.add(k * 1_000_000, k * 1_000_000 - 1_000_000, *rng.normal(size=(3, 2)), rng.random(2) > 0.5,
                tuple(rng.normal(size=2)))
    msg = rec.take()
    from_msg = convert.read_record(msg, ["joint1", "joint2"])
    from_bytes = convert.read_record(serialize_message(msg), ["joint1", "joint2"])
    assert from_bytes.shape == (3, 12) and np.array_equal(from_bytes, from_msg)
    with pytest.raises(InputError, match=r"plant_state: layout: expected the columns"):
        convert.read_record(serialize_message(msg), ["joint2", "joint1"])
    d = decode_multiarray(serialize_message(msg))
    assert [x[0].split(",")[0] for x in d.dims] == ["sample", "stamp_ns"] and d.data_offset == 0


def _padding(data: bytes) -> list[int]:
    """Byte offsets of the CDR padding of a serialized JointState, found by walking its layout
    (each primitive aligned to its size from the end of the 4-byte header)."""
    pads, off = [], 4

    def align(n):
        nonlocal off
        while (off - 4) % n:
            pads.append(off)
            off += 1

    def u32():
        nonlocal off
        align(4)
        off += 4
        return int.from_bytes(data[off - 4:off], "little")

    def string():
        nonlocal off
        n = u32()
        off += n

    u32(), u32(), string()  # stamp, frame_id
    for _ in range(u32()):
        string()
    for _ in range(3):
        n = u32()
        if n:
            align(8)
            off += 8 * n
    assert off <= len(data)  # (rclpy's buffer may hold bytes after the last field: counted as padding)
    return pads + list(range(off, len(data)))


@pytest.mark.parametrize("fill", [0xAA, 0xFF, 0x01])
@pytest.mark.parametrize("sizes", [(2, 2, 2), (0, 2, 0), (0, 0, 2)])
def test_fast_decoder_reads_bytes_with_nonzero_padding_as_rclpy_does(monkeypatch, fill, sizes):
    names = ["joint1", "joint2"]
    vals = _values(sizes, fill)
    data = bytearray(serialize_message(_message(names, "", 1_234_567_891, vals)))
    pads = _padding(bytes(data))
    assert len(pads) >= 4  # after the frame_id, after each name, before the doubles
    for i in pads:
        data[i] = fill
    data = bytes(data)
    expected = deserialize_message(data, JointState)
    import toc_ros.nodes.wire as wire

    def general(*args):
        raise AssertionError("padding sent the bytes to the general decoder")

    monkeypatch.setattr(wire, "decode_joint_state", general)
    d = JointStateDecoder(names, sizes)(data)
    assert d.ns == expected.header.stamp.sec * 10**9 + expected.header.stamp.nanosec
    assert d.name == list(expected.name) and d.frame_id == expected.header.frame_id
    assert [list(d.position), list(d.velocity), list(d.effort)] == \
        [list(expected.position), list(expected.velocity), list(expected.effort)] == vals


def test_encapsulation_options_bytes_are_not_read():
    data = JointStateEncoder(["joint1", "joint2"])(7, [1.0, 2.0], [3.0, 4.0], [5.0, 6.0])
    other = data[:2] + b"\x00\x03" + data[4:]  # options: end padding count (XCDR), no meaning here
    assert repr(JointStateDecoder(["joint1", "joint2"])(other)) == repr(decode_joint_state(data))
    assert repr(decode_joint_state(other)) == repr(decode_joint_state(data))


def _trajectory(names, frame, sizes, seed=0):
    """A JointTrajectory whose point i has sizes[i] = (positions, velocities, accelerations,
    effort) values, at times 0.001 i + 1e-9 i (a sec and a nanosec part)."""
    msg = JointTrajectory(joint_names=names)
    msg.header.frame_id = frame
    msg.header.stamp.sec, msg.header.stamp.nanosec = 12, 345_678_901
    for i, point in enumerate(sizes):
        v = _values(point, seed + i)
        ns = 1_000_001 * i + 2_000_000_000 * (i % 3)
        since = Duration(sec=ns // 10**9, nanosec=ns % 10**9)
        msg.points.append(JointTrajectoryPoint(positions=v[0], velocities=v[1], accelerations=v[2],
                                               effort=v[3], time_from_start=since))
    return msg


def _ns(t) -> int:
    return t.sec * 10**9 + t.nanosec


def _same_content(d, msg) -> bool:
    return (d.ns == _ns(msg.header.stamp) and d.frame_id == msg.header.frame_id
            and d.joint_names == list(msg.joint_names)
            and all([list(map(float, v)) for v in d.fields[f]] == [list(getattr(p, f)) for p in msg.points]
                    for f in ("positions", "velocities", "accelerations", "effort"))
            and list(d.t_ns) == [_ns(p.time_from_start) for p in msg.points])


# names and frame ids of odd lengths put the first point at either alignment of its doubles
@pytest.mark.parametrize("names, frame", [(["joint1", "joint2"], ""), (["a", "bb", "ccc"], "base_link"),
                                          (["j"], "x"), (["shoulder_pan_joint"] * 6, "tool0")])
@pytest.mark.parametrize("points", [1, 2, 5])
def test_uniform_trajectory_bytes_are_read_as_arrays_with_rclpys_values(names, frame, points):
    msg = _trajectory(names, frame, [(len(names),) * 4] * points, seed=points)
    d = decode_trajectory(serialize_message(msg))
    assert all(isinstance(v, np.ndarray) and v.shape == (points, len(names)) for v in d.fields.values())
    assert _same_content(d, msg)


@pytest.mark.parametrize("sizes", [((2, 2, 0, 2), (2, 2, 2, 2)), ((2, 2, 2, 2), (2, 2, 2, 2), (2, 1, 2, 2)),
                                   ((0, 0, 0, 0), (0, 0, 0, 0))])
def test_trajectory_bytes_with_points_of_other_sizes_are_read_point_by_point(sizes):
    msg = _trajectory(["joint1", "joint2"], "", sizes)
    d = decode_trajectory(serialize_message(msg))
    assert all(isinstance(v, list) for v in d.fields.values())
    assert _same_content(d, msg)


def _meaningless(data: bytes, msg_type) -> list[int]:
    """Offsets of the bytes whose value rclpy's deserializer ignores (padding), found by
    changing each byte in turn."""
    original = deserialize_message(data, msg_type)
    found = []
    for i in range(4, len(data)):
        other = bytearray(data)
        other[i] ^= 0xFF
        try:
            if deserialize_message(bytes(other), msg_type) == original:
                found.append(i)
        except Exception:
            pass
    return found


@pytest.mark.parametrize("fill", [0xAA, 0x01])
def test_trajectory_padding_of_any_value_is_not_read(fill):
    msg = _trajectory(["a", "bb", "ccc"], "base_link", [(3, 3, 3, 3)] * 4)
    data = bytearray(serialize_message(msg))
    pads = _meaningless(bytes(data), JointTrajectory)
    assert len(pads) >= 4 * 4  # 4 bytes before the doubles of each field of the points after the first
    for i in pads:
        data[i] = fill
    d = decode_trajectory(bytes(data))
    assert isinstance(d.fields["positions"], np.ndarray)  # still the array path
    assert _same_content(d, deserialize_message(bytes(data), JointTrajectory)) and _same_content(d, msg)


def test_bytes_that_are_not_a_trajectory_are_refused_naming_the_topic():
    data = serialize_message(_trajectory(["joint1", "joint2"], "", [(2, 2, 2, 2)] * 3))
    for bad in (data[:40], data[:-30], b"\x00\x01\x00\x00" + b"\xff" * 40):
        with pytest.raises(InputError, match="reference_trajectory: not a serialized "
                                             "trajectory_msgs/JointTrajectory"):
            decode_trajectory(bad, "reference_trajectory")


def test_big_endian_trajectory_bytes_are_read_through_rclpy():
    import struct

    # a JointTrajectory in big-endian CDR, written by hand: stamp 3 s 5 ns, frame "f", one
    # joint "j1", one point with positions (1.5, -2.5), no other values, at 7 s 9 ns
    body = (struct.pack(">iI", 3, 5) + struct.pack(">I", 2) + b"f\x00" + b"\x00" * 2
            + struct.pack(">I", 1) + struct.pack(">I", 3) + b"j1\x00" + b"\x00"
            + struct.pack(">I", 1) + struct.pack(">I", 2) + b"\x00" * 4 + struct.pack(">2d", 1.5, -2.5)
            + struct.pack(">3I", 0, 0, 0) + struct.pack(">iI", 7, 9))
    d = decode_trajectory(b"\x00\x00\x00\x00" + body)
    assert (d.ns, d.frame_id, d.joint_names) == (3_000_000_005, "f", ["j1"])
    assert d.fields == {"positions": [(1.5, -2.5)], "velocities": [()], "accelerations": [()], "effort": [()]}
    assert list(d.t_ns) == [7_000_000_009]
    with pytest.raises(InputError, match="planned_trajectory: not a serialized "
                                         "trajectory_msgs/JointTrajectory"):
        decode_trajectory(b"\x00\x00\x00\x00" + body[:30], "planned_trajectory")
