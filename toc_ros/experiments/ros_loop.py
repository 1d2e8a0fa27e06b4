"""`--ros`: the closed-loop cases through the ROS node graph in lock-step.

Each run launches the five nodes (planner, preshaper, controller, plant, evaluator) and the
recorder as processes with `nodes.graph.NodeGraph` and the parameters `scripts/launch.sh` uses
(`nodes.launch_tools.params`), forked by default from one fork server that imported the nodes
once (`nodes.forker`: a launch then costs no imports), waits for the evaluator's summary
(`metrics.evaluate` on the recorded run) and stops the nodes. The table's numbers are the
graph's. The evaluator's CSV has no velocities, so the figures are drawn from the offline
runner's run of the same inputs, and the offline metrics are kept beside the graph's for the
report's comparison. Node logs, params.yaml, summary.json, run.csv and run.mcap (unless
`record` is off) of each run stay in DIR/ros/.
"""

from __future__ import annotations

import os
import shutil
import time
from pathlib import Path

from ..core.errors import TocError
from .cases import LoopRun, offline_loop

RUN_TIMEOUT = 180.0  # s of wall time for one launch (start-up, the motion, the summary)
NOT_SCORED = "not scored"  # the evaluator's log when it missed the start of the motion
ATTEMPTS = 2  # launches per run: a missed start is retried once


class RosUnavailable(TocError, RuntimeError):
    """The ROS back end of the experiments cannot run (no rclpy, a node failed, a timeout)."""


class RosLoop:
    """Loop back end: one lock-step launch of the node graph per closed-loop run.

    `overhead_s` is the a priori cost of a launch beyond the offline run (for progress).

    Parameters
    ----------
    out_dir : the experiments' output directory (runs go into out_dir/ros/NN_mode)
    config_file : the YAML config the nodes load (None: the default)
    domain_id : ROS_DOMAIN_ID of the runs (default: one from 20..59 by process id)
    fork : fork the nodes from a fork server (False: each node a new `python -m` process)
    record : run the recorder beside the nodes (run.mcap in each run's directory)
    """

    # s: six node processes start, discover each other and plan; then the motion in lock-step
    # (measured per launch on 2 cores: 2-4 s forked, 5-6 s started as `python -m`)
    FORKED_OVERHEAD_S, SPAWNED_OVERHEAD_S = 3.0, 6.0

    def __init__(self, out_dir, config_file: str | None = None, domain_id: int | None = None,
                 timeout: float = RUN_TIMEOUT, fork: bool = True, record: bool = True):
        try:
            from ..nodes.forker import NodeForker
            from ..nodes.graph import NodeGraph  # noqa: F401  (needs rclpy's message packages)
            from ..nodes.launch_tools import params  # noqa: F401
        except ImportError as exc:
            raise RosUnavailable(f"--ros: the ROS node graph cannot be imported ({exc}); source ROS 2 "
                                 "Jazzy (scripts/setup_venv.sh) or run without --ros") from None
        self.out = Path(out_dir) / "ros"
        if self.out.is_dir():  # our own subdirectory: logs of an earlier run would mislead
            shutil.rmtree(self.out)
        self.config_file = str(Path(config_file).resolve()) if config_file else None
        self.domain = domain_id if domain_id is not None else 20 + os.getpid() % 40
        self.timeout = timeout
        self.forker = NodeForker() if fork else None
        self.overhead_s = self.FORKED_OVERHEAD_S if fork else self.SPAWNED_OVERHEAD_S
        self.record = record
        self.count = 0

    def __call__(self, model, mode, plant, torque_limit, motion_time, accel) -> LoopRun:
        from ..nodes.graph import NodeGraph
        from ..nodes.launch_tools import params as launch_params

        self.count += 1
        for attempt in range(1, ATTEMPTS + 1):
            run_dir = self.out / f"{self.count:02d}_{mode}" / f"attempt{attempt}"
            p = launch_params(mode, torque_limit, plant, "lockstep", str(run_dir))["/**"]["ros__parameters"]
            p["trapezoid_accel"] = float(accel)
            if motion_time is not None:
                p["motion_time"] = float(motion_time)
            if self.config_file:
                p["config_file"] = self.config_file
            # plant and controller wait for the evaluator (and the recorder)
            p["wait_for_subscribers"] = 2 if self.record else 1
            try:
                with NodeGraph(run_dir, self.domain, forker=self.forker) as graph:
                    if self.record:
                        graph.start("recorder", ros_args=["-p", f"output:={run_dir / 'run.mcap'}"])
                    graph.start_all(graph.write_params(p))
                    summary = self._wait(graph, run_dir)
            except RuntimeError as exc:  # a node died or no summary came
                raise RosUnavailable(f"--ros: run {self.count} ({mode}) failed: {str(exc)[:2000]} "
                                     f"(logs in {run_dir})") from None
            if summary is not None:
                break
        else:
            raise RosUnavailable(f"--ros: run {self.count} ({mode}): the evaluator missed the start of the "
                                 f"motion {ATTEMPTS} times (it started before the plan and reference "
                                 f"reached the evaluator; logs in {run_dir.parent})")
        offline = offline_loop(model, mode, plant, torque_limit, motion_time, accel)
        missing = [k for k in offline.metrics if k not in summary]
        if missing:
            raise RosUnavailable(f"--ros: the evaluator's summary lacks {', '.join(missing)} ({run_dir})")
        return LoopRun(offline.sim, {k: summary[k] for k in offline.metrics}, offline.metrics)

    def _wait(self, graph, run_dir: Path) -> dict | None:
        """The evaluator's summary; None at once when it logged that it missed the start."""
        path = run_dir / "summary.json"
        end = time.monotonic() + self.timeout
        while not path.exists():
            if NOT_SCORED in graph.log("evaluator"):
                return None
            if time.monotonic() > end:
                raise RuntimeError(f"no evaluator summary after {self.timeout:g} s")
            for key in list(graph.procs):
                if not graph.alive(key):
                    raise RuntimeError(f"node {key} ended early; its log:\n{graph.log(key)[-2000:]}")
            time.sleep(0.05)
        return graph.summary(1.0)
