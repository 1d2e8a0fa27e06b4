"""controller: the 1 kHz PD loop (`core.control.controller.PDController` via `core.control.follower`).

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
  position (from planned_trajectory) is nearest the arm.
- ``realtime``: a wall-clock loop at the control period; each tick takes the newest state,
  sends a command (zero while idle), and its period jitter and overruns since the current
  reference started go to /diagnostics.

Watchdog: while a reference runs, joint_states silent for `state_timeout_periods` control
periods (real time) or `lockstep_timeout` s of wall time (lock-step) is a safe stop: a zero
command (velocity mode: the driver's velocity servo brakes to rest; torque mode: no torque),
an ERROR on /diagnostics; only a new reference_trajectory message starts again.
"""

from __future__ import annotations

import queue
import sys
import time
from dataclasses import dataclass

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from ..core.config import spec
from ..core.control.controller import PDController
from ..core.control.follower import ReferenceFollower
from ..core.errors import InputError, TocError
from ..core.sim.timing import PeriodStats
from . import convert, runtime, topics
from .convert import ControllerStateWriter, read_joint_state, read_trajectory
from .params import NodeParameters
from .wire import JointStateDecoder, JointStateEncoder

# a (re)started controller that must rejoin a moving arm waits this long (wall time) for the
# plan, whose nominal positions time the rejoin, when the reference came first
PLAN_WAIT = 1.0


@dataclass(frozen=True)
class ControllerSettings:
    timing: str = spec("lockstep", doc="lockstep: answer each simulated step; realtime: wall-clock "
                       "loop at the control period", choices=("lockstep", "realtime"))
    start_tolerance: float = spec(0.005, doc="largest distance of each joint from the reference's "
                                  "first point at which it may start", unit="rad", lo=0.0, lo_open=True)
    rejoin_speed: float = spec(0.05, doc="a controller (re)started while the arm moves faster than "
                               "this rejoins a reference at its nearest sample", unit="rad/s", lo=0.0,
                               lo_open=True)
    rejoin_tolerance: float = spec(0.02, doc="largest distance of each joint from the reference "
                                   "sample a moving arm rejoins", unit="rad", lo=0.0, lo_open=True)
    state_timeout_periods: int = spec(10, doc="realtime: joint_states silent this many control "
                                      "periods stops the arm", lo=1)
    lockstep_timeout: float = spec(1.0, doc="lockstep: joint_states silent this long (wall time) "
                                   "during a motion stops the arm", unit="s", lo=0.0, lo_open=True)
    wait_for_subscribers: int = spec(0, doc="start a reference only once controller_state has this "
                                     "many subscribers (the evaluator), so the run is recorded "
                                     "from its first tick", lo=0)
    diagnostics_period: float = spec(1.0, doc="wall time between /diagnostics reports", unit="s",
                                     lo=0.0, lo_open=True)
    realtime_priority: int = spec(0, doc="SCHED_FIFO priority of the node's threads, for real time (0: "
                                  "normal scheduling; needs the privilege)", lo=0, hi=99)
    state_publish_period: float = spec(0.01, doc="control time between controller_state messages "
                                       "(the first and last tick of a reference always; 0: every "
                                       "tick)", unit="s", lo=0.0)


@dataclass
class State:
    ns: int
    position: np.ndarray
    velocity: np.ndarray
    wall: float


@dataclass(frozen=True)
class RefData:
    y: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray


# the command limits are the driver's rating (the evaluator reads the same values)
PARAMETERS = dict(sections=("controller",), settings=ControllerSettings,
                  read_only=("controller.mode", "controller.period", "timing", "controller.command_limit",
                             "controller.torque_limit"))


class ControllerNode(runtime.GraphNode):
    def __init__(self, **kwargs):
        super().__init__("controller", **kwargs)
        self.params = NodeParameters(self, **PARAMETERS)
        cfg, s = self.params.config, self.params.settings
        self.names = list(cfg.arm.joint_names)
        self.mode = cfg.controller.mode
        self.period = cfg.controller.period
        self.period_ns = int(round(self.period * 1e9))
        self.lockstep = s.timing == "lockstep"
        self.follower = self._make_follower()
        self.ref = None            # RefData being followed
        self.done = None           # the last one completed (lock-step), so a repeat is ignored
        self.pending = None        # RefData waiting for a state to start on
        self.pending_since = 0.0   # wall time it came
        self.fresh = True          # no reference followed yet: a moving arm may be rejoined
        self.stopped = None        # reason of the last safe stop
        self.last = None           # newest State
        self.answered_ns = None    # stamp of the last state answered
        self.start_ns = None       # stamp at which the reference's first sample was due
        self.last_command = np.zeros(2)
        self.counts = {"ticks": 0, "rejected": 0, "started": 0, "completed": 0, "safe_stops": 0,
                       "bad_states": 0}
        self.last_reason = ""
        self.stats = PeriodStats(self.period)
        self.events = queue.SimpleQueue()

        self.encode_command = JointStateEncoder(self.names)
        self.decode_state = JointStateDecoder(self.names)
        self.state_msg = ControllerStateWriter(self.names, self.mode)
        self.cmd_pub = self.create_publisher(JointState, topics.JOINT_COMMANDS, topics.LOOP)
        self.state_pub = self.create_publisher(JointTrajectory, topics.CONTROLLER_STATE, topics.RECORD)
        self.diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, topics.STATUS)
        self.state_sub = self.create_subscription(JointState, topics.JOINT_STATES, lambda m: None,
                                                  topics.LOOP, callback_group=runtime.Bypass(), raw=True)
        self.create_subscription(JointTrajectory, topics.REFERENCE, self._on_reference, topics.LATCHED)
        self.create_subscription(JointTrajectory, topics.PLANNED, self._on_plan, topics.LATCHED)
        self.plan = None           # the latest plan: its nominal positions time a rejoin
        self.reader = runtime.DirectReader(self, [self.state_sub])

    # ------------------------------------------------------------------ executor thread

    def _on_reference(self, msg: JointTrajectory) -> None:
        try:
            a = read_trajectory(msg, self.names, "reference_trajectory")
            steps = np.diff(a.t)
            bad = np.abs(steps - self.period) > 1e-6 * self.period
            if bad.any() or abs(a.t[0]) > 1e-9:
                k = int(np.argmax(bad)) + 1 if bad.any() else 0
                raise InputError(f"reference_trajectory: points[{k}].time_from_start: expected samples "
                                 f"every {self.period:g} s from 0 (the control period)")
        except TocError as exc:
            self.events.put(("rejected", str(exc)))
        else:
            self.events.put(("reference", RefData(a.positions, a.velocities, a.effort)))
        self.reader.wake()

    def _on_plan(self, msg: JointTrajectory) -> None:
        try:
            self.events.put(("plan", read_trajectory(msg, self.names, "planned_trajectory")))
        except TocError:
            pass  # only used to time a rejoin; the preshaper reports a bad plan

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
                self._watchdog()
                if time.monotonic() >= next_diag:
                    self._diagnostics()
                    next_diag = time.monotonic() + self.params.settings.diagnostics_period
        else:
            self._run_realtime()

    def _run_realtime(self) -> None:
        period = self.period
        deadline = time.monotonic() + period
        next_diag = deadline
        while self.ok():
            now = time.monotonic()
            while now < deadline:
                if self.reader.wait(deadline - now)[0]:
                    self._take_states()
                now = time.monotonic()
            if not self.ok():
                break
            self._take_states()  # a late loop has not looked yet
            late = now - deadline
            self.stats.tick(now, late)
            self._drain_events()
            self._watchdog()
            self._tick_realtime()
            deadline += period
            if late >= period:  # missed slots: skip to the next deadline in the future
                deadline += period * int(late / period)
            if now >= next_diag:
                self._diagnostics()
                next_diag = now + self.params.settings.diagnostics_period

    # ------------------------------------------------------------------ steps

    def _take_states(self) -> None:
        while (data := self.reader.take(self.state_sub)) is not None:
            try:
                msg = self.decode_state(data, "joint_states")
                pos, vel = read_joint_state(msg, self.names, ("position", "velocity"), "joint_states")
            except InputError as exc:
                self.counts["bad_states"] += 1
                n = self.counts["bad_states"]
                if n <= 5 or n % 1000 == 0:  # (at 1 kHz: say it a few times, then now and then)
                    self._reason(f"dropped {exc} ({n} so far)")
                continue
            self.last = State(msg.ns, pos, vel, time.monotonic())
            if self.lockstep:
                self._answer(self.last)

    def _answer(self, st: State) -> None:
        """Lock-step: answer state `st` once (a repeated stamp gets the same command again)."""
        if st.ns == self.answered_ns:
            self._send(st.ns, self.last_command)
            return
        if self.pending is not None and not self._try_start(st):
            return
        if self.ref is None:
            return
        self._control(st)
        if self.follower.finished:
            self.counts["completed"] += 1
            self.get_logger().info(f"reference done after {self.follower.index} ticks; holding the "
                                   "final state (lock-step: simulated time stops)")
            self.ref, self.done = None, self.ref
            self.follower.stop()

    def _tick_realtime(self) -> None:
        st = self.last
        if st is None:
            return
        if self.pending is not None and self._fresh(st):
            self._try_start(st)
        if self.ref is not None:
            self._control(st)
        else:
            self._send(st.ns, np.zeros(2))

    def _fresh(self, st: State) -> bool:
        """Real time: the state is recent by the clock (a reference starts on a fresh state)."""
        age = self.get_clock().now().nanoseconds - st.ns
        return age < self.params.settings.state_timeout_periods * self.period_ns

    def _control(self, st: State) -> None:
        if self.lockstep:
            i = self.follower.index
            u = self.follower.tick(st.position)
        else:  # the sample due at the state's time (ticks may be late or missed)
            i = (st.ns - self.start_ns) // self.period_ns
            u = self.follower.tick(st.position, i)
        self._send(st.ns, u)
        self.counts["ticks"] += 1
        every = max(1, int(round(self.params.settings.state_publish_period / self.period)))
        if i % every and i != len(self.ref.y) - 1:
            return
        k = min(i, len(self.ref.y) - 1)
        self.state_pub.publish(self.state_msg(st.ns, i * self.period, self.ref.y[k], self.ref.velocity[k],
                                              self.ref.effort[k], st.position, st.velocity, u,
                                              self.follower.controller.saturated))

    def _send(self, ns: int, u) -> None:
        u = np.asarray(u, float)
        if self.mode == "velocity":
            self.cmd_pub.publish(self.encode_command(ns, velocity=u))
        else:
            self.cmd_pub.publish(self.encode_command(ns, effort=u))
        self.last_command = u
        self.answered_ns = ns

    def _try_start(self, st: State) -> bool:
        ref = self.pending
        need = self.params.settings.wait_for_subscribers
        if need and self.state_pub.get_subscription_count() < need:  # matched, not just known
            return False
        rejoin = self.fresh and self.ref is None
        if (rejoin and self.plan is None and np.max(np.abs(st.velocity)) >= self.params.settings.rejoin_speed
                and time.monotonic() - self.pending_since < PLAN_WAIT):
            return False  # the plan is on its way (transient local too): rejoin by it
        self.pending = None
        follower = self._make_follower()  # current gains and tolerances
        try:
            index = follower.start_index(ref.y, st.position, st.velocity, rejoin=rejoin,
                                         nominal=self._nominal(ref))
        except InputError as exc:
            self.counts["rejected"] += 1
            self._reason(f"rejected reference_trajectory: {exc}; keeping the last valid one", error=True)
            return False
        follower.start(ref.y, index)
        self.follower = follower
        self.stats.reset()  # real time: jitter over this motion (and the hold after it)
        self.start_ns = st.ns - index * self.period_ns
        self.ref, self.fresh, self.stopped = ref, False, None
        self.counts["started"] += 1
        where = "its first point" if index == 0 else f"sample {index} (rejoined a moving arm)"
        self.get_logger().info(f"started reference_trajectory of {len(ref.y)} points at {where}")
        return True

    # ------------------------------------------------------------------ events

    def _drain_events(self) -> None:
        while True:
            try:
                kind, value = self.events.get_nowait()
            except queue.Empty:
                return
            if kind == "reference":
                self._new_reference(value)
            elif kind == "plan":
                self.plan = value
                if self.pending is not None:
                    self._answer_waiting()
            elif kind == "rejected":
                self.counts["rejected"] += 1
                self._reason(f"rejected {value}; keeping the last valid one", error=True)

    def _new_reference(self, ref: RefData) -> None:
        for same in (self.ref, self.done):
            if same is not None and np.array_equal(ref.y, same.y):
                # the same reference again (a restarted preshaper): keep going / stay put
                self.get_logger().info("reference_trajectory received again, unchanged: ignored")
                return
        self.pending, self.pending_since = ref, time.monotonic()
        self._answer_waiting()

    def _answer_waiting(self) -> None:
        st = self.last
        if self.lockstep and st is not None and st.ns != self.answered_ns:
            self._answer(st)  # the plant is waiting on this state

    def _watchdog(self) -> None:
        if self.ref is None or self.last is None:
            return
        s = self.params.settings
        limit = s.lockstep_timeout if self.lockstep else s.state_timeout_periods * self.period
        silent = time.monotonic() - self.last.wall
        if silent > limit:
            self.follower.stop()
            self.ref, self.pending, self.done = None, None, None
            self.counts["safe_stops"] += 1
            self.stopped = f"joint_states silent for {1e3 * silent:.1f} ms (limit {1e3 * limit:.1f} ms)"
            self._send(self.last.ns, np.zeros(2))
            self._reason(f"safe stop: {self.stopped}; zero command sent, waiting for a new "
                         "reference_trajectory", error=True)

    def _nominal(self, ref: RefData):
        """θ_d along the reference, from the plan it was shaped from (its velocities are the
        plan's, sample for sample; the settle time holds the end), or None."""
        p = self.plan
        if p is None or len(p) > len(ref.y) or not np.array_equal(p.velocities, ref.velocity[:len(p)]):
            return None
        return np.concatenate([p.positions, np.repeat(p.positions[-1:], len(ref.y) - len(p), axis=0)])

    def _make_follower(self) -> ReferenceFollower:
        cfg, s = self.params.config, self.params.settings
        return ReferenceFollower(PDController.from_config(cfg.controller, self.mode), s.start_tolerance,
                                 s.rejoin_speed, s.rejoin_tolerance)

    def _reason(self, text: str, error: bool = False) -> None:
        self.last_reason = text
        (self.get_logger().error if error else self.get_logger().warning)(text)
        self._diagnostics()

    def _diagnostics(self) -> None:
        if self.stopped:
            level, state = DiagnosticStatus.ERROR, "stopped"
        elif self.ref is not None:
            level, state = DiagnosticStatus.OK, "running" if not self.follower.finished else "holding"
        else:
            level, state = DiagnosticStatus.OK, "idle"
        values = {"state": state, "timing": self.params.settings.timing, "mode": self.mode,
                  **{k: str(v) for k, v in self.counts.items()},
                  "index": str(self.follower.index if self.ref is not None else 0),
                  "last_reason": self.last_reason, "stop_reason": self.stopped or ""}
        if not self.lockstep:
            values.update(convert.jitter_values(self.stats.summary()))
        self.diag_pub.publish(convert.diagnostics(self.get_clock().now().to_msg(), "toc_ros/controller",
                                                  level, self.stopped or state, values))


def main(args=None) -> int:
    return runtime.main(ControllerNode, args)


if __name__ == "__main__":
    sys.exit(main())
