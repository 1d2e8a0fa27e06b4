"""controller: the 1 kHz PD loop (`core.control.controller.PDController` via `core.control.follower`).

The decisions (start, rejoin, hold, watchdog, safe stop) are `core.control.supervisor`'s
`ControlSupervisor`; this node moves messages to and from it and gives it the time.

Subscribes reference_trajectory and joint_states, publishes joint_commands (velocity
command, or torque command in torque mode) and controller_state. A reference starts when
the arm is at its first point (`start_tolerance`); otherwise it is rejected with the reason
and the last valid one is kept. After the end the last point is held.

Timing (`timing`, read-only):

- ``lockstep``: each joint_states message is one step of the simulation; the controller
  answers it with the command stamped with the state's stamp, and nothing else: while no
  reference is running it does not answer, so simulated time stops (the plant waits). When
  the reference (settle time included) is done it stops answering; the arm stays at the
  final state. A restarted controller rejoins a moving arm at the sample whose nominal
  position (from planned_trajectory) is nearest the arm; if the reference comes first, it
  waits for the plan (up to `supervisor.PLAN_WAIT`, 1 s of wall time) before it answers;
  without it, the reference's own velocities integrated from its first point time the rejoin.
- ``realtime``: the plant runs on the wall clock; the controller ticks on each new state the
  moment it comes, sends a command (while idle: zero in velocity mode, none in torque mode,
  where zero torque would drop an arm under gravity), and the jitter of its ticks and its
  overruns (no state for two periods) since the current reference started go to /diagnostics.

A serial arm's config (`config_file` with `arm.urdf`, e.g. config/ur5.yaml) runs the torque-mode
PD on its n joints, built by `core.sim.serial_runner.make_serial_controller` as the offline loop
builds it; its messages carry the URDF's joint names. Its `controller.mode` is torque only (the
geared servo has no velocity loop: velocity is refused with that reason).

Watchdog: while a reference runs, joint_states silent for `state_timeout_periods` control
periods (real time) or `lockstep_timeout` s of wall time (lock-step) is a safe stop: a zero
command (velocity mode: the driver's velocity servo brakes to rest; torque mode: no torque),
an ERROR on /diagnostics; only a new reference_trajectory message starts again.
"""

from __future__ import annotations

import queue
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from ..core.control.controller import PDController
from ..core.control.supervisor import Actions, ControllerSettings, ControlSupervisor, check_sample_times
from ..core.errors import InputError, TocError
from ..core.model.motion_check import MotionLimits
from ..core.sim.timing import PeriodStats
from . import convert, runtime, topics
from .convert import ControllerStateWriter, read_joint_state, read_trajectory
from .params import NodeParameters, serial_model
from .wire import JointStateDecoder, JointStateEncoder

# the command limits are the driver's rating (the evaluator reads the same values)
PARAMETERS = dict(sections=("controller",), settings=ControllerSettings,
                  read_only=("controller.mode", "controller.period", "timing", "controller.command_limit",
                             "controller.torque_limit"), serial_configs=True)


class ControllerNode(runtime.GraphNode):
    def __init__(self, **kwargs):
        super().__init__("controller", **kwargs)
        self.params = NodeParameters(self, **PARAMETERS)
        cfg, s = self.params.config, self.params.settings
        self.model = serial_model(cfg)  # None for the five-bar
        self.serial = self.model is not None
        cfg = self.model.config if self.serial else cfg
        self.names = list(self.model.arm.joint_names if self.serial else cfg.arm.joint_names)
        self.limits = MotionLimits.from_serial_model(self.model) if self.serial else None
        self.mode = cfg.controller.mode
        self.period = cfg.controller.period
        self.lockstep = s.timing == "lockstep"
        self.sup = ControlSupervisor(s, self.period, self._make_controller, self._may_start,
                                     joints=len(self.names), idle_zero=self.mode == "velocity")
        self.params.on_change(lambda names: setattr(self.sup, "settings", self.params.settings))
        self.stats = PeriodStats(self.period)
        self.events = queue.SimpleQueue()  # from the executor thread: calls of self.sup, given the time

        self.encode_command = JointStateEncoder(self.names)
        self.decode_state = JointStateDecoder(self.names, (len(self.names),) * 3)
        self.encode_controller_state = ControllerStateWriter(self.names, self.mode)
        self.cmd_pub = self.create_publisher(JointState, topics.JOINT_COMMANDS, topics.LOOP)
        self.state_pub = self.create_publisher(JointTrajectory, topics.CONTROLLER_STATE, topics.RECORD)
        self.diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, topics.STATUS)
        self.state_sub = self.create_subscription(JointState, topics.JOINT_STATES, lambda m: None,
                                                  topics.LOOP, callback_group=runtime.Bypass(), raw=True)
        # plan and reference as bytes (wire.decode_trajectory): 0.7 ms for the default reference's 1471
        # points, against 18 ms of the GIL to take them as message objects and read those
        self.create_subscription(JointTrajectory, topics.REFERENCE, self._on_reference, topics.LATCHED,
                                 raw=True)
        self.create_subscription(JointTrajectory, topics.PLANNED, self._on_plan, topics.LATCHED, raw=True)
        self.reader = runtime.DirectReader(self, [self.state_sub])
        self.log = runtime.LoopLog(self, f"{self.mode} mode, {s.timing}, {len(self.names)} joints "
                                         f"({', '.join(self.names)}); waiting for a reference_trajectory")

    def _make_controller(self) -> PDController:
        if self.serial:  # current gains, the torque limits filled in from the URDF
            from ..core.model.serial_model import with_config
            from ..core.sim.serial_runner import make_serial_controller

            return make_serial_controller(with_config(self.model, self.params.config))
        return PDController.from_config(self.params.config.controller, self.mode)  # current gains

    def _limits(self):
        """What a trajectory is checked against: the five-bar's config, a serial arm's limits."""
        return self.limits if self.serial else self.params.config

    def _may_start(self) -> str | None:
        need = self.params.settings.wait_for_subscribers
        have = self.state_pub.get_subscription_count() if need else 0  # matched, not just known
        if have >= need:
            return None
        return (f"controller_state has {have} of the {need} matched subscriptions it waits for "
                "(wait_for_subscribers)")

    # ------------------------------------------------------------------ executor thread

    def _on_reference(self, msg: bytes) -> None:
        try:
            a = read_trajectory(msg, self.names, "reference_trajectory", self._limits())
            check_sample_times(a.t, self.period)
        except TocError as exc:
            reason = str(exc)
            self.events.put(lambda now: self.sup.reject(reason))
        else:
            self.events.put(lambda now: self.sup.on_reference(a.positions, a.velocities, a.effort, now))
        self.reader.wake()

    def _on_plan(self, msg: bytes) -> None:
        try:
            a = read_trajectory(msg, self.names, "planned_trajectory", self._limits())
        except TocError:
            return  # only used to time a rejoin; the preshaper reports a bad plan
        self.events.put(lambda now: self.sup.on_plan(a.positions, a.velocities, now))

    # ------------------------------------------------------------------ main loop

    def run(self) -> None:
        self.start_background_executor()
        runtime.apply_priority(self, self.params.settings.realtime_priority)
        next_diag = time.monotonic()
        if self.lockstep:
            while self.ok():
                ready = self.reader.wait(0.05)
                self._drain_events()
                if ready[0]:
                    self._take_states()
                self._act(self.sup.check(time.monotonic()))
                if time.monotonic() >= next_diag:
                    self._diagnostics()
                    next_diag = time.monotonic() + self.params.settings.diagnostics_period
        else:
            self._run_realtime()

    def _run_realtime(self) -> None:
        """One tick per new state, the moment it comes (as a drive answers each sample of its
        bus cycle): the command then reaches the plant within the period the state came in,
        one period after it, whatever the phase between the two processes' clocks. A loop on
        its own clock would answer some states a period later than others (measured on the
        UR5: a lag of two periods for tens of ms at a time), which the preshaper's inversion
        of the loop does not expect. The watchdog and the events at least every period."""
        period = self.period
        answered = None  # stamp of the state the last tick answered
        next_check = time.monotonic() + period
        next_diag = next_check
        while self.ok():
            now = time.monotonic()
            while now < next_check and not self._new_state(answered):
                if self.reader.wait(next_check - now)[0]:
                    self._take_states()
                now = time.monotonic()
            if not self.ok():
                break
            self._take_states()  # a late loop has not looked yet
            self._drain_events()
            self._act(self.sup.check(time.monotonic()))
            if self._new_state(answered):
                answered = self.sup.last.ns
                self.stats.tick(now, now - next_check)  # overrun: no state for two periods
                # (the ROS clock costs some µs a read: only a reference waiting to start needs it)
                clock_ns = self.get_clock().now().nanoseconds if self.sup.waiting else None
                self._act(self.sup.tick(time.monotonic(), clock_ns))
            next_check = now + period
            if now >= next_diag:
                self._diagnostics()
                next_diag = now + self.params.settings.diagnostics_period

    def _new_state(self, answered: int | None) -> bool:
        last = self.sup.last
        return last is not None and last.ns != answered

    # ------------------------------------------------------------------ messages

    def _take_states(self) -> None:
        while (data := self.reader.take(self.state_sub)) is not None:
            try:
                msg = self.decode_state(data, "joint_states")
                pos, vel = read_joint_state(msg, self.names, ("position", "velocity"), "joint_states")
            except InputError as exc:
                self._act(self.sup.on_bad_state(str(exc)))
                continue
            self._act(self.sup.on_state(msg.ns, pos, vel, time.monotonic()))

    def _drain_events(self) -> None:
        while True:
            try:
                event = self.events.get_nowait()
            except queue.Empty:
                return
            self._act(event(time.monotonic()))

    def _act(self, out: Actions) -> None:
        """Do what the supervisor decided: send, publish, log, report."""
        for c in out.commands:
            if self.mode == "velocity":
                self.cmd_pub.publish(self.encode_command(c.stamp_ns, velocity=c.value))
            else:
                self.cmd_pub.publish(self.encode_command(c.stamp_ns, effort=c.value))
        for r in out.samples:
            self.state_pub.publish(self.encode_controller_state(
                r.stamp_ns, r.time, r.reference, r.reference_velocity, r.reference_effort, r.position,
                r.velocity, r.command, r.saturated))
        if out.started is not None:
            self.stats.reset()  # real time: jitter over this motion (and the hold after it)
        for level, text in out.logs:
            getattr(self.log, level)(text)
        if out.reported or out.completed:  # the planner sequences repetitions on `completed`
            self._diagnostics()

    def _diagnostics(self) -> None:
        sup = self.sup
        state = sup.state
        level = DiagnosticStatus.ERROR if state == "stopped" else DiagnosticStatus.OK
        values = {"state": state, "timing": self.params.settings.timing, "mode": self.mode,
                  **{k: str(v) for k, v in sup.counts.items()},
                  "index": str(sup.index), "last_reason": sup.last_reason,
                  "stop_reason": sup.stop_reason or ""}
        if not self.lockstep:
            values.update(convert.jitter_values(self.stats.summary()))
        self.diag_pub.publish(convert.diagnostics(self.get_clock().now().to_msg(), "toc_ros/controller",
                                                  level, sup.stop_reason or state, values))


def main(args=None) -> int:
    return runtime.main(ControllerNode, args)


if __name__ == "__main__":
    sys.exit(main())
