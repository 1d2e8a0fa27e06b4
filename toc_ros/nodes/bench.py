"""Speed of the node graph, measured in one run (not a test): `python -m toc_ros.nodes.bench`.

1. The bare rclpy round trip between two processes on the same host: a JointState out, a
   JointState back, each side blocking on its one subscription (the floor of any lock-step
   loop; the best a 1 kHz lock-step loop can do is this rate / 1000 times real time); with
   the messages serialized by `wire` (as the plant and the controller do) and, for
   comparison, as message objects converted by rclpy.
2. The lock-step loop with all five nodes in separate processes, per plant level: the
   simulated time of the motion over its wall time, from the evaluator's summary.
3. Real-time mode: the controller's and the plant's period jitter and overruns as they
   report them on /diagnostics (the evaluator puts them in its summary).

Prints a table, or one JSON object with --json. Also `toc-ros bench ros`.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

from ..core.config import PLANT_LEVELS
from .graph import DomainClaim, NodeGraph, isolated_env
from .launch_tools import params as launch_params


def _endpoint(name: str, listen: str, speak: str, as_bytes: bool):
    """A node with one JointState subscription read directly and one publisher, and a
    function (stamp ns) -> the JointState to send: serialized by `wire` (what the looping
    nodes do) or a message object that rclpy converts."""
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    from . import runtime, topics
    from .convert import joint_state
    from .wire import JointStateEncoder

    node = Node(name)
    sub = node.create_subscription(JointState, listen, lambda m: None, topics.LOOP,
                                   callback_group=runtime.Bypass(), raw=as_bytes)
    pub = node.create_publisher(JointState, speak, topics.LOOP)
    names, zero = ["joint1", "joint2"], [0.0, 0.0]
    encode = JointStateEncoder(names)
    if as_bytes:
        def make(ns):
            return encode(ns, zero, zero, zero)
    else:
        def make(ns):
            return joint_state(names, ns, zero, zero, zero)
    return node, sub, pub, runtime.DirectReader(node, [sub]), make


def _stamp(msg, as_bytes: bool) -> int:
    from .convert import to_ns
    from .wire import decode_joint_state

    return decode_joint_state(msg).ns if as_bytes else to_ns(msg.header.stamp)


def _pong(as_bytes: bool) -> int:
    """Answer every joint_states message with a joint_commands message (bench helper process,
    reading with the reader TOC_ROS_READER names)."""
    import rclpy

    from . import runtime, topics

    rclpy.init()
    node, sub, pub, reader, make = _endpoint("bench_pong", topics.JOINT_STATES, topics.JOINT_COMMANDS,
                                             as_bytes)
    try:
        while rclpy.ok():
            if reader.wait(0.1)[0]:
                while (m := reader.take(sub)) is not None:
                    pub.publish(make(_stamp(m, as_bytes)))
    except KeyboardInterrupt:
        pass
    finally:
        runtime.close_loop()
        rclpy.try_shutdown()
    return 0


def roundtrip(domain_id: int, as_bytes: bool = True, n: int = 3000, reader: str | None = None) -> dict:
    """Round trips per second between this process and a pong process; each side decodes the
    stamp and builds its answer, as the plant and the controller do, and reads with `reader`
    (a `runtime.READERS` name; None: the default)."""
    import rclpy

    from . import runtime, topics

    kind = reader or runtime.READER
    runtime.use_reader(kind)
    env = isolated_env(domain_id, TOC_ROS_READER=kind)
    pong = subprocess.Popen([sys.executable, "-m", "toc_ros.nodes.bench", "--pong",
                             "bytes" if as_bytes else "messages"], env=env, start_new_session=True)
    os.environ.update({k: env[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")})
    rclpy.init()
    try:
        node, sub, pub, reader, make = _endpoint("bench_ping", topics.JOINT_COMMANDS, topics.JOINT_STATES,
                                                 as_bytes)
        end = time.monotonic() + 30
        while (pub.get_subscription_count() == 0 or node.count_publishers(topics.JOINT_COMMANDS) == 0) \
                and time.monotonic() < end:
            time.sleep(0.05)
        time.sleep(0.5)
        rates = []
        for _ in range(3):
            t0 = time.perf_counter()
            for k in range(n):
                pub.publish(make(k))
                while True:
                    reader.wait(1.0)
                    m = reader.take(sub)
                    if m is not None and _stamp(m, as_bytes) == k:
                        break
            rates.append(n / (time.perf_counter() - t0))
        return {"round_trips_per_s": round(statistics.median(rates)), "bound_x_real_time":
                round(statistics.median(rates) / 1000.0, 2), "reader": kind}
    finally:
        runtime.close_loop()
        rclpy.try_shutdown()
        pong.terminate()
        pong.wait(timeout=5)


def graph_run(domain_id: int, level: str, timing: str = "lockstep", mode: str = "preshape-friction",
              timeout: float = 120.0, settle: float = 3.0) -> dict:
    """One launch of the five nodes; the evaluator's summary. The planner starts last, once
    the others have settled, so that no node's start-up competes with the motion."""
    with tempfile.TemporaryDirectory(prefix="toc_ros_bench_") as tmp:
        with NodeGraph(tmp, domain_id) as g:
            p = g.write_params(launch_params(mode, None, level, timing, tmp)["/**"]["ros__parameters"])
            g.start_all(p, nodes=("evaluator", "plant", "controller", "preshaper"))
            g.wait_for_log("plant", "arm at the path start", timeout)
            time.sleep(settle)
            g.start("planner", p)
            return g.summary(timeout)


def measure(levels=("friction", "full"), repeats: int = 3, realtime: bool = True,
            domain_id: int | None = None, progress=lambda msg: None) -> dict:
    """All the figures of one run (see the module docstring)."""
    claim = None
    if domain_id is None:
        claim = DomainClaim()
        domain_id = claim.id
    try:
        return _measure(levels, repeats, realtime, domain_id, progress)
    finally:
        if claim is not None:
            claim.release()


def _measure(levels, repeats, realtime, domain, progress) -> dict:
    out = {"cpus": os.cpu_count(), "load_average_1min": round(os.getloadavg()[0], 2)}
    progress("bare rclpy round trip, serialized by toc_ros.nodes.wire (as the nodes do)")
    out["roundtrip"] = roundtrip(domain, as_bytes=True)
    progress("bare rclpy round trip, message objects converted by rclpy")
    out["roundtrip_messages"] = roundtrip(domain, as_bytes=False)
    out["lockstep"] = {}
    for level in levels:
        runs = []
        for i in range(repeats):
            progress(f"lock-step, {level} plant: run {i + 1} of {repeats}")
            runs.append(graph_run(domain, level)["real_time_factor"])
        out["lockstep"][level] = {"x_real_time": round(statistics.median(runs), 3),
                                  "runs": [round(r, 3) for r in runs]}
    if realtime:
        progress("real time, full plant")
        s = graph_run(domain, "full", "realtime")
        out["realtime"] = {"controller": s.get("controller_jitter"), "plant": s.get("plant_jitter"),
                           "mean_tracking_error_mm": s["mean_tracking_error_mm"],
                           "safe_stops": s.get("controller_safe_stops")}
    out["load_average_1min_after"] = round(os.getloadavg()[0], 2)
    return out


def table(out: dict) -> list[str]:
    rt = out["roundtrip"]
    lines = [f"machine: {out['cpus']} CPUs, load average {out['load_average_1min']} before, "
             f"{out['load_average_1min_after']} after",
             f"bare rclpy round trip      {rt['round_trips_per_s']} /s  (lock-step bound "
             f"{rt['bound_x_real_time']}x real time; JointState bytes by toc_ros.nodes.wire)"]
    if "roundtrip_messages" in out:
        rm = out["roundtrip_messages"]
        lines.append(f"  ... with message objects {rm['round_trips_per_s']} /s  ({rm['bound_x_real_time']}x; "
                     "rclpy converts each JointState)")
    for level, r in out["lockstep"].items():
        lines.append(f"lock-step, {level:<8} plant  {r['x_real_time']:.2f}x real time  (runs {r['runs']})")
    if "realtime" in out:
        r = out["realtime"]
        lines.append(f"real time, full plant       mean tracking error {r['mean_tracking_error_mm']:.3f} mm, "
                     f"safe stops {r['safe_stops']}")
    for who in ("controller", "plant") if "realtime" in out else ():
        j = out["realtime"][who] or {}
        lines.append(f"real time, {who:<10}      period error median {j.get('median_period_error_us')} us, "
                     f"p99 {j.get('p99_period_error_us')} us, max {j.get('max_period_error_us')} us, "
                     f"overruns {j.get('overruns')} of {j.get('ticks')} ticks")
    return lines


def bench_ros(args, progress) -> dict:
    """`toc-ros bench ros`: the figures above, as the bench command's rows and table."""
    out = measure(repeats=max(1, min(int(getattr(args, "repeats", 3)), 3)), progress=progress)
    rows = [{"case": f"lockstep-{k}", "x_real_time": v["x_real_time"]} for k, v in out["lockstep"].items()]
    rows.insert(0, {"case": "roundtrip", "x_real_time": out["roundtrip"]["bound_x_real_time"]})
    return {"rows": rows, "table": table(out), **out}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m toc_ros.nodes.bench", description=__doc__.splitlines()[0])
    ap.add_argument("--levels", nargs="+", default=["friction", "full"],
                    choices=PLANT_LEVELS)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--no-realtime", action="store_true")
    ap.add_argument("--domain", type=int, default=None)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--pong", choices=["bytes", "messages"], help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.pong:
        return _pong(args.pong == "bytes")
    out = measure(args.levels, args.repeats, not args.no_realtime, args.domain,
                  lambda m: print(f"bench: {m}", file=sys.stderr, flush=True))
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print("\n".join(table(out)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
