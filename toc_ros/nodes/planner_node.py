"""planner: plans the motion along the configured path and publishes it on planned_trajectory.

The time-optimal plan or the equivalent trapezoid, made by `core.sim.runner.nominal_plan` as
for `toc-ros simulate` (a friction-aware plan needs the config's friction section). A change of a
planning parameter (torque limits, method, grid, friction-aware, profile, config_file) is
planned before it is accepted: an infeasible one is refused with the planner's reason and
the last plan stays published. `~/replan` (std_srvs/Trigger) plans again and republishes.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, replace

from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from ..core.config import spec
from ..core.errors import TocError
from ..core.model.model import build_model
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

    def _publish(self, p: Plan) -> None:
        self.pub.publish(trajectory_to_msg(p.trajectory))
        self.get_logger().info(f"published {len(p.trajectory)} points: {p.summary}")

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
