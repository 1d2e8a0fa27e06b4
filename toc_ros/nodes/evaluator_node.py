"""evaluator: the run's tracking and geometric errors, computed as the offline runner does.

Subscribes planned_trajectory and reference_trajectory (latched), plant_state (per sample
the true state, torque and driver limits, and the command applied with the stamp of the
state it answered; in batches) and controller_state (which marks where a motion starts:
stamp − time_from_start); it only listens, so it is never in the loop's path. A tick's
reference is the reference sample due at it, and the controller's limit is taken as active
where the command sits at ±`controller.command_limit` (`torque_limit` in torque mode),
where the PD's clip puts it.
The records go into a `core.sim.recorder.RunRecorder`, and when the reference (settle time
included) is covered, the run is scored and written by `core.sim.report` (`summary`,
`write_run_csv`), the functions behind `toc-ros simulate --json` and `--csv`. A plant sample
older than the newest one is a new simulation (a restarted plant): the old one's records
are dropped and its next motion is scored as a new one.

Only motions are scored: a plan that does not start at the path's start (the return along the
reversed path between repetitions) is not, and a motion is scored against its own reference
(the reference's velocities are the plan's). The summaries are numbered by `repetition`.

A serial arm's config (`config_file` with `arm.urdf`, e.g. config/ur5.yaml) is scored in joint
space (`core.sim.report.serial_summary`, `metrics.joint_metrics`: per joint and as the
joint-space distance, rad) on its n joints, and at its tool point (`metrics.tool_metrics`:
tracking and geometric errors, mm); no tracking_error messages and no run.csv for it
(summary.json and summaries.jsonl are written).

Live: tracking_error (geometry_msgs/Vector3Stamped: x = tip tracking error, y = geometric
error, both m; z = time since the start, s) every `live_period` s of simulated time. At the
end of each motion: the summary on /diagnostics (key-values), one JSON line in the log, and
with `output_dir` the files summary.json and run.csv, and one line per motion in
summaries.jsonl.
"""

from __future__ import annotations

import collections
import json
import os
import queue
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Vector3Stamped
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from ..core.config import spec
from ..core.control.controller import PDGains
from ..core.errors import TocError
from ..core.model.model import build_model
from ..core.model.motion_check import starts_at
from ..core.sim import metrics, report
from ..core.sim.recorder import RunRecorder
from . import convert, runtime, topics
from .convert import msg_to_trajectory, read_record, read_trajectory, rejected, stamp
from .params import NodeParameters, serial_model
from .wire import trajectory_head

NS = 1_000_000_000


@dataclass(frozen=True)
class EvaluatorSettings:
    timing: str = spec("lockstep", doc="lockstep: every sample must be there, one period apart; "
                       "realtime: samples as they came", choices=("lockstep", "realtime"))
    live_period: float = spec(0.1, doc="simulated time between tracking_error messages (each costs "
                              "a closest-point search on the path, about 1 ms)", unit="s", lo=0.0,
                              lo_open=True)
    output_dir: str = spec("", doc="directory for summary.json and run.csv of each motion ('' = none)")
    mode_label: str = spec("", doc="name of the run's mode for the summary (pd, preshape, "
                           "preshape-friction, trapezoid; '' = unknown)")


# limits, plant level and drive are labels of the summary; the controller's limits and period
# are needed to read the record
PARAMETERS = dict(sections=("limits", "plant", "controller"), settings=EvaluatorSettings,
                  read_only=("controller.*", "timing"),
                  include=("limits.*", "plant.level", "controller.mode", "controller.period",
                           "controller.command_limit", "controller.torque_limit"), serial_configs=True)


class EvaluatorNode(runtime.GraphNode):
    def __init__(self, **kwargs):
        super().__init__("evaluator", **kwargs)
        self.params = NodeParameters(self, **PARAMETERS)
        cfg = self.params.config
        self.model = serial_model(cfg)
        self.serial = self.model is not None
        if self.serial:
            from ..core.model.motion_check import MotionLimits

            self.names = list(self.model.arm.joint_names)
            self.limits = MotionLimits.from_serial_model(self.model)
            self.limit = PDGains.from_config(self.model.config.controller, "torque").limit
        else:
            self.model = build_model(cfg)
            self.names = list(cfg.arm.joint_names)
            self.limits = cfg
            self.limit = PDGains.from_config(cfg.controller).limit
        n = self.n = len(self.names)
        # plant_state columns (convert.record_columns): stamps, then n each of theta, theta_dot,
        # torque, driver_limit, command
        self.cols = [slice(2 + k * n, 2 + (k + 1) * n) for k in range(5)]
        self.start_theta = self.model.path.joint([0.0])[0]
        self.period = cfg.controller.period
        self.period_ns = int(round(self.period * NS))
        self.plan = None          # Trajectory
        self.reference = None     # TrajectoryArrays
        self.recorder = None
        # recent records: a motion whose plan or reference is still being read starts late
        self.history = collections.deque(maxlen=20000)
        self.start_ns = None      # where the latest motion started
        self.start_sample = None  # (index, y) of the first controller_state of that reference
        self.finished_start = None  # ... and the last one scored
        self.last_sample_ns = -1  # stamp of the newest plant sample: one older is a new simulation
        self.scored = None        # (plan, reference) of the motion being recorded
        self.next_live = 0
        self.wall = None
        self.reports = {}  # latest /diagnostics key-values of the plant and the controller
        self.summaries = 0
        self.events = queue.SimpleQueue()

        self.live_pub = self.create_publisher(Vector3Stamped, topics.TRACKING_ERROR, topics.STATUS)
        self.diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, topics.STATUS)
        bypass = runtime.Bypass()
        # both read as bytes (nodes/wire.py): building their messages in Python cost the
        # evaluator a tenth of a core, which the lock-step pair needs
        self.plant_sub = self.create_subscription(Float64MultiArray, topics.PLANT_STATE, lambda m: None,
                                                  topics.RECORD, callback_group=bypass, raw=True)
        self.ctrl_sub = self.create_subscription(JointTrajectory, topics.CONTROLLER_STATE, lambda m: None,
                                                 topics.RECORD, callback_group=bypass, raw=True)
        self.create_subscription(JointTrajectory, topics.PLANNED, self._on_plan, topics.LATCHED, raw=True)
        self.create_subscription(JointTrajectory, topics.REFERENCE, self._on_reference, topics.LATCHED,
                                 raw=True)
        self.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self._on_diagnostics, topics.STATUS)
        self.reader = runtime.DirectReader(self, [self.ctrl_sub, self.plant_sub])
        if not self.serial:  # the path's closest-point search grid (15 ms) now, not at the first
            # live tracking error in the first motion; after the subscriptions, which the plant's
            # and the controller's wait_for_subscribers wait for
            self.model.path.closest_s(self.model.path.tip([0.0]))
        # (also pays rclpy's first-log scan of the loaded modules here, not at a motion's start)
        self.get_logger().info(f"scoring the motions of {n} joints ({', '.join(self.names)}); waiting for a "
                               "plan and a reference_trajectory")

    # ------------------------------------------------------------------ executor thread

    def _on_plan(self, msg) -> None:
        try:
            self.events.put(("plan", msg_to_trajectory(msg, self.names, "planned_trajectory",
                                                             self.limits)))
        except TocError as exc:
            self.get_logger().error(rejected("planned_trajectory", exc, "keeping the last plan"))

    def _on_reference(self, msg) -> None:
        try:
            self.events.put(("reference", read_trajectory(msg, self.names, "reference_trajectory",
                                                                self.limits)))
        except TocError as exc:
            self.get_logger().error(rejected("reference_trajectory", exc, "keeping the last one"))

    def _on_diagnostics(self, msg) -> None:
        for s in msg.status:
            if s.name in ("toc_ros/plant", "toc_ros/controller"):
                self.reports[s.name.split("/")[1]] = {kv.key: kv.value for kv in s.values}

    # ------------------------------------------------------------------ main loop

    def run(self) -> None:
        self.start_background_executor()
        take = self.reader.take
        while self.ok():
            ready = self.reader.wait(0.1)
            self._drain_events()
            if ready[0]:
                while (data := take(self.ctrl_sub)) is not None:
                    try:
                        since_ns, ns, y = trajectory_head(data, "controller_state")
                    except TocError as exc:
                        self.get_logger().error(f"dropped {exc}")
                        continue
                    self._motion_at(ns - since_ns, since_ns // self.period_ns, y)
            if ready[1]:
                while (msg := take(self.plant_sub)) is not None:
                    self._record(msg)
            if self.recorder is not None and self.recorder.complete:
                self._finish()

    def _drain_events(self) -> None:
        while True:
            try:
                kind, value = self.events.get_nowait()
            except queue.Empty:
                return
            setattr(self, "plan" if kind == "plan" else "reference", value)
            if self.recorder is None and self.start_ns is not None:
                self._start()  # a motion was waiting for these

    def _motion_at(self, start_ns: int, index: int, y) -> None:
        """controller_state says a reference started at `start_ns` and followed its sample
        `index`, y (a rejoin keeps the start; in real time the estimate wanders within a period)."""
        for known in (self.start_ns, self.finished_start):
            if known is not None and abs(start_ns - known) < self.period_ns:
                return
        self.start_ns, self.start_sample = start_ns, (index, y)
        self.wall = time.monotonic()
        self._start()

    def _scorable(self) -> bool:
        """The plan is a motion (from the path's start) and the reference is made from it."""
        plan, ref = self.plan, self.reference
        if plan is None or ref is None:
            return False
        n = len(plan.t)
        k, y = self.start_sample
        return (starts_at(plan.theta[0], self.start_theta) and len(ref.velocities) >= n
                and np.array_equal(ref.velocities[:n], plan.theta_dot)
                and k < len(ref.positions) and np.array_equal(ref.positions[k], y))

    def _start(self) -> None:
        """A recorder for the motion that started at `start_ns`, fed with what came so far."""
        if not self._scorable():
            self.recorder = None  # starts when both have been read (a return is never scored)
            return
        ns = self.start_ns
        self.scored = (self.plan, self.reference)  # what this motion is scored against
        self.recorder = RunRecorder(len(self.reference), self.period, ns)
        self.next_live = ns
        for row in self.history:
            self._add(row)
        self.get_logger().info(f"motion started at t = {ns / NS:.3f} s: {len(self.reference)} ticks")

    def _record(self, msg) -> None:
        try:
            rows = read_record(msg, self.names)
        except TocError as exc:
            self.get_logger().error(f"dropped {exc}")
            return
        # rows as lists of floats: slicing numpy rows costs more than the whole loop (the
        # evaluator shares the 2 cores with the lock-step pair)
        for row in rows.tolist():
            if row[0] < self.last_sample_ns:
                self._plant_restarted(row[0])
            self.last_sample_ns = row[0]
            self.history.append(row)
            if self.recorder is not None:
                self._add(row)

    def _plant_restarted(self, ns: float) -> None:
        """A sample older than the newest one: the plant started a new simulation (its clock
        starts again at 0). The records of the old one are dropped, with a motion still open
        on it, and a motion on the new one is a new motion even where it starts at the same
        stamp as the one scored last."""
        if self.recorder is not None:
            self.get_logger().warning(f"the plant started a new simulation (sample at t = {ns / NS:.3f} s "
                                      f"after t = {self.last_sample_ns / NS:.3f} s): the motion started at "
                                      f"t = {self.start_ns / NS:.3f} s is not scored")
        else:
            self.get_logger().info(f"the plant started a new simulation at t = {ns / NS:.3f} s")
        self.history.clear()
        self.recorder, self.start_ns, self.finished_start = None, None, None

    def _add(self, row) -> None:
        """One plant_state row (list of floats): the sample, and the tick whose command led to it."""
        rec = self.recorder
        ns, cmd_ns = int(row[0]), int(row[1])
        c_theta, c_dot, c_torque, c_limit, c_cmd = self.cols
        theta, u = row[c_theta], row[c_cmd]
        rec.add_sample(ns, theta, row[c_dot], row[c_torque], tuple(x > 0.5 for x in row[c_limit]))
        if cmd_ns >= rec.start_ns:
            index = (cmd_ns - rec.start_ns) // self.period_ns
            y = self.scored[1].positions[min(index, rec.n - 1)]
            rec.add_tick(index, cmd_ns, y, u, tuple(abs(v) >= lim for v, lim in zip(u, self.limit)))
        if not self.serial and ns >= self.next_live and ns >= rec.start_ns:
            t = (ns - rec.start_ns) / NS
            theta = np.array(theta)
            track, geom = metrics.tip_errors(self.model, theta[None], metrics.nominal_at(self.scored[0], [t]))
            live = Vector3Stamped()
            live.header.stamp = stamp(ns)
            live.vector.x, live.vector.y, live.vector.z = float(track[0]), float(geom[0]), t
            self.live_pub.publish(live)
            self.next_live = ns + int(round(self.params.settings.live_period * NS))

    # ------------------------------------------------------------------ end of a motion

    def _finish(self) -> None:
        rec, self.recorder = self.recorder, None
        self.finished_start, self.start_ns = self.start_ns, None
        # a later motion of this simulation starts at this one's last sample or after it
        kept = [row for row in self.history if row[0] >= rec.end_ns]
        self.history.clear()
        self.history.extend(kept)
        wall = time.monotonic() - self.wall
        s = self.params.settings
        plan, reference = self.scored
        cfg = self.params.config
        try:
            run = rec.result(self.model, plan.duration, lockstep=s.timing == "lockstep")
            if self.serial:
                out = report.serial_summary(self.model, plan, run, mode=s.mode_label or None,
                                            plant=cfg.plant.level, loop_wall_time=wall, timing=s.timing)
            else:
                out = report.summary(self.model, plan, run, reference.effort, mode=s.mode_label or None,
                                     plant=cfg.plant.level, torque_limit=max(cfg.limits.torque_max),
                                     drive=cfg.controller.mode, quantisation=True, loop_wall_time=wall,
                                     timing=s.timing)
        except TocError as exc:
            self.get_logger().error(f"motion not scored: {exc}")
            return
        out.update({"real_time_factor": out["simulated_time_s"] / wall if wall > 0 else None,
                    "samples": run.meta["samples"], "source": "ros"})
        plant, ctrl = self.reports.get("plant", {}), self.reports.get("controller", {})
        if "refused_commands" in plant:
            out["refused_commands"] = int(plant["refused_commands"])
        for who, rep in (("plant", plant), ("controller", ctrl)):
            if "jitter_json" in rep:  # real time: period jitter as of the node's last report
                out[f"{who}_jitter"] = json.loads(rep["jitter_json"])
        if "safe_stops" in ctrl:
            out["controller_safe_stops"] = int(ctrl["safe_stops"])
        self.summaries += 1
        out["repetition"] = self.summaries
        line = json.dumps(out, allow_nan=False)
        self.get_logger().info(f"motion complete: {line}")
        self._publish_summary(out)
        if s.output_dir:
            self._write(Path(s.output_dir), out, run, plan, reference.effort)

    def _publish_summary(self, out: dict) -> None:
        values = {"motion_complete": "true", "json": json.dumps(out),
                  **{k: json.dumps(v) for k, v in out.items()}}
        self.diag_pub.publish(convert.diagnostics(self.get_clock().now().to_msg(), "toc_ros/evaluator",
                                                  DiagnosticStatus.OK, "motion complete", values))

    def _write(self, out_dir: Path, summary: dict, run, plan, target) -> None:
        try:
            out_dir.mkdir(parents=True, exist_ok=True)
            # the records carry no encoder readings: the run's positions are the true state
            if not self.serial:  # (its columns are the five-bar's tip errors)
                report.write_run_csv(out_dir / "run.csv", self.model, plan, run, target, encoder=False)
            with open(out_dir / "summaries.jsonl", "a") as fh:
                fh.write(json.dumps(summary, allow_nan=False) + "\n")
            tmp = out_dir / ".summary.json.tmp"
            tmp.write_text(json.dumps(summary, indent=2, allow_nan=False) + "\n")
            os.replace(tmp, out_dir / "summary.json")  # appears whole, for whoever waits on it
        except OSError as exc:
            self.get_logger().error(f"cannot write to output_dir {str(out_dir)!r}: {exc}")


def main(args=None) -> int:
    return runtime.main(EvaluatorNode, args)


if __name__ == "__main__":
    sys.exit(main())
