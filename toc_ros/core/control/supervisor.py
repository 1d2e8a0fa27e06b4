"""The controller's decisions, without ROS: when a reference starts, rejoins, holds or stops.

`ControlSupervisor` is fed the controller node's events, each with the time the caller gives
it (`now`, s, a monotonic wall clock; the class never reads a clock), and returns `Actions`:
the commands to send with their stamps, the controller_state samples to publish, the log
lines with their level, and a safe stop with its reason. It drives a `ReferenceFollower`.

- A reference starts when the arm is at its first point (`start_tolerance`); otherwise it is
  rejected with the reason and the last valid one is kept. An unchanged repeat of the
  reference running (or, in lock-step, of the one just completed) is ignored.
- A controller that has followed no reference yet and finds the arm moving rejoins the
  reference at the sample whose nominal position (from the plan, `on_plan`) is nearest the
  arm. If the reference came before the plan it waits (no command, no start) until the plan
  comes or `PLAN_WAIT` s have passed since the reference, then times the rejoin by the
  reference's own velocities integrated from its first point.
- ``lockstep``: each state is one step of the simulation and is answered by one command
  stamped with the state's stamp (a repeated stamp gets the same command again); while no
  reference runs nothing is answered, so simulated time stops. After the last sample it stops
  answering: the arm stays at the final state.
- ``realtime``: `tick` runs once per new state (the plant keeps the wall clock) and commands:
  while idle a zero command when `idle_zero` (velocity mode: the servo holds the arm at rest),
  none otherwise (torque mode: zero torque would let an arm under gravity fall; the drive keeps
  its last command, and before the first one the plant's brakes hold the arm); the sample due
  is the one at the state's stamp, so late or missed states do not slow the reference; after
  the end the last sample is held. A reference starts only once the states span
  `start_after_periods` control periods from the first one received: a plant that has just
  started sends its first states in bursts, and a reference started then begins several
  samples behind.
- Watchdog (`check`): while a reference runs, no state for longer than the limit
  (`state_timeout_periods` control periods in real time, `lockstep_timeout` in lock-step) is a
  safe stop: a zero command and the reason; only a new reference starts again.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..config import spec
from ..errors import InputError
from .follower import ReferenceFollower

# a (re)started controller that must rejoin a moving arm waits this long for the plan, whose
# nominal positions time the rejoin, when the reference came first (s, on the caller's clock)
PLAN_WAIT = 1.0
# a reference that has waited this long to start says why (once; s, on the caller's clock)
WAIT_SAY = 2.0

INFO, WARNING, ERROR = "info", "warning", "error"


@dataclass(frozen=True)
class ControllerSettings:
    """The controller's behaviour (the controller node's own parameters, by their bare names)."""

    timing: str = spec("lockstep", doc="lockstep: answer each simulated step; realtime: answer "
                       "each state as it comes (the plant keeps the wall clock)",
                       choices=("lockstep", "realtime"))
    start_tolerance: float = spec(0.005, doc="largest distance of each joint from the reference's "
                                  "first point at which it may start", unit="rad", lo=0.0, lo_open=True)
    rejoin_speed: float = spec(0.05, doc="a controller (re)started while the arm moves faster than "
                               "this rejoins a reference at its nearest sample", unit="rad/s", lo=0.0,
                               lo_open=True)
    rejoin_tolerance: float = spec(0.02, doc="largest distance of each joint from the reference "
                                   "sample a moving arm rejoins", unit="rad", lo=0.0, lo_open=True)
    state_timeout_periods: int = spec(10, doc="realtime: joint_states silent this many control "
                                      "periods stops the arm", lo=1)
    start_after_periods: int = spec(50, doc="realtime: start a reference only once the states span "
                                    "this many control periods from the first one received (a plant "
                                    "that has just started sends its first states in bursts)", lo=0)
    lockstep_timeout: float = spec(1.0, doc="lockstep: joint_states silent this long (wall time) "
                                   "during a motion stops the arm", unit="s", lo=0.0, lo_open=True)
    wait_for_subscribers: int = spec(1, doc="start a reference only once controller_state has this "
                                     "many subscribers (1: the evaluator; 2: and a recorder; 0: "
                                     "start at once), so the run is recorded from its first tick",
                                     lo=0)
    diagnostics_period: float = spec(1.0, doc="wall time between /diagnostics reports", unit="s",
                                     lo=0.0, lo_open=True)
    realtime_priority: int = spec(0, doc="SCHED_FIFO priority of the node's threads, for real time (0: "
                                  "normal scheduling; needs the privilege)", lo=0, hi=99)
    state_publish_period: float = spec(0.01, doc="control time between controller_state messages "
                                       "(the first and last tick of a reference always; 0: every "
                                       "tick)", unit="s", lo=0.0)


@dataclass(frozen=True)
class Command:
    """A command to send: velocity (rad/s) or torque (N m) per joint, stamped `stamp_ns`."""

    stamp_ns: int
    value: np.ndarray


@dataclass(frozen=True)
class StateSample:
    """One controller_state record: the tick stamped `stamp_ns`, `time` s since the reference
    started; the reference sample (y, θ̇_d, T_d), the measured state, the command, and which
    joints the command limit clipped."""

    stamp_ns: int
    time: float
    reference: np.ndarray
    reference_velocity: np.ndarray
    reference_effort: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    command: np.ndarray
    saturated: np.ndarray


@dataclass
class Actions:
    """What the caller does after one event: send `commands`, publish `samples`, log `logs`
    ((level, text), level one of "info", "warning", "error"). `stop` is the reason of a safe
    stop, `started` the sample a reference started at (None when neither happened),
    `completed` that a reference ran to its last sample."""

    commands: list[Command] = field(default_factory=list)
    samples: list[StateSample] = field(default_factory=list)
    logs: list[tuple[str, str]] = field(default_factory=list)
    stop: str | None = None
    started: int | None = None
    completed: bool = False  # a reference ran to its last sample

    @property
    def reported(self) -> bool:
        """True when something went wrong (a warning or error was logged)."""
        return any(level != INFO for level, _ in self.logs)


@dataclass(frozen=True)
class _Reference:
    y: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray


@dataclass(frozen=True)
class _State:
    ns: int
    position: np.ndarray
    velocity: np.ndarray
    now: float


def integrate_velocities(start, velocity, period: float) -> np.ndarray:
    """Positions (n, 2) from `start` (rad) and velocities (n, 2) sampled every `period` s, by the
    trapezoidal rule (exact for velocities linear between samples)."""
    v = np.asarray(velocity, float)
    steps = 0.5 * period * (v[1:] + v[:-1])
    return np.asarray(start, float) + np.concatenate([np.zeros((1, v.shape[1])), np.cumsum(steps, axis=0)])


def check_sample_times(t, period: float, where: str = "reference_trajectory") -> None:
    """Raise InputError unless times `t` (s) are samples every `period` s from 0."""
    t = np.asarray(t, float)
    bad = np.abs(np.diff(t) - period) > 1e-6 * period
    if bad.any() or abs(t[0]) > 1e-9:
        k = int(np.argmax(bad)) + 1 if bad.any() else 0
        raise InputError(f"{where}: points[{k}].time_from_start: expected samples every {period:g} s "
                         "from 0 (the control period)")


class ControlSupervisor:
    """Start, rejoin, hold, watchdog and safe-stop decisions of the controller (module docstring).

    Parameters
    ----------
    settings : ControllerSettings
        Read at each decision; the caller may replace `self.settings` (its `timing` is fixed
        at construction).
    period : float
        Control period, s; reference samples and state stamps are this far apart.
    make_controller : callable
        Returns a fresh `PDController` (current gains) for each reference started.
    may_start : callable, optional
        Asked just before a reference starts: None lets it start, a reason (str) postpones the
        start (to the next state in lock-step, the next tick in real time) and is logged once
        the reference has waited `WAIT_SAY` s.
    joints : int, optional
        Number of joints (the size of a zero command); default 2, the five-bar's.
    idle_zero : bool, optional
        Real time: send a zero command while idle (default; velocity mode), or nothing (torque
        mode).
    """

    def __init__(self, settings: ControllerSettings, period: float, make_controller: Callable,
                 may_start: Callable[[], str | None] | None = None, joints: int = 2, idle_zero: bool = True):
        self.settings = settings
        self.joints = int(joints)
        self.idle_zero = bool(idle_zero)
        self.lockstep = settings.timing == "lockstep"
        self.period = float(period)
        self.period_ns = int(round(self.period * 1e9))
        self.make_controller = make_controller
        self.may_start = may_start or (lambda: None)
        self.follower = self._make_follower()
        self.ref = None            # _Reference being followed
        self.done = None           # the last one completed (lock-step), so a repeat is ignored
        self.pending = None        # _Reference waiting for a state to start on
        self.pending_since = 0.0   # `now` it came
        self.said_waiting = False  # ... and why it has not started yet was logged
        self.plan = None           # (positions, velocities) of the latest plan
        self.fresh = True          # no reference followed yet: a moving arm may be rejoined
        self.stop_reason = None    # reason of the last safe stop
        self.done_reported = False  # real time: the running reference's end was counted
        self.last = None           # newest _State
        self.first_ns = None       # stamp of the first state received
        self.answered_ns = None    # stamp of the last command sent
        self.start_ns = None       # stamp at which the reference's first sample was due
        self.last_command = np.zeros(self.joints)
        self.last_reason = ""
        self.counts = {"ticks": 0, "rejected": 0, "started": 0, "completed": 0, "safe_stops": 0,
                       "bad_states": 0}
        self._out = Actions()

    # ------------------------------------------------------------------ what the caller reads

    @property
    def state(self) -> str:
        """"stopped" (after a safe stop), "running", "holding" (past the end) or "idle"."""
        if self.stop_reason:
            return "stopped"
        if self.ref is not None:
            return "holding" if self.follower.finished else "running"
        return "idle"

    @property
    def waiting(self) -> bool:
        """A reference waits to start (real time: `tick` then needs the clock)."""
        return self.pending is not None

    @property
    def index(self) -> int:
        """The next sample of the running reference (0 when none runs)."""
        return self.follower.index if self.ref is not None else 0

    # ------------------------------------------------------------------ events

    def on_reference(self, y, velocity, effort, now: float) -> Actions:
        """A reference: positions y (n, 2) rad, velocities θ̇_d (n, 2), effort T_d (n, 2), one
        sample per control period."""
        ref = _Reference(np.asarray(y, float), np.asarray(velocity, float), np.asarray(effort, float))
        for same in (self.ref, self.done):
            if same is not None and np.array_equal(ref.y, same.y):
                # the same reference again (a restarted preshaper): keep going / stay put
                self._log(INFO, "reference_trajectory received again, unchanged: ignored")
                return self._flush()
        self.pending, self.pending_since, self.said_waiting = ref, now, False
        self._answer_waiting(now)
        return self._flush()

    def on_plan(self, positions, velocities, now: float) -> Actions:
        """The plan the reference was shaped from: nominal positions θ_d (m, 2) and velocities."""
        self.plan = (np.asarray(positions, float), np.asarray(velocities, float))
        if self.pending is not None:
            self._answer_waiting(now)
        return self._flush()

    def reject(self, reason: str) -> Actions:
        """A reference that could not be read (`reason` names the field)."""
        self.counts["rejected"] += 1
        self._log(ERROR, f"rejected {reason}; keeping the last valid one")
        return self._flush()

    def on_bad_state(self, reason: str) -> Actions:
        """A state that could not be read: counted, said a few times and then now and then."""
        self.counts["bad_states"] += 1
        n = self.counts["bad_states"]
        if n <= 5 or n % 1000 == 0:  # (at 1 kHz: say it a few times, then now and then)
            self._log(WARNING, f"dropped {reason} ({n} so far)")
        return self._flush()

    def on_state(self, stamp_ns: int, position, velocity, now: float) -> Actions:
        """The arm's state stamped `stamp_ns`, received at `now`; lock-step answers it."""
        self.last = _State(int(stamp_ns), np.asarray(position, float), np.asarray(velocity, float), now)
        if self.first_ns is None:
            self.first_ns = self.last.ns
        if self.lockstep:
            self._answer(self.last, now)
        return self._flush()

    def tick(self, now: float, clock_ns: int | None) -> Actions:
        """Real time: one control period on the newest state (the node ticks once per new
        state). `clock_ns` is the clock of the state stamps now, needed only while a reference
        is `waiting` to start (it starts only on a state younger than the timeout); None
        otherwise."""
        st = self.last
        if st is not None:
            limit_ns = self.settings.state_timeout_periods * self.period_ns
            settled = st.ns - self.first_ns >= self.settings.start_after_periods * self.period_ns
            if self.waiting:
                if not settled:
                    self._say_waiting(now, f"the states received span {(st.ns - self.first_ns) / 1e9:.3f} s; "
                                      f"it starts once they span {self.settings.start_after_periods} periods")
                elif clock_ns - st.ns >= limit_ns:
                    self._say_waiting(now, f"the newest state is {(clock_ns - st.ns) / 1e6:.1f} ms old "
                                      f"(limit {limit_ns / 1e6:.1f} ms)")
                else:
                    self._try_start(st, now)
            if self.ref is not None:
                self._control(st)
                if self.follower.finished and not self.done_reported:
                    self.counts["completed"] += 1
                    self.done_reported = self._out.completed = True
                    self._log(INFO, "reference done; holding its last sample")
            elif self.idle_zero:
                self._send(st.ns, np.zeros(self.joints))
        return self._flush()

    def check(self, now: float) -> Actions:
        """Watchdog: a safe stop if a reference runs and no state came for longer than the limit."""
        if self.pending is not None and self.last is None:
            self._say_waiting(now, "no joint_states received yet")
        if self.ref is not None and self.last is not None:
            s = self.settings
            limit = s.lockstep_timeout if self.lockstep else s.state_timeout_periods * self.period
            silent = now - self.last.now
            if silent > limit:
                self.follower.stop()
                self.ref, self.pending, self.done = None, None, None
                self.counts["safe_stops"] += 1
                self.stop_reason = (f"joint_states silent for {1e3 * silent:.1f} ms "
                                    f"(limit {1e3 * limit:.1f} ms)")
                self._out.stop = self.stop_reason
                self._send(self.last.ns, np.zeros(self.joints))
                self._log(ERROR, f"safe stop: {self.stop_reason}; zero command sent, waiting for a new "
                          "reference_trajectory")
        return self._flush()

    # ------------------------------------------------------------------ decisions

    def _answer_waiting(self, now: float) -> None:
        st = self.last
        if self.lockstep and st is not None and st.ns != self.answered_ns:
            self._answer(st, now)  # the plant is waiting on this state

    def _answer(self, st: _State, now: float) -> None:
        """Lock-step: answer state `st` once (a repeated stamp gets the same command again)."""
        if st.ns == self.answered_ns:
            self._send(st.ns, self.last_command)
            return
        if self.pending is not None:
            self._try_start(st, now)  # refused or waiting: a running reference carries on
        if self.ref is None:
            return
        self._control(st)
        if self.follower.finished:
            self.counts["completed"] += 1
            self._out.completed = True
            self._log(INFO, f"reference done after {self.follower.index} ticks; holding the final state "
                      "(lock-step: simulated time stops)")
            self.ref, self.done = None, self.ref
            self.follower.stop()

    def _try_start(self, st: _State, now: float) -> None:
        ref = self.pending
        reason = self.may_start()
        if reason is not None:
            self._say_waiting(now, reason)
            return
        rejoin = self.fresh and self.ref is None
        if (rejoin and self.plan is None and np.max(np.abs(st.velocity)) >= self.settings.rejoin_speed
                and now - self.pending_since < PLAN_WAIT):
            return  # the plan is on its way: rejoin by it
        self.pending = None
        follower = self._make_follower()  # current gains and tolerances
        try:
            index = follower.start_index(ref.y, st.position, st.velocity, rejoin=rejoin,
                                         nominal=self._nominal(ref) if rejoin else None)
        except InputError as exc:
            self.counts["rejected"] += 1
            self._log(ERROR, f"rejected reference_trajectory: {exc}; keeping the last valid one")
            return
        follower.start(ref.y, index)
        self.follower = follower
        self.start_ns = st.ns - index * self.period_ns
        self.ref, self.fresh, self.stop_reason = ref, False, None
        self.done_reported = False  # real time: the end of this reference not yet counted
        self.counts["started"] += 1
        self._out.started = index
        where = "its first point" if index == 0 else f"sample {index} (rejoined a moving arm)"
        self._log(INFO, f"started reference_trajectory of {len(ref.y)} points at {where}")

    def _say_waiting(self, now: float, reason: str) -> None:
        """Log once why the pending reference has not started, when it has waited WAIT_SAY s."""
        if not self.said_waiting and now - self.pending_since >= WAIT_SAY:
            self.said_waiting = True
            self._log(WARNING, f"reference_trajectory received {now - self.pending_since:.1f} s ago, not "
                      f"started yet: {reason}")

    def _control(self, st: _State) -> None:
        if self.lockstep:
            i = self.follower.index
            u = self.follower.tick(st.position)
        else:  # the sample due at the state's time (ticks may be late or missed)
            i = (st.ns - self.start_ns) // self.period_ns
            u = self.follower.tick(st.position, i)
        self._send(st.ns, u)
        self.counts["ticks"] += 1
        ref = self.ref
        every = max(1, int(round(self.settings.state_publish_period / self.period)))
        if i % every and i != len(ref.y) - 1:
            return
        k = min(i, len(ref.y) - 1)
        self._out.samples.append(StateSample(st.ns, i * self.period, ref.y[k], ref.velocity[k],
                                             ref.effort[k], st.position, st.velocity, u,
                                             self.follower.controller.saturated))

    def _nominal(self, ref: _Reference):
        """θ_d along the reference: from the plan it was shaped from (its velocities are the
        plan's, sample for sample; the settle time holds the end), else from the reference's
        own velocities θ̇_d integrated from its first point (the preshaper's correction y − θ_d
        is small at rest, where the motion starts, so this is off by far less than a sample)."""
        if self.plan is not None:
            positions, velocities = self.plan
            if len(positions) <= len(ref.y) and np.array_equal(velocities, ref.velocity[:len(positions)]):
                hold = np.repeat(positions[-1:], len(ref.y) - len(positions), axis=0)
                return np.concatenate([positions, hold])
        return integrate_velocities(ref.y[0], ref.velocity, self.period)

    def _make_follower(self) -> ReferenceFollower:
        s = self.settings
        return ReferenceFollower(self.make_controller(), s.start_tolerance, s.rejoin_speed,
                                 s.rejoin_tolerance)

    def _send(self, ns: int, u) -> None:
        u = np.asarray(u, float)
        self._out.commands.append(Command(ns, u))
        self.last_command = u
        self.answered_ns = ns

    def _log(self, level: str, text: str) -> None:
        if level != INFO:
            self.last_reason = text
        self._out.logs.append((level, text))

    def _flush(self) -> Actions:
        out, self._out = self._out, Actions()
        return out
