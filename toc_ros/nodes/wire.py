"""Messages of the 1 kHz path as serialized bytes: JointState and /clock both ways,
controller_state as the controller writes it, the parts of the record topics
(plant_state, controller_state) the evaluator reads, and whole trajectories (plans and
references, read by the controller, the preshaper and the evaluator).

rclpy's conversion between a JointState object and its serialized form costs about 20 µs
to serialize and 50 µs to deserialize on a 2-core host, more than half of a lock-step round
trip. The message's layout is plain (a stamp, a string, a string sequence, three double
sequences), so the plant and the controller publish bytes (`Publisher.publish(bytes)`) and take bytes
(`raw=True` subscriptions) and convert them here with `struct`. The bytes are the standard
serialization (CDR, little endian: what rmw_fastrtps writes), so every other subscriber
(`ros2 topic echo`, the recorder) sees an ordinary JointState. Bytes in another
encapsulation (big endian, XCDR2) go through rclpy's `deserialize_message`. The evaluator
reads plant_state (100 messages/s) and controller_state the same way: building those
messages as Python objects cost it about a tenth of a core, taken from the lock-step pair.

CDR aligns each primitive to its size, counted from the end of the 4-byte encapsulation
header; padding bytes carry no meaning (a publisher may leave them uninitialised), and no
decoder here reads them.

Examples
--------
>>> encode = JointStateEncoder(["joint1", "joint2"])
>>> st = decode_joint_state(encode(1_500_000, position=[0.1, 0.2]))
>>> st.ns, st.name, st.position, st.velocity
(1500000, ['joint1', 'joint2'], (0.1, 0.2), ())
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

from ..core.errors import InputError

NS = 1_000_000_000
CDR_LE = b"\x00\x01\x00\x00"
_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")


@dataclass(slots=True)
class JointStateData:
    """What a JointState carries, as plain Python values (stamp as integer nanoseconds)."""

    ns: int
    name: list
    position: tuple
    velocity: tuple
    effort: tuple
    frame_id: str = ""


def _pad(offset: int, size: int) -> int:
    return -offset % size


def _strings(values, offset: int) -> bytes:
    """CDR of consecutive strings starting at `offset` (each: uint32 length with the NUL, the
    bytes, NUL; aligned to 4)."""
    out = b""
    for v in values:
        raw = v.encode() + b"\0"
        out += b"\0" * _pad(offset + len(out), 4) + _U32.pack(len(raw)) + raw
    return out


def _double_sequences(sizes, offset: int) -> tuple[str, int]:
    """The struct format of consecutive double sequences of the given sizes starting at
    `offset` (each: uint32 count aligned to 4, then the values aligned to 8), and the offset
    after them."""
    fmt = ""
    for n in sizes:
        fmt += "x" * _pad(offset, 4) + "I"
        offset += _pad(offset, 4) + 4
        if n:
            fmt += "x" * _pad(offset, 8) + f"{n}d"
            offset += _pad(offset, 8) + 8 * n
    return fmt, offset


class JointStateEncoder:
    """Callable (ns, position, velocity, effort) -> the serialized JointState, for fixed joint
    names; the part between the stamp and the first double sequence is built once."""

    def __init__(self, joint_names, frame_id: str = ""):
        names = list(joint_names)
        head = _strings([frame_id], 8)
        head += b"\0" * _pad(8 + len(head), 4) + _U32.pack(len(names))
        self._middle = head + _strings(names, 8 + len(head))
        self._start = 8 + len(self._middle)  # offset of the position count
        self._tails = {}

    def _tail(self, sizes) -> struct.Struct:
        """The packer of the three double sequences of the given sizes (count, padding, values)."""
        return self._tails.setdefault(sizes, struct.Struct("<" + _double_sequences(sizes, self._start)[0]))

    def __call__(self, ns: int, position=(), velocity=(), effort=()) -> bytes:
        p, v, e = (_floats(x) for x in (position, velocity, effort))
        sizes = (len(p), len(v), len(e))
        tail = self._tails.get(sizes) or self._tail(sizes)
        return b"".join((CDR_LE, _STAMP.pack(*divmod(int(ns), NS)), self._middle,
                         tail.pack(sizes[0], *p, sizes[1], *v, sizes[2], *e)))


class TrajectoryEncoder:
    """Callable (ns, since_ns, points) -> the serialized trajectory_msgs/JointTrajectory of fixed
    joint names whose points have sequences of fixed sizes, every point's time_from_start
    `since_ns`: what the controller publishes as controller_state, on its loop's thread
    (as a message object it costs about 11 µs to fill and 16 µs more for rclpy to serialize
    at publication; these bytes, about 11 µs in all).

    sizes : per point, the sizes of (positions, velocities, accelerations, effort)
    points : per point, those four sequences of floats
    """

    def __init__(self, joint_names, sizes):
        names = list(joint_names)
        head = _strings([""], 8)  # frame_id, after the stamp
        head += b"\0" * _pad(8 + len(head), 4) + _U32.pack(len(names))
        head += _strings(names, 8 + len(head))
        head += b"\0" * _pad(8 + len(head), 4) + _U32.pack(len(sizes))
        self._head, self.sizes = head, tuple(tuple(int(n) for n in point) for point in sizes)
        fmt, off = "<", 8 + len(head)
        for point in self.sizes:
            sequences, off = _double_sequences(point, off)
            fmt += sequences + "x" * _pad(off, 4) + "iI"  # time_from_start
            off += _pad(off, 4) + 8
        self._body = struct.Struct(fmt)

    def __call__(self, ns: int, since_ns: int, points) -> bytes:
        since = divmod(int(since_ns), NS)
        args = []
        for point, sizes in zip(points, self.sizes, strict=True):
            for v, n in zip(point, sizes, strict=True):
                v = _floats(v)
                if len(v) != n:
                    raise ValueError(f"TrajectoryEncoder: a sequence of {len(v)} values where the layout "
                                     f"has {n}")
                args.append(n)
                args.extend(v)
            args.extend(since)
        return b"".join((CDR_LE, _STAMP.pack(*divmod(int(ns), NS)), self._head, self._body.pack(*args)))


class JointStateDecoder:
    """Callable bytes -> JointStateData, fast for the layout of one encoder (same joint names,
    empty frame_id, the given sequence sizes, any padding bytes); anything else goes through
    `decode_joint_state`, so what it returns does not depend on the layout."""

    def __init__(self, joint_names, sizes=(2, 2, 2)):
        enc = JointStateEncoder(joint_names)
        self._names, self._sizes = list(joint_names), tuple(sizes)
        self._end = 4 + enc._start
        # the bytes between the stamp and the first count that carry meaning (string lengths,
        # characters, the name count), as (start, stop, bytes): the padding between them is not read
        self._fixed = _meaningful(enc._middle, 12, [""] + self._names)
        self._tail = enc._tail(self._sizes)
        a, b, _ = self._sizes
        self._cuts = (1, 1 + a, 2 + a, 2 + a + b, 3 + a + b)  # where counts and values lie

    def __call__(self, data: bytes, where: str = "joint_states") -> JointStateData:
        end = self._end
        if data[:2] == CDR_LE[:2] and len(data) >= end + self._tail.size \
                and all(data[i:j] == b for i, j, b in self._fixed):
            v = self._tail.unpack_from(data, end)
            i1, i2, i3, i4, i5 = self._cuts
            if (v[0], v[i2], v[i4]) == self._sizes:
                sec, nanosec = _STAMP.unpack_from(data, 4)
                return JointStateData(sec * NS + nanosec, self._names, v[i1:i2], v[i3:i4], v[i5:])
        return decode_joint_state(data, where)


def _meaningful(middle: bytes, start: int, strings) -> list:
    """(start, stop, bytes) of the non-padding runs of `middle` (which begins at byte `start` of
    the message, header included): the frame_id, the name count, each name; adjacent runs merged."""
    runs, off = [], start
    pieces = [("s", strings[0]), ("n", len(strings) - 1)] + [("s", x) for x in strings[1:]]
    for kind, v in pieces:
        off += _pad(off - 4, 4)
        raw = _U32.pack(v) if kind == "n" else _U32.pack(len(v.encode()) + 1) + v.encode() + b"\0"
        if runs and runs[-1][1] == off:
            runs[-1] = (runs[-1][0], off + len(raw), runs[-1][2] + raw)
        else:
            runs.append((off, off + len(raw), raw))
        off += len(raw)
    assert off == start + len(middle) and all(middle[i - start:j - start] == b for i, j, b in runs)
    return runs


def trajectory_head(data: bytes, where: str = "controller_state") -> tuple[int, int, tuple]:
    """(time_from_start of the first point, header stamp, both in ns; the first point's
    positions) of a serialized trajectory_msgs/JointTrajectory with at least one point: what the
    evaluator needs of each controller_state message, without building its four points as
    Python objects."""
    def read(r: _Reader) -> tuple[int, int, tuple]:
        ns, _ = r.header()
        for _ in range(r.u32()):  # joint_names
            r.string()
        if r.u32() < 1:
            raise ValueError("no points")
        positions = r.doubles()
        for _ in range(3):  # velocities, accelerations, effort
            r.doubles()
        return r.stamp(), ns, positions

    return _parse(data, where, "trajectory_msgs/JointTrajectory with a point", read)


def trajectory_times(data: bytes, where: str = "controller_state") -> tuple[int, int]:
    """(time_from_start of the first point, header stamp) in ns (`trajectory_head`)."""
    return trajectory_head(data, where)[:2]


TRAJECTORY_FIELDS = ("positions", "velocities", "accelerations", "effort")


@dataclass(slots=True)
class TrajectoryData:
    """What a trajectory_msgs/JointTrajectory carries: the header's stamp (ns) and frame_id,
    the joint names, per point field (TRAJECTORY_FIELDS) the points' values, and each point's
    time_from_start (ns). A field is an (m, k) float array when every point has k values of
    it, else a list of m tuples (for the reader to name the point that differs)."""

    ns: int
    frame_id: str
    joint_names: list
    fields: dict
    t_ns: object  # (m,) int64


def decode_trajectory(data: bytes, where: str = "reference_trajectory") -> TrajectoryData:
    """The content of a serialized JointTrajectory, without a Python object per point: where
    every field of every point has one value per joint (what the planner and the preshaper
    publish), the points after the first are read as one numpy view (about 0.2 ms for 1471
    points against 12 ms for rclpy's deserialization); otherwise point by point. Bytes in
    another encapsulation (big endian) go through rclpy's deserialization."""
    import numpy as np

    if data[:2] != CDR_LE[:2]:
        from trajectory_msgs.msg import JointTrajectory

        m = _deserialize(data, where, JointTrajectory)
        return TrajectoryData(to_ns(m.header.stamp), m.header.frame_id, list(m.joint_names),
                              {f: [tuple(getattr(p, f)) for p in m.points] for f in TRAJECTORY_FIELDS},
                              np.array([to_ns(p.time_from_start) for p in m.points], np.int64))

    def read(r: _Reader) -> TrajectoryData:
        ns, frame_id = r.header()
        names = [r.string() for _ in range(r.u32())]
        m = r.u32()
        start = r.off
        k = len(names)
        if m and k:
            first = [r.doubles() for _ in TRAJECTORY_FIELDS]
            t0 = r.stamp()
            rest = _uniform_points(r.data, r.off, m - 1, k) if all(len(v) == k for v in first) else None
            if rest is not None:
                fields = {f: np.vstack([np.array(first[j])[None], rest[j]])
                          for j, f in enumerate(TRAJECTORY_FIELDS)}
                return TrajectoryData(ns, frame_id, names, fields, np.concatenate([[t0], rest[4]]))
        r.off = start
        fields = {f: [] for f in TRAJECTORY_FIELDS}
        t_ns = np.empty(m, np.int64)
        for i in range(m):
            for f in TRAJECTORY_FIELDS:
                fields[f].append(r.doubles())
            t_ns[i] = r.stamp()
        return TrajectoryData(ns, frame_id, names, fields, t_ns)

    return _parse(data, where, "trajectory_msgs/JointTrajectory", read)


def _uniform_points(data: bytes, offset: int, m: int, k: int):
    """The four (m, k) value arrays and the (m,) times (ns) of `m` points from `offset` (8-aligned
    in the payload: the end of a point of k >= 1 values per field) when every field of each has
    k values, else None. Each field is a uint32 count, 4 bytes of padding and k doubles; then
    time_from_start (int32 sec, uint32 nanosec): a point is 40 + 32 k bytes. Padding is not read."""
    import numpy as np

    field = 8 + 8 * k
    stride = 4 * field + 8
    if m == 0:
        empty = np.empty((0, k))
        return empty, empty, empty, empty, np.empty(0, np.int64)
    if len(data) < offset + m * stride:
        return None
    rows = np.frombuffer(data, np.uint8, count=m * stride, offset=offset).reshape(m, stride)
    words = rows.view("<u4")  # (m, stride / 4)
    if not (words[:, [j * field // 4 for j in range(4)]] == k).all():
        return None
    values = [rows[:, j * field + 8:(j + 1) * field].view("<f8") for j in range(4)]
    sec = rows[:, 4 * field:4 * field + 4].view("<i4")[:, 0].astype(np.int64)
    nsec = words[:, (4 * field + 4) // 4].astype(np.int64)
    return (*values, sec * NS + nsec)


@dataclass(slots=True)
class MultiArrayData:
    """What a std_msgs/Float64MultiArray carries: the layout's (label, size, stride) per
    dimension and the data as a numpy array (a view of the bytes)."""

    dims: list
    data_offset: int
    data: object


def decode_multiarray(data: bytes, where: str = "plant_state") -> MultiArrayData:
    """The content of a serialized std_msgs/Float64MultiArray."""
    import numpy as np

    def read(r: _Reader) -> MultiArrayData:
        dims = [(r.string(), r.u32(), r.u32()) for _ in range(r.u32())]
        offset, n = r.u32(), r.u32()
        if n:
            r.off += _pad(r.off - 4, 8)
        return MultiArrayData(dims, offset, np.frombuffer(r.data, "<f8", count=n, offset=r.off))

    return _parse(data, where, "std_msgs/Float64MultiArray", read)


def encode_clock(ns: int) -> bytes:
    """The serialized rosgraph_msgs/Clock of a time in integer nanoseconds."""
    return CDR_LE + _STAMP.pack(*divmod(int(ns), NS))


def _floats(x) -> tuple | list:
    return x.tolist() if hasattr(x, "tolist") else x


class _Reader:
    """Sequential CDR reader over the payload after the encapsulation header."""

    __slots__ = ("data", "off")

    def __init__(self, data: bytes):
        self.data, self.off = data, 4

    def u32(self) -> int:
        self.off += _pad(self.off - 4, 4)
        (v,) = _U32.unpack_from(self.data, self.off)
        self.off += 4
        return v

    def string(self) -> str:
        n = self.u32()
        raw = self.data[self.off:self.off + n]
        if n == 0 or len(raw) != n or raw[-1] != 0:
            raise ValueError(f"string of length {n} at byte {self.off} is not NUL-terminated")
        self.off += n
        return raw[:-1].decode()

    def stamp(self) -> int:
        """A builtin_interfaces Time or Duration (int32 sec, uint32 nanosec), in ns."""
        self.off += _pad(self.off - 4, 4)
        sec, nanosec = _STAMP.unpack_from(self.data, self.off)
        self.off += 8
        return sec * NS + nanosec

    def header(self) -> tuple[int, str]:
        """A std_msgs/Header: (stamp in ns, frame_id)."""
        return self.stamp(), self.string()

    def doubles(self) -> tuple:
        n = self.u32()
        if not n:
            return ()
        self.off += _pad(self.off - 4, 8)
        v = struct.unpack_from(f"<{n}d", self.data, self.off)
        self.off += 8 * n
        return v


def _parse(data: bytes, where: str, what: str, read):
    """`read(_Reader)` over little-endian CDR bytes; InputError naming `where` and the type
    `what` when the bytes are not that."""
    try:
        if data[:2] != CDR_LE[:2]:  # (the two option bytes after it carry no meaning here)
            raise ValueError("not little-endian CDR")
        return read(_Reader(data))
    except (struct.error, ValueError, UnicodeDecodeError) as exc:
        raise InputError(f"{where}: not a serialized {what} ({exc})") from None


def decode_joint_state(data: bytes, where: str = "joint_states") -> JointStateData:
    """The content of a serialized JointState; InputError naming `where` if the bytes are not one."""
    if data[:2] != CDR_LE[:2]:
        return _decode_other(data, where)

    def read(r: _Reader) -> JointStateData:
        ns, frame_id = r.header()
        name = [r.string() for _ in range(r.u32())]
        return JointStateData(ns, name, r.doubles(), r.doubles(), r.doubles(), frame_id)

    return _parse(data, where, "sensor_msgs/JointState", read)


def _deserialize(data: bytes, where: str, msg_type):
    """rclpy's deserialization (bytes in another encapsulation); InputError naming `where`."""
    from rclpy.serialization import deserialize_message

    try:
        return deserialize_message(data, msg_type)
    except Exception as exc:  # rclpy raises its own error types for bad bytes
        package = msg_type.__module__.split(".")[0]
        raise InputError(f"{where}: not a serialized {package}/{msg_type.__name__} ({exc})") from None


def to_ns(t) -> int:
    """Integer nanoseconds of a Time or Duration message."""
    return t.sec * NS + t.nanosec


def _decode_other(data: bytes, where: str) -> JointStateData:
    from sensor_msgs.msg import JointState

    m = _deserialize(data, where, JointState)
    return JointStateData(to_ns(m.header.stamp), list(m.name), tuple(m.position),
                          tuple(m.velocity), tuple(m.effort), m.header.frame_id)
