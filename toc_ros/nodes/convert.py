"""Messages <-> arrays for the node graph, with the checks made at the node boundary.

Every reader validates what it takes (joint names, array sizes, finite values, strictly
increasing time) and raises `InputError` naming the topic and the field, e.g.
``planned_trajectory: points[3].positions: expected 2 values, got 1``; the node logs the
reason, drops the message and keeps its last valid input. Given the config, the trajectory
readers also check the motion against the arm (`core.model.motion_check`: the count of
points before any is converted, joint ranges, rated speed, spacing, assembly).

Point layout of the two trajectories (docs/ros.md):

- planned_trajectory: positions θ_d, velocities θ̇_d, accelerations θ̈_d, effort u_d (the
  rigid-body torque; for a friction-aware plan, `meta["rigid_torque"]`);
- reference_trajectory: positions y (what the PD is fed), velocities θ̇_d, accelerations θ̈_d,
  effort T_d (friction-compensated when that stage is on); the settle time is included.

Times go through integer nanoseconds: k ms is k·10⁶ ns exactly, so sample times survive the
round trip to within one rounding of the division.
"""

from __future__ import annotations

import json
import math
from array import array
from dataclasses import dataclass

import numpy as np
from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from ..core.config import MAX_SAMPLES
from ..core.errors import InputError
from ..core.model.motion_check import check_motion, check_point_count, motion_limits
from ..core.trajectory import Trajectory
from .wire import TRAJECTORY_FIELDS as FIELDS  # the point fields, in their order in the message
from .wire import TrajectoryEncoder, decode_multiarray, decode_trajectory, to_ns

NS = 1_000_000_000


# --------------------------------------------------------------------------------------
# time


def stamp(ns: int) -> Time:
    """builtin_interfaces/Time from integer nanoseconds."""
    ns = int(ns)
    return Time(sec=ns // NS, nanosec=ns % NS)


def seconds_to_ns(t: float) -> int:
    return int(round(float(t) * NS))


def duration(t: float) -> Duration:
    ns = seconds_to_ns(t)
    return Duration(sec=ns // NS, nanosec=ns % NS)


# --------------------------------------------------------------------------------------
# trajectories


def _trajectory_msg(t, columns, joint_names, stamp_ns: int) -> JointTrajectory:
    msg = JointTrajectory()
    msg.header.stamp = stamp(stamp_ns)
    msg.joint_names = list(joint_names)
    cols = [np.ascontiguousarray(c, dtype=float) for c in columns]
    points = []
    for k, tk in enumerate(t):
        p = JointTrajectoryPoint()
        p.positions = array("d", cols[0][k])
        p.velocities = array("d", cols[1][k])
        p.accelerations = array("d", cols[2][k])
        p.effort = array("d", cols[3][k])
        p.time_from_start = duration(tk)
        points.append(p)
    msg.points = points
    return msg


def trajectory_to_msg(traj: Trajectory, stamp_ns: int = 0) -> JointTrajectory:
    """planned_trajectory message of a plan (stamp 0: start when the arm is ready)."""
    u_d = np.asarray(traj.meta.get("rigid_torque", traj.torque), float)
    return _trajectory_msg(traj.t, (traj.theta, traj.theta_dot, traj.theta_ddot, u_d),
                           traj.joint_names, stamp_ns)


@dataclass(frozen=True)
class TrajectoryArrays:
    """A validated JointTrajectory as arrays: t (n,) s; the four point fields (n, 2), in the
    configured joint order."""

    t: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    effort: np.ndarray
    stamp_ns: int

    def __len__(self) -> int:
        return len(self.t)


def rejected(topic: str, exc: Exception, keeping: str) -> str:
    """The log line of a refused `topic` message: the topic once, then the reason."""
    reason = str(exc)
    if reason.startswith(f"{topic}: "):
        reason = reason[len(topic) + 2:]
    return f"rejected {topic}: {reason}; {keeping}"


def read_trajectory(msg, joint_names, where: str, limits=None) -> TrajectoryArrays:
    """Validate a JointTrajectory (a message, or its serialized bytes: `wire.decode_trajectory`)
    against the configured joints; every point must carry all four fields. With `limits` (a
    `Config` or `motion_check.MotionLimits`; what every node passes) the motion is checked too,
    its count of points before any point is checked. Raises InputError naming `where` and the
    field."""
    if isinstance(msg, bytes):
        d = decode_trajectory(msg, where)
        names, stamp_ns, fields, t_ns = d.joint_names, d.ns, d.fields, d.t_ns
        m = len(t_ns)
    else:
        names, points = list(msg.joint_names), msg.points
        m = len(points)
    if limits is not None:
        limits = motion_limits(limits)
        check_point_count(m, limits, where)
    order = _joint_order(names, list(joint_names), f"{where}: joint_names")
    if m < 2:
        raise InputError(f"{where}: points: expected at least 2 points, got {m}")
    if not isinstance(msg, bytes):
        fields = {f: [getattr(p, f) for p in points] for f in FIELDS}
        t_ns = np.array([to_ns(p.time_from_start) for p in points], np.int64)
        stamp_ns = to_ns(msg.header.stamp)
    n_j = len(joint_names)
    cols = {}
    for f in FIELDS:
        v = fields[f]
        if not isinstance(v, np.ndarray):  # one sequence per point: each must have n_j values
            k = next((k for k, x in enumerate(v) if len(x) != n_j), None)
            if k is not None:
                raise InputError(f"{where}: points[{k}].{f}: expected {n_j} values (one per joint), "
                                 f"got {len(v[k])}")
            v = np.array(v, float).reshape(m, n_j)
        bad = ~np.isfinite(v).all(axis=1)
        if bad.any():
            raise InputError(f"{where}: points[{int(np.argmax(bad))}].{f}: non-finite value")
        cols[f] = v[:, order]
    steps = np.diff(t_ns)
    if (steps <= 0).any():
        k = int(np.argmax(steps <= 0)) + 1
        raise InputError(f"{where}: points[{k}].time_from_start: expected a time after "
                         f"points[{k - 1}] ({t_ns[k - 1] / NS:.9g} s), got {t_ns[k] / NS:.9g} s "
                         "(times must increase strictly)")
    t = t_ns / NS
    if limits is not None:
        check_motion(limits, t, cols["positions"], cols["velocities"], where, columns=order)
    return TrajectoryArrays(t, cols["positions"], cols["velocities"], cols["accelerations"],
                            cols["effort"], stamp_ns)


def read_path(msg: JointTrajectory, joint_names, where: str = "path") -> np.ndarray:
    """The waypoints (k, n) rad of a geometric path: the positions of a JointTrajectory's points
    in the configured joint order (the other fields and the times are not read). Raises
    InputError naming `where` and the field: joint names other than the configured ones, fewer
    than 2 points (or more than MAX_SAMPLES), a point without one position per joint, a
    non-finite position."""
    order = _joint_order(list(msg.joint_names), list(joint_names), f"{where}: joint_names")
    points = msg.points
    if not 2 <= len(points) <= MAX_SAMPLES:
        raise InputError(f"{where}: points: expected 2 to {MAX_SAMPLES} waypoints, got {len(points)}")
    n_j = len(joint_names)
    q = np.empty((len(points), n_j))
    for k, p in enumerate(points):
        v = p.positions
        if len(v) != n_j:
            raise InputError(f"{where}: points[{k}].positions: expected {n_j} values (one per joint), "
                             f"got {len(v)}")
        q[k] = v
    bad = ~np.isfinite(q)
    if bad.any():
        k, j = np.argwhere(bad)[0]
        raise InputError(f"{where}: points[{k}].positions[{j}]: non-finite value {float(q[k, j])!r}")
    return q[:, order]


def msg_to_trajectory(msg, joint_names, where: str = "planned_trajectory", limits=None) -> Trajectory:
    """The plan a planned_trajectory message (or its bytes) carries (torque = u_d); `limits` as
    in `read_trajectory`."""
    a = read_trajectory(msg, joint_names, where, limits)
    return Trajectory(a.t, a.positions, a.velocities, a.accelerations, a.effort,
                      joint_names=tuple(joint_names))


def reference_to_msg(reference, acceleration, joint_names, stamp_ns: int = 0) -> JointTrajectory:
    """reference_trajectory message of a preshaper `Reference`; `acceleration` (n, 2) is θ̈_d of
    the settle-extended nominal."""
    return _trajectory_msg(reference.t, (reference.y, reference.theta_dot_d, acceleration, reference.T_d),
                           joint_names, stamp_ns)


def _joint_order(got: list, want: list, where: str) -> list[int]:
    """Column indices that put the message's joints in the configured order."""
    unknown = [n for n in got if n not in want]
    missing = [n for n in want if n not in got]
    if unknown or missing or len(got) != len(want):
        parts = []
        if unknown:
            parts.append(f"unknown {unknown}")
        if missing:
            parts.append(f"missing {missing}")
        if not parts:
            parts.append(f"duplicates in {got}")
        raise InputError(f"{where}: expected the joints {want}, got {got} ({', '.join(parts)})")
    return [got.index(n) for n in want]


# --------------------------------------------------------------------------------------
# joint states and commands


def joint_state(joint_names, ns: int, position=(), velocity=(), effort=()) -> JointState:
    msg = JointState()
    msg.header.stamp = stamp(ns)
    msg.name = list(joint_names)
    msg.position = array("d", position)
    msg.velocity = array("d", velocity)
    msg.effort = array("d", effort)
    return msg


def read_joint_state(msg, joint_names, fields, where: str, finite: bool = True) -> tuple[np.ndarray, ...]:
    """The requested fields ("position", "velocity", "effort") of a JointState (or of the
    `wire.JointStateData` of one) as (2,) arrays in the configured joint order; raises
    InputError naming the field (non-finite values too, unless `finite` is False)."""
    names = list(msg.name)
    order = None if names == joint_names else _joint_order(names, list(joint_names), f"{where}: name")
    out = []
    for f in fields:
        v = getattr(msg, f)
        if len(v) != len(joint_names):
            raise InputError(f"{where}: {f}: expected {len(joint_names)} values (one per joint), "
                             f"got {len(v)}")
        if finite and not all(map(math.isfinite, v)):
            raise InputError(f"{where}: {f}: non-finite value {list(v)}")
        v = np.array(v, float)
        out.append(v if order is None else v[order])
    return tuple(out)


# --------------------------------------------------------------------------------------
# per-tick records of the plant and the controller (JointTrajectory, documented points)


QUANTITIES = ("theta", "theta_dot", "torque", "driver_limit", "command")


def record_columns(joint_names) -> list[str]:
    """Column names of a plant_state row."""
    return ["stamp_ns", "command_stamp_ns"] + [f"{q}.{n}" for q in QUANTITIES for n in joint_names]


class PlantRecord:
    """plant_state: the simulator's record for the evaluator, `size` samples per message.

    A std_msgs/Float64MultiArray of shape (samples, columns); `layout.dim[1].label` lists
    the columns: stamp_ns (the sample's time), command_stamp_ns (stamp of the command applied
    over the period that ended at the sample, i.e. of the state it answered; -1 before the
    first), then per joint theta, theta_dot (true state, rad, rad/s), torque (motor torque
    averaged over that period, N m), driver_limit (1 where a driver limit acted in it) and
    command (the command applied in it: the controller's, or the last valid one the plant
    held instead of a refused one). Nanoseconds are exact in float64 up to 104 days.
    """

    def __init__(self, joint_names, size: int):
        self.columns = record_columns(joint_names)
        self.size = int(size)
        self.rows: list[list[float]] = []
        self.last_ns = None

    def add(self, ns: int, command_ns: int, theta, theta_dot, torque, saturated, command) -> bool:
        """Add a sample (a state sent again is not added again); True when the batch is full."""
        if ns == self.last_ns:
            return False
        self.last_ns = ns
        self.rows.append([float(ns), float(command_ns), *theta.tolist(), *theta_dot.tolist(),
                          *torque.tolist(), *(1.0 if x else 0.0 for x in saturated), *command])
        return len(self.rows) >= self.size

    def take(self) -> Float64MultiArray | None:
        """The message of the samples so far (None if there are none); starts a new batch."""
        if not self.rows:
            return None
        n, m = len(self.rows), len(self.columns)
        msg = Float64MultiArray()
        msg.layout.dim = [MultiArrayDimension(label="sample", size=n, stride=n * m),
                          MultiArrayDimension(label=",".join(self.columns), size=m, stride=m)]
        msg.data = array("d", [v for row in self.rows for v in row])
        self.rows = []
        return msg


def read_record(msg, joint_names, where: str = "plant_state") -> np.ndarray:
    """The (samples, columns) array of a plant_state message (a Float64MultiArray, or its
    bytes); InputError when its columns are not `record_columns(joint_names)`."""
    if isinstance(msg, bytes):
        m = decode_multiarray(msg, where)
        dims, data = m.dims, m.data
    else:
        dims = [(d.label, d.size, d.stride) for d in msg.layout.dim]
        data = np.asarray(msg.data, float)
    want = record_columns(joint_names)
    if len(dims) != 2 or dims[1][0].split(",") != want:
        got = dims[1][0] if len(dims) == 2 else f"{len(dims)} dimensions"
        raise InputError(f"{where}: layout: expected the columns {','.join(want)}, got {got}")
    (_, rows, _), (_, cols, _) = dims
    if data.size != rows * cols:
        raise InputError(f"{where}: data: expected {rows} x {cols} values, got {data.size}")
    return data.reshape(rows, cols)


class ControllerStateWriter:
    """controller_state, laid out like control_msgs/JointTrajectoryControllerState: points
    [reference (positions y, velocities θ̇_d, effort T_d), feedback (positions encoder,
    velocities driver estimate), error (positions y − encoder), output (velocities: velocity
    command, or effort: torque command; accelerations 1.0 where the command limit clipped)];
    every time_from_start is the time since the reference started. Returns the serialized
    trajectory_msgs/JointTrajectory (`wire.TrajectoryEncoder`), which a publisher sends as it is."""

    def __init__(self, joint_names, mode: str):
        n = len(joint_names)
        self.velocity = mode == "velocity"
        out = (0, n, n, 0) if self.velocity else (0, 0, n, n)
        self.encode = TrajectoryEncoder(joint_names, ((n, n, 0, n), (n, n, 0, 0), (n, 0, 0, 0), out))

    def __call__(self, ns: int, t_since_start: float, y, theta_dot_d, T_d, position, velocity, command,
                 saturated) -> bytes:
        limited = [1.0 if x else 0.0 for x in saturated]
        out = ((), command, limited, ()) if self.velocity else ((), (), limited, command)
        return self.encode(ns, seconds_to_ns(t_since_start),
                           ((y, theta_dot_d, (), T_d), (position, velocity, (), ()),
                            (np.subtract(y, position), (), (), ()), out))


def read_controller_state(msg: JointTrajectory):
    """(tick index from time_from_start, ns, y, encoder position, velocity estimate, command,
    saturated) of a controller_state message; the period is needed for the index, so the
    time since the start is returned in ns instead."""
    ref, fb, _, out = msg.points
    cmd = out.velocities if len(out.velocities) else out.effort
    return (to_ns(ref.time_from_start), to_ns(msg.header.stamp), np.asarray(ref.positions, float),
            np.asarray(fb.positions, float), np.asarray(fb.velocities, float), np.asarray(cmd, float),
            np.asarray(out.accelerations, float) > 0.5)


def diagnostics(stamp, name: str, level, message: str, values: dict) -> DiagnosticArray:
    """A DiagnosticArray holding one toc_ros status; `values` maps keys to strings."""
    msg = DiagnosticArray()
    msg.header.stamp = stamp
    msg.status = [DiagnosticStatus(level=level, name=name, hardware_id="toc_ros", message=message,
                                   values=[KeyValue(key=k, value=v) for k, v in values.items()])]
    return msg


def jitter_values(summary: dict) -> dict:
    """Period statistics (`core.sim.timing.PeriodStats.summary()`) as diagnostic key-values."""
    return {**{k: str(v) for k, v in summary.items()}, "jitter_json": json.dumps(summary)}
