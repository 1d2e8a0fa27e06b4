"""plant: the simulated arm, motors, driver and encoders (`core.plant.plant.Plant`).

Subscribes joint_commands, publishes joint_states (encoder position, the driver's velocity
estimate, the motor torque of the period just ended), plant_state (the record the evaluator
scores: true state, torque, driver limits and the command applied, `record_batch` samples a
message) and, in lock-step, /clock. The arm starts at rest at the start of the path.

A serial arm's config (`config_file` with `arm.urdf`, e.g. config/ur5.yaml) runs its
`core.plant.serial_plant.SerialPlant` (geared servos or direct drives, `plant.drive`, in torque
mode) at `plant.level` (geared: ideal or friction; direct: also full), built from the config as
the offline loop builds it (`SerialPlant.from_model`); its messages carry the URDF's n joint
names. It starts at rest at its path's start.

Repetitions: each planned_trajectory that starts at the path's start is a motion; from the
second one on, the plant takes the next trial's friction drift before its next step
(`Plant.new_trial`), as `core.sim.repeat` does offline. Plans that start elsewhere (the return
along the reversed path) leave the trial as it is.

Timing (`timing`, read-only):

- ``lockstep`` (the plant owns the clock): publish the state of step k (stamped k T) and
  /clock, wait for the joint_commands message stamped k T, integrate one period holding it,
  repeat. While no answer comes, simulated time stops; the state of step k is sent again
  every `republish_period` s so that a (re)started controller picks it up.
- ``realtime``: a wall-clock loop at the control period holding the newest command (before
  the first one a serial arm's brakes hold it: `SerialPlant.step(None)`); step k is stamped
  t_0 + k T, and a late loop integrates the periods it missed (the arm does not
  wait), so that simulated time keeps to the wall clock.

A command that is malformed (joint names, sizes) or has a non-finite value in any field
(position, velocity or effort, used by the drive mode or not) is refused as the driver
refuses a bad value (the last valid command is held), counted and logged; a lock-step
command stamped other than the step the plant waits for is stale: ignored, counted and
logged. The logs are rate-limited (the first `LOG_FIRST` of a kind, then every
`LOG_EVERY`-th). A command beyond the driver's limits is saturated by the driver model and
flagged in plant_state; the periods in which the driver's current limiter held a motor at
its rated peak torque are counted per joint. Counts go to /diagnostics.
"""

from __future__ import annotations

import math
import queue
import sys
import time
from dataclasses import dataclass

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from ..core.config import spec
from ..core.errors import InputError
from ..core.model.model import build_model
from ..core.model.motion_check import starts_at
from ..core.plant.plant import Plant
from ..core.sim.timing import PeriodStats
from . import convert, runtime, topics
from .convert import PlantRecord, read_joint_state
from .params import NodeParameters, serial_model
from .wire import JointStateDecoder, JointStateEncoder, encode_clock, trajectory_head

SECTIONS = ("plant", "motor", "driver", "encoder")
MAX_CATCH_UP = 50  # real time: periods a late loop integrates at once before time slips
LOG_FIRST, LOG_EVERY = 5, 1000  # bad commands at 1 kHz: say it a few times, then now and then


@dataclass(frozen=True)
class PlantSettings:
    timing: str = spec("lockstep", doc="lockstep: the plant owns the clock and waits for each "
                       "command; realtime: wall-clock loop at the control period",
                       choices=("lockstep", "realtime"))
    republish_period: float = spec(0.25, doc="lockstep: resend the current state this often (wall "
                                   "time) while no command answers it", unit="s", lo=0.0, lo_open=True)
    publish_clock: bool = spec(True, doc="lockstep: publish /clock at every step")
    record_batch: int = spec(10, doc="samples per plant_state message (sent when full, and at once "
                             "when the simulation waits)", lo=1, hi=1000)
    wait_for_subscribers: int = spec(1, doc="lockstep: take no step before plant_state has this many "
                                     "matched subscriptions (1: the evaluator; 2: and a recorder; 0: "
                                     "step at once), so that a run is recorded from its first step", lo=0)
    diagnostics_period: float = spec(1.0, doc="wall time between /diagnostics reports", unit="s",
                                     lo=0.0, lo_open=True)
    realtime_priority: int = spec(0, doc="SCHED_FIFO priority of the node's threads, for real time (0: "
                                  "normal scheduling; needs the privilege)", lo=0, hi=99)


# the hardware is what it is while the node runs
PARAMETERS = dict(sections=SECTIONS, settings=PlantSettings,
                  read_only=("plant.*", "motor.*", "driver.*", "encoder.*", "timing"), serial_configs=True)


class PlantNode(runtime.GraphNode):
    def __init__(self, **kwargs):
        super().__init__("plant", **kwargs)
        self.params = NodeParameters(self, **PARAMETERS)
        cfg, s = self.params.config, self.params.settings
        model = serial_model(cfg)
        if model is not None:
            from ..core.plant.serial_plant import SerialPlant

            self.names = list(model.arm.joint_names)
            self.plant = SerialPlant.from_model(model, cfg.plant.level)
            self.plant.warm_up(model.path.joint([0.0])[0])  # (the first real-time step on time)
        else:
            self.names = list(cfg.arm.joint_names)
            model = build_model(cfg)
            self.plant = Plant(model, cfg)
        n = len(self.names)
        self.nan_command = (math.nan,) * n
        self.field = "velocity" if self.plant.mode == "velocity" else "effort"
        self.period_ns = int(round(self.plant.period * 1e9))
        self.theta0 = model.path.joint([0.0])[0]
        self.lockstep = s.timing == "lockstep"
        self.counts = {"steps": 0, "malformed_commands": 0, "non_finite_commands": 0, "stale_commands": 0,
                       "republished": 0, "saturated_steps": 0, "resyncs": 0}
        self.last_reason = ""
        self.stats = PeriodStats(self.plant.period)
        self.wall0 = None

        self.encode_state = JointStateEncoder(self.names)
        sizes = (0, n, 0) if self.field == "velocity" else (0, 0, n)
        self.decode_command = JointStateDecoder(self.names, sizes)
        self.truth = PlantRecord(self.names, s.record_batch)
        self.applied = (-1, (0.0,) * n)  # stamp and value of the command in the last period
        self.state_pub = self.create_publisher(JointState, topics.JOINT_STATES, topics.LOOP)
        self.truth_pub = self.create_publisher(Float64MultiArray, topics.PLANT_STATE, topics.RECORD)
        self.clock_pub = self.create_publisher(Clock, topics.CLOCK, topics.CLOCK_QOS)
        self.diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, topics.STATUS)
        self.cmd_sub = self.create_subscription(JointState, topics.JOINT_COMMANDS, lambda m: None,
                                                topics.LOOP, callback_group=runtime.Bypass(), raw=True)
        self.reader = runtime.DirectReader(self, [self.cmd_sub])
        self.motions = 0  # motion plans received: the next one is trial `motions`
        self.trials = queue.SimpleQueue()  # put by the executor thread, taken by the loop before a step
        self.create_subscription(JointTrajectory, topics.PLANNED, self._on_plan, topics.LATCHED, raw=True)
        self.log = runtime.LoopLog(self, f"{self.plant.level} plant, {self.plant.mode} mode, {s.timing}; "
                                         f"arm at the path start {np.round(self.theta0, 6).tolist()} rad")

    # ------------------------------------------------------------------ loops

    def run(self) -> None:
        self.start_background_executor()
        runtime.apply_priority(self, self.params.settings.realtime_priority)
        self.k = 0
        self.m = self.plant.reset(self.theta0)
        if self.lockstep:
            self._run_lockstep()
        else:
            self._run_realtime()

    def _run_lockstep(self) -> None:
        s = self.params.settings
        self._publish()
        resend = time.monotonic() + s.republish_period
        next_diag = time.monotonic()
        gated = s.wait_for_subscribers > 0
        while self.ok():
            if gated:
                if self.truth_pub.get_subscription_count() < s.wait_for_subscribers:
                    time.sleep(0.01)  # commands stay queued until the recorder listens
                    ready = [False]
                else:  # the recorder came after the state was sent: send it again, for it
                    gated = False
                    self._publish()
                    continue
            else:
                # a step takes well under 5 ms: no command by then and the simulation waits, so
                # what it has done so far goes out to the evaluator
                limit = 0.005 if self.truth.rows else 0.05
                ready = self.reader.wait(min(limit, max(0.0, resend - time.monotonic())))
                if not ready[0]:
                    self._flush()
            if ready[0]:
                want = self.k * self.period_ns
                while (data := self.reader.take(self.cmd_sub)) is not None:
                    msg = self._decode(data)
                    if msg is None:
                        continue
                    if msg.ns != want:
                        self._count("stale_commands", f"ignored a stale joint_commands stamped {msg.ns} ns "
                                    f"(the plant waits for the answer to {want} ns)")
                        continue
                    self._step(*self._command(msg))
                    want = self.k * self.period_ns
                    resend = time.monotonic() + s.republish_period
            now = time.monotonic()
            if now >= resend:
                self.counts["republished"] += 1
                self._publish()
                resend = now + s.republish_period
            if now >= next_diag:
                self._diagnostics()
                next_diag = now + s.diagnostics_period

    def _run_realtime(self) -> None:
        """Step k is due at t_0 + k T on the wall clock and stamped so. A late loop catches up
        (the missed periods integrated with the command held, as the physics would not wait),
        up to MAX_CATCH_UP periods; beyond that simulated time slips (counted, resynced)."""
        period = self.plant.period
        # the last valid command (None until the first: the plant's brakes, if any, hold the
        # arm); one received since the last tick
        held, fresh = (-1, None), None
        self.rt_start_ns = self.get_clock().now().nanoseconds
        self._publish()
        t0 = time.monotonic()
        next_diag = t0
        while self.ok():
            deadline = t0 + (self.k + 1) * period
            now = time.monotonic()
            while now < deadline:
                if self.reader.wait(deadline - now)[0]:
                    while (data := self.reader.take(self.cmd_sub)) is not None:
                        if (msg := self._decode(data)) is not None:
                            fresh = self._command(msg)
                now = time.monotonic()
            if not self.ok():
                break
            while (data := self.reader.take(self.cmd_sub)) is not None:  # a late loop has not looked yet
                if (msg := self._decode(data)) is not None:
                    fresh = self._command(msg)
            late = now - deadline
            self.stats.tick(now, late)
            behind = int(late / period)
            if behind > MAX_CATCH_UP:
                self.counts["resyncs"] += 1
                t0 += (behind - MAX_CATCH_UP) * period
                self.rt_start_ns += int(round((behind - MAX_CATCH_UP) * period * 1e9))
                behind = MAX_CATCH_UP
            for i in range(behind + 1):
                # a bad command is refused once, then the last valid one is held
                self._step(*(held if fresh is None else fresh), states=i == behind)
                if fresh is not None and all(map(math.isfinite, fresh[1])):
                    held = fresh
                fresh = None
            if now >= next_diag:
                self._diagnostics()
                next_diag = now + self.params.settings.diagnostics_period

    # ------------------------------------------------------------------ steps

    def _decode(self, data: bytes):
        """The JointStateData of a serialized joint_commands message, or None (counted as
        malformed) when the bytes are not a JointState."""
        try:
            return self.decode_command(data, "joint_commands")
        except InputError as exc:
            self._malformed(exc)
            return None

    def _command(self, msg):
        """(stamp, command) of a decoded joint_commands message; NaN (refused by the plant)
        when malformed or when any of its fields holds a non-finite value."""
        for f in ("position", "velocity", "effort"):
            v = getattr(msg, f)
            if not all(map(math.isfinite, v)):
                self._count("non_finite_commands", f"refused joint_commands: {f}: non-finite value "
                            f"{list(v)} (holding the last valid command)")
                return msg.ns, self.nan_command
        try:
            (u,) = read_joint_state(msg, self.names, (self.field,), "joint_commands", finite=False)
        except InputError as exc:
            self._malformed(exc)
            return msg.ns, self.nan_command
        return msg.ns, tuple(u.tolist())

    def _malformed(self, exc: InputError) -> None:
        self._count("malformed_commands", f"refused {exc} (holding the last valid command)")

    def _count(self, kind: str, reason: str) -> None:
        """Count a bad command of `kind`; log it the first LOG_FIRST times, then every
        LOG_EVERY-th time."""
        n = self.counts[kind] = self.counts[kind] + 1
        self.last_reason = reason
        if n <= LOG_FIRST or n % LOG_EVERY == 0:
            self.log.warning(f"{reason} ({n} {kind.replace('_', ' ')} so far)")

    def _on_plan(self, data: bytes) -> None:
        """A motion plan (it starts at the path's start): the next repetition's trial. Only the
        first point is read, from the bytes: taking a plan as a message object holds the GIL
        for about 11 ms (the default plan's 1171 points), a stall of the 1 kHz loop."""
        try:
            first = trajectory_head(data, topics.PLANNED)[2]
        except InputError:
            return
        if not starts_at(first, self.theta0):
            return
        if self.motions > 0:
            self.trials.put(self.motions)
        self.motions += 1

    def _step(self, command_ns: int, command, states: bool = True) -> None:
        if self.wall0 is None:
            self.wall0 = time.monotonic()
        while not self.trials.empty():
            trial = self.trials.get()
            self.plant.new_trial(trial)
            self.log.info(f"motion {trial + 1}: the friction drift of trial {trial}")
        refused = self.m.refused
        self.m = self.plant.step(command)
        self.k += 1
        self.counts["steps"] += 1
        if self.m.refused > refused or command is None:  # refused (`_command` said why), or none yet
            self.applied = (command_ns, self.applied[1])
        else:
            self.applied = (command_ns, command)
        if self.m.saturated.any():
            self.counts["saturated_steps"] += 1
        self._publish(states)

    def _publish(self, states: bool = True) -> None:
        """Step k's state: joint_states (unless catching up), /clock (lock-step), the record."""
        m = self.m
        ns = self.k * self.period_ns + (0 if self.lockstep else self.rt_start_ns)
        if states:  # first: the controller is waiting for it
            self.state_pub.publish(self.encode_state(ns, m.position, m.velocity, m.torque))
        if self.lockstep and self.params.settings.publish_clock:
            self.clock_pub.publish(encode_clock(ns))
        if self.truth.add(ns, self.applied[0], m.theta, m.theta_dot, m.torque, m.saturated, self.applied[1]):
            self._flush()

    def _flush(self) -> None:
        msg = self.truth.take()
        if msg is not None:
            self.truth_pub.publish(msg)

    def _diagnostics(self) -> None:
        m = self.m
        values = {"level": self.plant.level, "mode": self.plant.mode,
                  "timing": self.params.settings.timing, "simulated_time_s": f"{m.t:.3f}",
                  "refused_commands": str(m.refused), **{k: str(v) for k, v in self.counts.items()},
                  **{f"current_limited_steps.{n}": str(int(c)) for n, c in zip(self.names, m.limited)},
                  "last_reason": self.last_reason}
        if self.wall0 is not None and self.lockstep:
            wall = time.monotonic() - self.wall0
            values["real_time_factor"] = f"{m.t / wall:.3f}" if wall > 0 else "0"
        if not self.lockstep:
            values.update(convert.jitter_values(self.stats.summary()))
        level = DiagnosticStatus.WARN if m.refused else DiagnosticStatus.OK
        self.diag_pub.publish(convert.diagnostics(self.get_clock().now().to_msg(), "toc_ros/plant",
                                                  level, self.last_reason or "running", values))


def main(args=None) -> int:
    return runtime.main(PlantNode, args)


if __name__ == "__main__":
    sys.exit(main())
