"""planner: plans the motion along the configured path and publishes it on planned_trajectory.

The time-optimal plan or the equivalent trapezoid, made by `core.sim.runner.nominal_plan` as
for `toc-ros simulate` (a friction-aware plan needs the config's friction section). A change of a
planning parameter (torque limits, method, grid, friction-aware, profile, config_file) is
planned before it is accepted: an infeasible one is refused with the planner's reason and
the last plan stays published. `~/replan` (std_srvs/Trigger) plans again and republishes.

Repetitions: with `repetitions` N > 1 the planner also plans the return, the same motion along
the reversed path (`core.model.model.reversed_model`), and publishes motion, return, motion, ...
(N motions), each when the controller reports on /diagnostics that it completed the one before.
`~/repeat` (std_srvs/Trigger) runs N more: the return, then the motion, N times.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, replace

from diagnostic_msgs.msg import DiagnosticArray
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from ..core.config import spec
from ..core.errors import TocError
from ..core.model.model import build_model, reversed_model
from ..core.sim.runner import nominal_plan
from . import runtime, topics
from .convert import trajectory_to_msg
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


@dataclass(frozen=True)
class Plan:
    trajectory: object
    motion_time: float
    optimal_time: float
    summary: str


def make_plan(model, config, settings: PlannerSettings) -> Plan:
    """Plan with the node's parameters through `runner.nominal_plan`, as `toc-ros simulate` does."""
    n = nominal_plan(replace(model, config=config), settings.profile, method=settings.method,
                     grid_points=settings.grid_points, friction_aware=settings.friction_aware,
                     trapezoid_accel=settings.trapezoid_accel, motion_time=settings.motion_time or None)
    t_opt, traj = n.optimal_time, n.trajectory
    if n.profile == "optimal":
        r = n.result
        return Plan(traj, t_opt, t_opt, f"time-optimal {t_opt:.4f} s ({r.method}, {r.grid_points} grid "
                    f"points, {1e3 * r.solve_time_s:.1f} ms)")
    return Plan(traj, traj.duration, t_opt, f"trapezoid {traj.duration:.4f} s at "
                f"{settings.trapezoid_accel:g} m/s^2 (optimal {t_opt:.4f} s)")


PARAMETERS = dict(sections=("limits",), settings=PlannerSettings, config_file_dynamic=True)


class PlannerNode(runtime.GraphNode):
    def __init__(self, **kwargs):
        super().__init__("planner", **kwargs)
        self._model = None
        self.params = NodeParameters(self, **PARAMETERS, check=self._check)
        self.pub = self.create_publisher(JointTrajectory, topics.PLANNED, topics.LATCHED)
        self.create_service(Trigger, "~/replan", self._replan)
        self.create_service(Trigger, "~/repeat", self._repeat)
        self.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self._on_diagnostics, topics.STATUS)
        self._return = None  # (the Plan it returns from, the return Plan)
        self._current = "motion"  # what was published last
        self._left = self.params.settings.repetitions - 1  # motions still to publish
        self._idle = False  # the controller completed the last published plan and nothing followed
        self._completed = 0  # the controller's count of completed references, as last reported
        self.params.on_change(lambda names: self._publish(self.params.prepared))
        self._publish(self.params.prepared)

    def _model_for(self, config):
        m = self._model
        if m is None or m.config.arm != config.arm or m.config.path != config.path:
            m = build_model(config)
        return m

    def _check(self, config, settings) -> Plan:
        model = self._model_for(config)
        result = make_plan(model, config, settings)
        self._model = model
        return result

    def _publish(self, p: Plan, what: str = "motion") -> None:
        self.pub.publish(trajectory_to_msg(p.trajectory))
        self._current, self._idle = what, False
        self.get_logger().info(f"published the {what}, {len(p.trajectory)} points: {p.summary}")

    def _return_plan(self) -> Plan:
        """The return along the reversed path, planned with the motion's parameters."""
        motion = self.params.prepared
        if self._return is None or self._return[0] is not motion:
            back = reversed_model(self._model_for(self.params.config))
            self._return = (motion, make_plan(back, back.config, self.params.settings))
        return self._return[1]

    def _advance(self) -> None:
        """The controller completed what was published last: publish what follows, if anything."""
        try:
            if self._current == "motion" and self._left > 0:
                self._publish(self._return_plan(), "return")
            elif self._current == "return":
                self._left -= 1
                self._publish(self.params.prepared, "motion")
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
        self._publish(self.params.prepared)
        response.success, response.message = True, self.params.prepared.summary
        return response


def main(args=None) -> int:
    return runtime.main(PlannerNode, args)


if __name__ == "__main__":
    sys.exit(main())
