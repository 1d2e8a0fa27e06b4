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

A serial arm's config (`config_file` with `arm.urdf`, e.g. config/ur5.yaml) is shaped on its n
joints as the offline loop shapes it (`core.sim.serial_runner`): the plan extended at rest with
the drives' nominal torque (`drive_trajectory`: the rotors' N² J_r θ̈_d added, gravity held at
rest), then the torque-mode preshaper of `serial_preshaper` with the stages as configured (the
friction lines of the config's `friction` section, else the plant's viscous and Coulomb
friction). A learned correction (`learn`, `correction_file`) is the five-bar's only: refused
with that reason.

A plan is read with the motion checks of `core.model.motion_check` (count of points, joint
ranges, rated speed, spacing, assembly), and the reference made from it is checked the same
way before it is published; a refused plan leaves the last reference in place.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np
from trajectory_msgs.msg import JointTrajectory

from ..core.config import Config, spec
from ..core.control.controller import PDGains
from ..core.control.learning import LearningLaw, load_correction
from ..core.control.preshaper import DriverGains, Preshaper, extend_at_rest
from ..core.errors import ConfigError, TocError
from ..core.model.arm import FiveBarArm
from ..core.model.friction import LinearFriction
from ..core.model.motion_check import MotionLimits, check_motion, starts_at
from . import runtime, topics
from .convert import msg_to_trajectory, read_controller_state, reference_to_msg, rejected
from .params import NodeParameters, serial_model

SECTIONS = ("preshaper", "controller", "driver", "motor", "runner", "learning")


@dataclass(frozen=True)
class PreshaperSettings:
    correction_file: str = spec("", doc="learned correction added to the motion's reference positions "
                                "(`toc-ros learn --out FILE`; '' = none)")
    learn: bool = spec(False, doc="learn the motion's correction from each repetition's encoder "
                       "positions on controller_state (needs the controller's state_publish_period 0)")
    learn_wait: float = spec(10.0, doc="learning: how long a motion plan waits for the last motion's "
                             "ticks on controller_state before it is shaped without them", unit="s",
                             lo=0.0, lo_open=True)


@dataclass(frozen=True)
class Shaped:
    msg: JointTrajectory
    summary: str
    reference: object  # core.control.preshaper.Reference


def shape_serial(model, config, trajectory) -> Shaped:
    """The reference of a serial arm's `trajectory` as `serial_runner.simulate_serial` shapes it,
    with `config` (the node's parameters) in place of the model's own."""
    from ..core.model.serial_model import with_config
    from ..core.sim.serial_runner import drive_trajectory, serial_preshaper

    model = with_config(model, config)
    drive = drive_trajectory(model, trajectory, config.runner.settle_time)
    ref = serial_preshaper(model).shape(drive)
    return checked(MotionLimits.from_serial_model(model), ref, drive.theta_ddot, trajectory.joint_names)


def checked(limits, ref, accel, names, note: str = "") -> Shaped:
    """`ref` checked as the controller will check it (refused here already, where the plan is
    known), with its message (accelerations `accel`) and the line that says what it is."""
    check_motion(limits, ref.t, ref.y, ref.theta_dot_d, "preshaper: reference_trajectory")
    stages = [k for k in ("friction_compensation", "feedforward", "invert_controller") if ref.meta[k]]
    return Shaped(reference_to_msg(ref, accel, names),
                  f"{len(ref)} points, stages: {', '.join(stages) or 'none (PD only)'}{note}"
                  + (f"; {ref.meta['samples_beyond_limit']} samples beyond the command limit"
                     if ref.meta["samples_beyond_limit"] else ""), ref)


def make_preshaper(config) -> Preshaper:
    """The preshaper `runner.make_preshaper` builds, with the stages as configured."""
    drive = config.controller.mode
    friction = LinearFriction.from_config(config.friction) if config.friction is not None else None
    driver = DriverGains.from_config(config) if drive == "velocity" else None
    return Preshaper(config.preshaper, driver, PDGains.from_config(config.controller, drive),
                     config.controller.period, friction, drive)


def shape(config, trajectory, correction=None, note: str = "") -> Shaped:
    """The reference of `trajectory` (with `correction` (n, 2) rad added to its positions)."""
    settle = config.runner.settle_time
    ref = make_preshaper(config).shape(trajectory, settle, correction)
    return checked(config, ref, extend_at_rest(trajectory, settle).theta_ddot, trajectory.joint_names, note)


# what the preshaper uses: its stages, the PD it inverts, the driver loop it compensates, the
# learning law
PARAMETERS = dict(sections=SECTIONS, settings=PreshaperSettings,
                  read_only=("controller.mode", "controller.period", "learn"), serial_configs=True,
                  include=("preshaper.*", "controller.*", "driver.velocity_loop_gain",
                           "driver.velocity_feedback_gain", "driver.velocity_filter", "motor.torque_constant",
                           "runner.settle_time", "learning.gain", "learning.q_cutoff", "learning.q_order",
                           "learning.start_ramp"))


class PreshaperNode(runtime.GraphNode):
    def __init__(self, **kwargs):
        super().__init__("preshaper", **kwargs)
        self._plan = None
        self._learned = None  # the motion's learned correction (n, 2), rad
        self._running = None  # learning: (the motion's Reference, encoder positions (n, 2), NaN until read)
        self._deferred = None  # a motion plan waiting for the last motion's correction
        self.model = None  # a serial arm's SerialModel (None: the five-bar)
        self.params = NodeParameters(self, **PARAMETERS, check=self._check)
        cfg = self.params.config
        if self.model is None:
            self.names = cfg.arm.joint_names
            self.arm = FiveBarArm(cfg.arm)  # (no path spline: the start is its first waypoint)
            self.start = self.arm.inverse_kinematics(np.asarray(cfg.path.waypoints[0], float))
            self.limits = cfg
        else:
            self.names = self.model.arm.joint_names
            self.start = self.model.path.joint([0.0])[0]
            self.limits = MotionLimits.from_serial_model(self.model)
        self.period_ns = int(round(cfg.controller.period * 1e9))
        self.pub = self.create_publisher(JointTrajectory, topics.REFERENCE, topics.LATCHED)
        self.create_subscription(JointTrajectory, topics.PLANNED, self._on_plan, topics.LATCHED, raw=True)
        if self.params.settings.learn:
            self.create_subscription(JointTrajectory, topics.CONTROLLER_STATE, self._on_state, topics.RECORD)
        self.params.on_change(lambda names: self._publish(self.params.prepared))

    def _is_motion(self, traj) -> bool:
        """A plan from the path's start (a return along the reversed path starts at its end)."""
        return starts_at(traj.theta[0], self.start)

    def _shape(self, config, settings, traj) -> Shaped:
        if self.model is not None:
            return shape_serial(self.model, config, traj)
        if not self._is_motion(traj):
            return shape(config, traj)
        samples = len(extend_at_rest(traj, config.runner.settle_time).t)
        if self._learned is not None and len(self._learned) == samples:
            return shape(config, traj, self._learned, ", learned correction")
        if settings.correction_file:
            correction = load_correction(settings.correction_file, traj.joint_names, samples)
            return shape(config, traj, correction, f", learned correction from {settings.correction_file}")
        return shape(config, traj)

    def _check(self, config, settings):
        if self.model is None and not isinstance(config, Config):
            self.model = serial_model(config)
        if self.model is not None and (settings.learn or settings.correction_file):
            raise ConfigError(f"{'learn' if settings.learn else 'correction_file'}: a learned correction is "
                              "the five-bar's (its learning law models the five-bar); a serial arm's "
                              "reference is not learned")
        return self._shape(config, settings, self._plan) if self._plan is not None else None

    def _on_plan(self, msg: bytes) -> None:
        try:
            traj = msg_to_trajectory(msg, self.names, "planned_trajectory", self.limits)
        except TocError as exc:
            self.get_logger().error(rejected("planned_trajectory", exc, "keeping the last reference"))
            return
        if self._running is not None and self._is_motion(traj):
            # the last motion's ticks are still coming in: shape this one once they have taught
            # the correction (nothing moves meanwhile: the controller has no reference to follow)
            self._deferred = traj
            self.get_logger().info("motion plan received while the last motion's controller_state is still "
                                   "being read: shaped once the correction is learned")
            self._give_up = self.create_timer(self.params.settings.learn_wait, self._learning_incomplete)
            return
        self._take_plan(traj)

    def _learning_incomplete(self) -> None:
        """The last motion's ticks did not all come (controller_state published every tick?):
        the waiting plan is shaped with the correction learned so far."""
        self.destroy_timer(self._give_up)
        if self._running is None or self._deferred is None:
            return
        ref, positions = self._running
        count = int(np.count_nonzero(~np.isnan(positions[:, 0])))
        wait = self.params.settings.learn_wait
        self.get_logger().error(f"learning skipped: {count} of {len(ref.y)} ticks of the last motion on "
                                f"controller_state after {wait:g} s (learning needs the controller's "
                                "state_publish_period 0); shaping with the correction learned so far")
        self._running = None
        traj, self._deferred = self._deferred, None
        self._take_plan(traj)

    def _take_plan(self, traj) -> None:
        try:
            shaped = self._shape(self.params.config, self.params.settings, traj)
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
        if self.params.settings.learn and self._is_motion(self._plan):
            ref = shaped.reference
            self._running = (ref, np.full_like(ref.y, np.nan))

    def _on_state(self, msg: JointTrajectory) -> None:
        """Learning: the encoder position of each tick of the motion's reference; when all are
        in, the correction for the next motion (`core.control.learning.LearningLaw`)."""
        if self._running is None:
            return
        ref, positions = self._running
        try:
            since_ns, _, y, position, *_ = read_controller_state(msg)
        except (TypeError, ValueError, IndexError):
            self.get_logger().error("dropped a malformed controller_state message")
            return
        k = since_ns // self.period_ns
        if not (0 <= k < len(ref.y)) or not np.array_equal(y, ref.y[k]) or not np.isnan(positions[k, 0]):
            return  # another reference's tick (the return), or a repeat
        positions[k] = position
        if np.isnan(positions[:, 0]).any():
            return
        cfg = self.params.config
        law = LearningLaw.for_reference(cfg.learning, make_preshaper(cfg), self.arm, ref)
        self._learned = law.update(ref.correction, ref.theta_d - positions)
        self._running = None
        error = 1e3 * np.abs(ref.theta_d - positions).mean()
        self.get_logger().info(f"learned from the motion: mean encoder error {error:.4f} mrad; the next "
                               "motion's reference carries the new correction")
        if self._deferred is not None:
            self.destroy_timer(self._give_up)
            traj, self._deferred = self._deferred, None
            self._take_plan(traj)


def main(args=None) -> int:
    return runtime.main(PreshaperNode, args)


if __name__ == "__main__":
    sys.exit(main())
