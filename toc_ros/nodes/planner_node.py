"""planner: plans the motion along the configured path, or along a path it is sent, and
publishes it on planned_trajectory.

The time-optimal plan or the equivalent trapezoid, made by `core.sim.nominal.nominal_plan` as
for `toc-ros simulate` (a friction-aware plan needs the config's friction section). A change of a
planning parameter (torque limits, method, grid, friction-aware, profile, config_file) is
planned before it is accepted: an infeasible one is refused with the planner's reason and
the last plan stays published; an accepted one publishes the plan of the configured path
(`start_tolerance` and `plan_on_receipt` act on the next path only). `~/replan`
(std_srvs/Trigger) plans the configured path again and republishes.

`config_file` names a five-bar config (the default, `config/dda.yaml`) or a serial arm's
(`arm.urdf`, e.g. `config/ur5.yaml`); a serial arm's limits come from its file (with the
URDF's defaults), its trajectory's clock is its `planner.sample_period`, and its plan is the
time-optimal one (the trapezoid is a tip-speed profile of the five-bar).

Time parameterisation of a path (`path`, trajectory_msgs/JointTrajectory, positions only: a
geometric path as MoveIt hands it out). Its points are the waypoints of a `JointPath` (a C2
spline by chord length, `core.model.joint_path`) that the arm follows in place of its
configured path (`core.model.model.along_joint_path`; the five-bar's model plans along a
joint-space path as the serial arm's does), planned with the limits, the method, the grid and
friction-awareness the node has, and published on planned_trajectory. Velocities,
accelerations, efforts and times in the message are not read. The path is refused, with the
reason logged and reported on /diagnostics (status `toc_ros/planner`, level WARN, key
`last_reason`), and the last published trajectory stays, for joint names other than the
model's, a point without one finite position per joint, fewer than 2 points, consecutive
points that coincide, a waypoint or the spline between them outside the joint ranges, a
path the planner cannot plan (the core's reason: the joint, the path position, the limit),
the trapezoid profile, or a first point farther than `start_tolerance` (rad, per joint) from
where the arm is: the end of the last trajectory published for a path, or of the last
motion or return the controller reported completed; before either, the configured path's
start. An accepted path is the motion that `repetitions` and `~/repeat` run again (the
return along it reversed); a parameter change or `~/replan` goes back to the configured path.

`~/plan_path` (std_srvs/Trigger) plans the last message received on `path` in the same way
and answers with the outcome: success and the plan's summary, or false and the reason. The
installed interface packages (common_interfaces: std_srvs, nav_msgs, sensor_msgs,
diagnostic_msgs, ...) have no service whose request carries a JointTrajectory, and this
ament_python package generates no interfaces of its own, so the path goes on the topic, as a
MoveIt client publishes it, and the service is the synchronous call on it: with
`plan_on_receipt` false the topic only keeps the path and the service plans it, so that a
client gets the success flag and the reason in the answer.

Repetitions: with `repetitions` N > 1 the planner also plans the return, the same motion along
the reversed path (`core.model.model.reversed_model`), and publishes motion, return, motion, ...
(N motions), each when the controller reports on /diagnostics that it completed the one before.
`~/repeat` (std_srvs/Trigger) runs N more: the return, then the motion, N times.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, replace

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from ..core.config import spec
from ..core.errors import ConfigError, TocError
from ..core.model.joint_path import JointPath, check_start
from ..core.model.model import along_joint_path, build_model, reversed_model
from ..core.model.serial_model import SerialModel, build_serial_model
from ..core.robot_config import RobotConfig
from ..core.sim.nominal import nominal_plan
from . import convert, runtime, topics
from .convert import read_path, rejected, trajectory_to_msg
from .params import NodeParameters


@dataclass(frozen=True)
class PlannerSettings:
    profile: str = spec("optimal", doc="time-optimal plan, or the trapezoidal tip-speed profile "
                        "(paper §6.3)", choices=("optimal", "trapezoid"))
    method: str = spec("ni", doc="planner: phase-plane integration (the paper's) or toppra",
                       choices=("ni", "toppra"))
    grid_points: int = spec(1000, doc="grid intervals along the path", lo=10, hi=100000)
    friction_aware: bool = spec(False, doc="keep u_d + T_f (friction section) within the limits")
    trapezoid_accel: float = spec(8.0, doc="trapezoid: tip acceleration and deceleration",
                                  unit="m/s^2", lo=0.0, lo_open=True, source="paper")
    motion_time: float = spec(0.0, doc="trapezoid: motion time (0: the optimal time)", unit="s", lo=0.0)
    repetitions: int = spec(1, doc="motions to run, each but the first after the return along the "
                            "reversed path (also what ~/repeat adds)", lo=1, hi=100000)
    start_tolerance: float = spec(0.01, doc="largest distance, in any joint, between a path's first "
                                  "point and where the arm is", unit="rad", lo=0.0, hi=10.0)
    plan_on_receipt: bool = spec(True, doc="plan each path message as it arrives (false: keep it "
                                 "for ~/plan_path)")


@dataclass(frozen=True)
class Plan:
    trajectory: object
    motion_time: float
    optimal_time: float
    summary: str
    model: object = None  # the model planned, its config the one planned with


def make_plan(model, config, settings: PlannerSettings) -> Plan:
    """Plan with the node's parameters through `nominal.nominal_plan`, as `toc-ros simulate` does.

    A five-bar is planned with `config` (the node's parameters applied); a serial arm with its
    own config (its limits filled in from the URDF) on its planner's clock."""
    serial = isinstance(model, SerialModel)
    if settings.profile == "trapezoid" and isinstance(model.path, JointPath):
        raise ConfigError("profile: the trapezoid is a tip-speed profile along the five-bar's tip path; "
                          "a joint-space path is planned time-optimally (profile optimal)")
    model = model if serial else replace(model, config=config)
    n = nominal_plan(model, settings.profile, method=settings.method,
                     grid_points=settings.grid_points, friction_aware=settings.friction_aware,
                     trapezoid_accel=settings.trapezoid_accel, motion_time=settings.motion_time or None,
                     period=model.config.planner.sample_period if serial else None)
    t_opt, traj = n.optimal_time, n.trajectory
    if n.profile == "optimal":
        r = n.result
        return Plan(traj, t_opt, t_opt, f"time-optimal {t_opt:.4f} s ({r.method}, {r.grid_points} grid "
                    f"points, {1e3 * r.solve_time_s:.1f} ms)", model)
    return Plan(traj, traj.duration, t_opt, f"trapezoid {traj.duration:.4f} s at "
                f"{settings.trapezoid_accel:g} m/s^2 (optimal {t_opt:.4f} s)", model)


PARAMETERS = dict(sections=("limits",), settings=PlannerSettings, config_file_dynamic=True,
                  serial_configs=True)
STATUS_NAME = "toc_ros/planner"
PATH_SETTINGS = {"start_tolerance", "plan_on_receipt"}


class PlannerNode(runtime.GraphNode):
    def __init__(self, **kwargs):
        super().__init__("planner", **kwargs)
        self._model = None  # (the config it was built from, the model)
        self.params = NodeParameters(self, **PARAMETERS, check=self._check)
        self.pub = self.create_publisher(JointTrajectory, topics.PLANNED, topics.LATCHED)
        self.diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, topics.STATUS)
        self.create_service(Trigger, "~/replan", self._replan)
        self.create_service(Trigger, "~/repeat", self._repeat)
        self.create_service(Trigger, "~/plan_path", self._plan_path_service)
        self.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self._on_diagnostics, topics.STATUS)
        self.create_subscription(JointTrajectory, topics.PATH, self._on_path, topics.PATH_QOS)
        self._return = None  # (the Plan it returns from, the return Plan)
        self._motion = self.params.prepared  # what "motion" publishes: the configured path's or a path's
        self._current = "motion"  # what was published last
        self._published = None  # the Plan published last
        self._at = None  # where the arm is (None: at the configured path's start)
        self._left = self.params.settings.repetitions - 1  # motions still to publish
        self._idle = False  # the controller completed the last published plan and nothing followed
        self._completed = 0  # the controller's count of completed references, as last reported
        self._path_msg = None  # the last message received on path
        self._paths = {"accepted": 0, "rejected": 0}
        self._last_reason = ""
        self.params.on_change(self._on_change)
        self._configured(self.params.prepared)

    def _on_change(self, names: set) -> None:
        if not names <= PATH_SETTINGS:  # (those two act on the next path only)
            self._configured(self.params.prepared)

    def _model_for(self, config):
        if self._model is not None:
            built_from, m = self._model
            if isinstance(config, RobotConfig) and built_from == config:
                return m
            if not isinstance(config, RobotConfig) and isinstance(m.config, type(config)) \
                    and m.config.arm == config.arm and m.config.path == config.path:
                return m
        return build_serial_model(config) if isinstance(config, RobotConfig) else build_model(config)

    def _check(self, config, settings) -> Plan:
        model = self._model_for(config)
        result = make_plan(model, config, settings)
        self._model = (config, model)
        return result

    def _configured(self, p: Plan) -> None:
        """Publish the configured path's plan `p` as the motion."""
        self._motion = p
        self._publish(p)

    def _publish(self, p: Plan, what: str = "motion") -> None:
        self.pub.publish(trajectory_to_msg(p.trajectory))
        self._current, self._idle, self._published = what, False, p
        self.get_logger().info(f"published the {what}, {len(p.trajectory)} points: {p.summary}")
        self._report(DiagnosticStatus.OK, f"published the {what}: {p.summary}")

    def _report(self, level, message: str) -> None:
        values = {"paths_accepted": str(self._paths["accepted"]),
                  "paths_rejected": str(self._paths["rejected"]), "last_reason": self._last_reason,
                  "motion": self._current, "motion_time_s": f"{self._published.motion_time:.9g}"}
        self.diag_pub.publish(convert.diagnostics(self.get_clock().now().to_msg(), STATUS_NAME, level,
                                                  message, values))

    def _position(self):
        """Where the arm is, as the planner knows it (module docstring), (n,) rad."""
        return self.params.prepared.trajectory.theta[0] if self._at is None else self._at

    # ------------------------------------------------------------------ paths

    def _on_path(self, msg: JointTrajectory) -> None:
        self._path_msg = msg
        if self.params.settings.plan_on_receipt:
            self._plan_path(msg)
        else:
            self.get_logger().info(f"received a path of {len(msg.points)} points; ~/plan_path plans it")

    def _plan_path_service(self, request, response):
        if self._path_msg is None:
            response.success, response.message = False, f"no path received on {topics.PATH} yet"
        else:
            response.success, response.message = self._plan_path(self._path_msg)
        return response

    def _plan_path(self, msg: JointTrajectory) -> tuple[bool, str]:
        """Plan a path message and publish the plan; (True, summary), or (False, the reason)."""
        try:
            configured = self.params.prepared.model
            waypoints = read_path(msg, configured.arm.joint_names, topics.PATH)
            model = along_joint_path(configured, waypoints)
            check_start(model.path, self._position(), self.params.settings.start_tolerance, topics.PATH)
            p = make_plan(model, model.config, self.params.settings)
        except TocError as exc:
            self._paths["rejected"] += 1
            self._last_reason = str(exc)
            line = rejected(topics.PATH, exc, "keeping the last trajectory")
            self.get_logger().error(line)
            self._report(DiagnosticStatus.WARN, line)
            return False, str(exc)
        self._paths["accepted"] += 1
        self._last_reason = ""
        self._motion, self._left = p, self.params.settings.repetitions - 1
        self._publish(p)
        self._at = p.trajectory.theta[-1]
        return True, p.summary

    # ------------------------------------------------------------------ repetitions

    def _return_plan(self) -> Plan:
        """The return along the reversed path, planned with the motion's parameters."""
        motion = self._motion
        if self._return is None or self._return[0] is not motion:
            back = reversed_model(motion.model)
            self._return = (motion, make_plan(back, back.config, self.params.settings))
        return self._return[1]

    def _advance(self) -> None:
        """The controller completed what was published last: publish what follows, if anything."""
        if self._published is not None:
            self._at = self._published.trajectory.theta[-1]
        try:
            if self._current == "motion" and self._left > 0:
                self._publish(self._return_plan(), "return")
            elif self._current == "return":
                self._left -= 1
                self._publish(self._motion, "motion")
            else:
                self._idle = True
        except TocError as exc:
            self.get_logger().error(f"the return cannot be planned: {exc}; repetitions stopped")
            self._left, self._idle = 0, True

    def _on_diagnostics(self, msg) -> None:
        for status in msg.status:
            if status.name != "toc_ros/controller":
                continue
            values = {kv.key: kv.value for kv in status.values}
            try:
                completed = int(values.get("completed", ""))
            except ValueError:
                continue
            done, self._completed = completed > self._completed, completed  # (a restarted one counts from 0)
            if done:
                self._advance()

    def _repeat(self, request, response):
        reps = self.params.settings.repetitions
        self._left += reps
        if self._idle:
            self._advance()
        response.success = True
        response.message = f"{self._left} more motion(s) queued, each after its return"
        return response

    def _replan(self, request, response):
        try:
            self.params.prepared = self._check(self.params.config, self.params.settings)
        except TocError as exc:
            response.success, response.message = False, str(exc)
            self.get_logger().error(f"replan failed: {exc}")
            return response
        self._configured(self.params.prepared)
        response.success, response.message = True, self.params.prepared.summary
        return response


def main(args=None) -> int:
    return runtime.main(PlannerNode, args)


if __name__ == "__main__":
    sys.exit(main())
