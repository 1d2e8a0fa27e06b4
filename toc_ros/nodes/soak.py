"""Soak of the lock-step node graph (not a test): `python -m toc_ros.nodes.soak`.

The five nodes run for `--minutes` of wall time in lock-step; `--replans` times, evenly
spread, the plant is restarted (the arm back at the path start) and the planner's torque
limit is changed through its parameters (alternately `--limits` values), so that the planner
replans, the preshaper reshapes and a new motion runs and is scored. It prints the resident
memory (VmRSS) of each node process at its start (once its first motion is scored; for the
plant, of the first instance) and at the end (the last instance), the motions scored, and
the warnings and errors in the logs.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient

from .graph import NODES, DomainClaim, NodeGraph, isolated_env
from .launch_tools import params as launch_params
from .service_call import call_until_answered


def rss_mb(pid: int) -> float:
    """Resident set size of process `pid` in MB (Linux /proc)."""
    with open(f"/proc/{pid}/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    raise OSError(f"no VmRSS for process {pid}")


def node_rss(graph: NodeGraph) -> dict:
    """RSS (MB) of each running node process."""
    return {key: round(rss_mb(p.pid), 1) for key, p in graph.procs.items() if p.poll() is None}


LOG_WORDS = ("ERROR", "WARN", "Traceback", "terminate called")  # what a log line worth a look holds


def log_lines(graph: NodeGraph, key: str, words=LOG_WORDS) -> list[str]:
    return [line for line in graph.log(key).splitlines() if any(w in line for w in words)]


def set_torque_limit(domain_id: int, limit: float, timeout: float = 30.0) -> None:
    """Set the planner's ±`limit` torque limits through its parameter service."""
    os.environ.update({k: v for k, v in isolated_env(domain_id).items()
                       if k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")})
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node("toc_ros_soak", context=context)
        client = AsyncParameterClient(node, "planner")
        if not client.wait_for_services(timeout):
            raise RuntimeError("planner: parameter services not available")
        values = [Parameter("limits.torque_max", Parameter.Type.DOUBLE_ARRAY, [limit, limit]),
                  Parameter("limits.torque_min", Parameter.Type.DOUBLE_ARRAY, [-limit, -limit])]
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        result = call_until_answered(executor, lambda: client.set_parameters_atomically(values),
                                     timeout, "planner set_parameters_atomically")
        if not result.result.successful:
            raise RuntimeError(f"planner refused torque limit {limit}: "
                               f"{result.result.reason}")
    finally:
        rclpy.try_shutdown(context=context)


def scored(graph: NodeGraph) -> int:
    return graph.log("evaluator").count("motion complete:")


def wait_for_motions(graph: NodeGraph, count: int, timeout: float) -> bool:
    """True once the evaluator has scored `count` motions, False after `timeout` s."""
    end = time.monotonic() + timeout
    while scored(graph) < count:
        for key, p in graph.procs.items():
            if p.poll() is not None:
                raise RuntimeError(f"node {key} ended (code {p.returncode}):\n{graph.log(key)[-2000:]}")
        if time.monotonic() > end:
            return False
        time.sleep(0.2)
    return True


def soak(minutes: float, replans: int, plant: str, limits: tuple[float, float], progress,
         out_dir: str | None = None) -> dict:
    with DomainClaim() as claim, tempfile.TemporaryDirectory(prefix="toc_ros_soak_") as tmp:
        tmp = out_dir or tmp
        with NodeGraph(tmp, claim.id) as g:
            params = launch_params("preshape-friction", None, plant, "lockstep", tmp)
            params = params["/**"]["ros__parameters"]
            p = g.write_params(params)
            t0 = time.monotonic()
            g.start_all(p, nodes=[n for n in NODES if n != "planner"] + ["planner"])
            if not wait_for_motions(g, 1, 180):
                raise RuntimeError(f"the first motion was not scored:\n{g.log('evaluator')[-2000:]}")
            start = node_rss(g)
            progress(f"first motion scored; RSS MB {start}")
            plant_rss, missed = [], 0
            for i in range(replans):
                due = t0 + 60.0 * minutes * (i + 1) / (replans + 1)
                time.sleep(max(0.0, due - time.monotonic()))
                plant_rss.append(node_rss(g).get("plant"))
                restarts = g.log("evaluator").count("the plant started a new simulation")
                g.stop("plant")
                g.start("plant", p)  # (its log is appended to the first one's)
                end = time.monotonic() + 60
                while (g.log("evaluator").count("the plant started a new simulation") == restarts
                       and time.monotonic() < end):
                    time.sleep(0.1)
                time.sleep(1.0)  # the controller has the new plant's first state before the new plan
                before = scored(g)
                set_torque_limit(claim.id, limits[(i + 1) % 2])
                ok = wait_for_motions(g, before + 1, 60)
                missed += not ok
                progress(f"replan {i + 1} of {replans}: motion at ±{limits[(i + 1) % 2]:g} N m "
                         f"{'scored' if ok else 'NOT scored within 60 s'}")
            time.sleep(max(0.0, t0 + 60.0 * minutes - time.monotonic()))
            end = node_rss(g)
            logs = {k: log_lines(g, k) for k in g.procs}
            wall = time.monotonic() - t0
            return {"minutes": round(wall / 60.0, 2), "replans": replans, "plant": plant,
                    "motions_scored": scored(g), "replans_not_scored": missed,
                    "rss_start_mb": start, "rss_end_mb": end, "plant_rss_before_restarts_mb": plant_rss,
                    "warnings_and_errors": {k: len(v) for k, v in logs.items()},
                    "tracebacks": sum(g.log(k).count("Traceback") for k in g.procs),
                    "last_lines": {k: v[-3:] for k, v in logs.items() if v}}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m toc_ros.nodes.soak", description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--replans", type=int, default=10)
    ap.add_argument("--plant", default="friction")
    ap.add_argument("--limits", type=float, nargs=2, default=(10.0, 11.0), metavar=("NM", "NM"))
    ap.add_argument("--out", metavar="DIR", default=None, help="keep the nodes' logs in DIR")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    if not (args.minutes > 0 and args.replans >= 0):
        ap.error("--minutes must be > 0 and --replans >= 0")
    out = soak(args.minutes, args.replans, args.plant, tuple(args.limits),
               lambda m: print(f"soak: {m}", file=sys.stderr, flush=True), args.out)
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print(f"{out['minutes']} min, {out['replans']} replans, {out['motions_scored']} motions scored, "
              f"{out['tracebacks']} tracebacks")
        for key in out["rss_end_mb"]:
            print(f"{key:<12} RSS {out['rss_start_mb'].get(key)} MB at start, {out['rss_end_mb'][key]} MB "
                  f"at end; {out['warnings_and_errors'].get(key, 0)} warning/error lines")
    return 0


if __name__ == "__main__":
    sys.exit(main())
