"""preshaper: turns planned_trajectory into reference_trajectory (`core.control.preshaper.Preshaper`).

The stages are parameters (`preshaper.friction_compensation`, `preshaper.feedforward`,
`preshaper.invert_controller`); with all three off the positions and velocities pass through
unchanged (the paper's "PD only"). The preshaper inverts the controller, so its
`controller.*` gains must be the controller node's (load both from one params file). The
reference is extended by `runner.settle_time` at rest, as in `toc-ros simulate`. A change
of any parameter reshapes the last plan and republishes.

With `correction_file` (a learned correction, `toc-ros learn --out FILE`; docs/control.md) the
correction is added to the reference's positions, so the published reference_trajectory is the
learned one; a file that does not fit the plan (joint names, sample count) is refused with the
reason and the last reference stays.

A plan is read with the motion checks of `core.model.motion_check` (count of points, joint
ranges, rated speed, spacing, assembly), and the reference made from it is checked the same
way before it is published; a refused plan leaves the last reference in place.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

from trajectory_msgs.msg import JointTrajectory

from ..core.config import spec
from ..core.control.controller import PDGains
from ..core.control.learning import load_correction
from ..core.control.preshaper import DriverGains, Preshaper, extend_at_rest
from ..core.errors import TocError
from ..core.model.friction import LinearFriction
from ..core.model.motion_check import check_motion
from . import runtime, topics
from .convert import msg_to_trajectory, reference_to_msg, rejected
from .params import NodeParameters

SECTIONS = ("preshaper", "controller", "driver", "motor", "runner")


@dataclass(frozen=True)
class PreshaperSettings:
    correction_file: str = spec("", doc="learned correction added to the reference's positions "
                                "(`toc-ros learn --out FILE`; '' = none)")


@dataclass(frozen=True)
class Shaped:
    msg: JointTrajectory
    summary: str


def make_preshaper(config) -> Preshaper:
    """The preshaper `runner.make_preshaper` builds, with the stages as configured."""
    drive = config.controller.mode
    friction = LinearFriction.from_config(config.friction) if config.friction is not None else None
    driver = DriverGains.from_config(config) if drive == "velocity" else None
    return Preshaper(config.preshaper, driver, PDGains.from_config(config.controller, drive),
                     config.controller.period, friction, drive)


def shape(config, trajectory, correction_file: str = "") -> Shaped:
    settle = config.runner.settle_time
    correction = None
    if correction_file:
        samples = len(extend_at_rest(trajectory, settle).t)
        correction = load_correction(correction_file, trajectory.joint_names, samples)
    ref = make_preshaper(config).shape(trajectory, settle, correction)
    # what the controller will check, refused here already, where the plan is known
    check_motion(config, ref.t, ref.y, ref.theta_dot_d, "preshaper: reference_trajectory")
    accel = extend_at_rest(trajectory, settle).theta_ddot
    stages = [k for k in ("friction_compensation", "feedforward", "invert_controller") if ref.meta[k]]
    learned = f", learned correction from {correction_file}" if correction_file else ""
    return Shaped(reference_to_msg(ref, accel, trajectory.joint_names),
                  f"{len(ref)} points, stages: {', '.join(stages) or 'none (PD only)'}{learned}"
                  + (f"; {ref.meta['samples_beyond_limit']} samples beyond the command limit"
                     if ref.meta["samples_beyond_limit"] else ""))


# what the preshaper uses: its stages, the PD it inverts, the driver loop it compensates
PARAMETERS = dict(sections=SECTIONS, settings=PreshaperSettings,
                  read_only=("controller.mode", "controller.period"),
                  include=("preshaper.*", "controller.*", "driver.velocity_loop_gain",
                           "driver.velocity_feedback_gain", "driver.velocity_filter", "motor.torque_constant",
                           "runner.settle_time"))


class PreshaperNode(runtime.GraphNode):
    def __init__(self, **kwargs):
        super().__init__("preshaper", **kwargs)
        self._plan = None
        self.params = NodeParameters(self, **PARAMETERS, check=self._check)
        self.names = self.params.config.arm.joint_names
        self.pub = self.create_publisher(JointTrajectory, topics.REFERENCE, topics.LATCHED)
        self.create_subscription(JointTrajectory, topics.PLANNED, self._on_plan, topics.LATCHED)
        self.params.on_change(lambda names: self._publish(self.params.prepared))

    def _check(self, config, settings):
        return shape(config, self._plan, settings.correction_file) if self._plan is not None else None

    def _on_plan(self, msg: JointTrajectory) -> None:
        try:
            traj = msg_to_trajectory(msg, self.names, "planned_trajectory", self.params.config)
            shaped = shape(self.params.config, traj, self.params.settings.correction_file)
        except TocError as exc:
            self.get_logger().error(rejected("planned_trajectory", exc, "keeping the last reference"))
            return
        self._plan = traj
        self._publish(shaped)

    def _publish(self, shaped: Shaped | None) -> None:
        if shaped is None:
            return
        self.pub.publish(shaped.msg)
        self.get_logger().info(f"published reference_trajectory: {shaped.summary}")


def main(args=None) -> int:
    return runtime.main(PreshaperNode, args)


if __name__ == "__main__":
    sys.exit(main())
