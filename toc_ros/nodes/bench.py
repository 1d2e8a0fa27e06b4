"""Speed of the node graph, measured in one run (not a test): `python -m toc_ros.nodes.bench`.

0. The JointState codec: `wire` against rclpy's `serialize_message`/`deserialize_message`.
1. The bare rclpy round trip between two processes on the same host: a JointState out, a
   JointState back, each side blocking on its one subscription (the floor of any lock-step
   loop; the best a 1 kHz lock-step loop can do is this rate / 1000 times real time), with
   each reader of `runtime` (the private wait set, the public EventsExecutor and
   SingleThreadedExecutor; alternated, twice); with the messages serialized by `wire` (as
   the plant and the controller do) and, for comparison, as message objects converted by rclpy.
2. The lock-step loop with all five nodes in separate processes, per plant level, with the
   private reader and the default one alternated: the simulated time of the motion over its
   wall time and the steps per wall second, from the evaluator's summary; each run's steps
   per second over the bare round trips per second of the default reader measured right
   before it, the median of those ratios (`loop_to_round_trip`); each node's peak RSS.
3. Start-up: from starting the graph as scripts/launch.sh does to the first lock-step step.
4. Real-time mode: the controller's and the plant's period jitter and overruns as they
   report them on /diagnostics (the evaluator puts them in its summary).

Prints a table, or one JSON object with --json. Also `toc-ros bench ros`.

`robot_runs` (`--robot NAME [--repeats N]`): the lock-step graph of a serial arm's packaged config
(`scripts/launch.sh --robot NAME`, preshape-friction, friction plant) beside the five-bar's
(friction plant), each with the bare round trip of its own messages (the default reader,
JointStates of its n joints), taking turns N times; the medians of steps per second and of
their ratio to the round trip.

`realtime_runs` (`toc-ros bench realtime [--runs N] [--background]`): N consecutive default
real-time runs (full plant, preshape-friction, as `scripts/launch.sh --real-time`), each a fresh
launch of the graph, optionally with one CPU-bound process running beside them; per run and
over all runs the controller's period error (p50, p99, max), overruns and safe stops.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ..core.config import PLANT_LEVELS
from .forker import NodeForker
from .graph import RUN_ENV, DomainClaim, NodeGraph, isolated_env
from .launch_tools import params as launch_params


def _endpoint(name: str, listen: str, speak: str, as_bytes: bool, joints: int = 2):
    """A node with one JointState subscription read directly and one publisher, and a
    function (stamp ns) -> the JointState of `joints` joints to send: serialized by `wire`
    (what the looping nodes do) or a message object that rclpy converts."""
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    from . import runtime, topics
    from .convert import joint_state
    from .wire import JointStateEncoder

    node = Node(name)
    sub = node.create_subscription(JointState, listen, lambda m: None, topics.LOOP,
                                   callback_group=runtime.Bypass(), raw=as_bytes)
    pub = node.create_publisher(JointState, speak, topics.LOOP)
    names, zero = [f"joint{j + 1}" for j in range(joints)], [0.0] * joints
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


def _pong(as_bytes: bool, joints: int = 2) -> int:
    """Answer every joint_states message with a joint_commands message of `joints` joints (bench
    helper process, reading with the reader TOC_ROS_READER names)."""
    import rclpy

    from . import runtime, topics

    rclpy.init()
    node, sub, pub, reader, make = _endpoint("bench_pong", topics.JOINT_STATES, topics.JOINT_COMMANDS,
                                             as_bytes, joints)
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


def roundtrip(domain_id: int, as_bytes: bool = True, n: int = 3000, reader: str | None = None,
              joints: int = 2) -> dict:
    """Round trips per second between this process and a pong process of JointStates of `joints`
    joints; each side decodes the stamp and builds its answer, as the plant and the controller
    do, and reads with `reader` (a `runtime.READERS` name; None: the default)."""
    import rclpy

    from . import runtime, topics

    kind = reader or runtime.READER
    runtime.use_reader(kind)
    env = isolated_env(domain_id, TOC_ROS_READER=kind)
    pong = subprocess.Popen([sys.executable, "-m", "toc_ros.nodes.bench", "--pong",
                             "bytes" if as_bytes else "messages", "--pong-joints", str(joints)], env=env,
                            start_new_session=True)
    os.environ.update({k: env[k] for k in RUN_ENV})
    rclpy.init()
    try:
        node, sub, pub, reader, make = _endpoint("bench_ping", topics.JOINT_COMMANDS, topics.JOINT_STATES,
                                                 as_bytes, joints)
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


def _peak_rss_mb(pid: int) -> float | None:
    """The peak resident set size (VmHWM) of a live process, in MB."""
    try:
        with open(f"/proc/{pid}/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return round(int(line.split()[1]) / 1024.0, 1)
    except OSError:
        pass
    return None


def graph_run(domain_id: int, level: str, timing: str = "lockstep", mode: str = "preshape-friction",
              timeout: float = 120.0, settle: float = 3.0, reader: str | None = None,
              rss: dict | None = None, robot: str | None = None) -> dict:
    """One launch of the five nodes; the evaluator's summary. The planner starts last, once
    the others have settled, so that no node's start-up competes with the motion. The nodes
    read with `reader` (TOC_ROS_READER; None: the default); `rss`, when given, gets the peak
    RSS in MB of each node process, read at the end of the motion; `robot`: the packaged
    config of that serial arm (`launch_tools.params`), else the five-bar."""
    env = {"TOC_ROS_READER": reader} if reader else {}
    with tempfile.TemporaryDirectory(prefix="toc_ros_bench_") as tmp:
        with NodeGraph(tmp, domain_id, env) as g:
            p = g.write_params(launch_params(mode, None, level, timing, tmp, robot=robot)["/**"]
                               ["ros__parameters"])
            g.start_all(p, nodes=("evaluator", "plant", "controller", "preshaper"))
            g.wait_for_log("plant", "arm at the path start", timeout)
            time.sleep(settle)
            g.start("planner", p)
            summary = g.summary(timeout)
            if rss is not None:
                rss.update({k: _peak_rss_mb(proc.pid) for k, proc in g.procs.items()})
            return summary


def robot_runs(robot: str, repeats: int = 3, domain_id: int | None = None, progress=lambda m: None) -> dict:
    """Lock-step steps per second of `robot`'s graph and of the five-bar's (friction plant both),
    and the bare round trips per second of each one's messages (JointStates of its joints),
    taking turns `repeats` times (module docstring)."""
    claim = DomainClaim() if domain_id is None else None
    domain = claim.id if claim is not None else domain_id
    out = {"robot": robot, "cpus": os.cpu_count(), "load_average_1min": round(os.getloadavg()[0], 2)}
    runs = {robot: [], "five_bar": []}
    trips = {robot: [], "five_bar": []}
    try:
        for i in range(repeats):
            progress(f"{robot} and five-bar lock-step, the round trips of their messages: round {i + 1} of "
                     f"{repeats}")
            summary = graph_run(domain, "friction", robot=robot)
            runs[robot].append(steps_per_s(summary))
            trips[robot].append(roundtrip(domain, joints=len(summary["joints"]))["round_trips_per_s"])
            trips["five_bar"].append(roundtrip(domain)["round_trips_per_s"])
            runs["five_bar"].append(steps_per_s(graph_run(domain, "friction")))
    finally:
        if claim is not None:
            claim.release()
    ratio = lambda k: [s / r for s, r in zip(runs[k], trips[k])]  # noqa: E731
    keys = (robot, "five_bar")
    out.update({"round_trips_per_s": {k: round(statistics.median(trips[k])) for k in keys},
                "steps_per_s": {k: round(statistics.median(runs[k])) for k in keys},
                "loop_to_round_trip": {k: round(statistics.median(ratio(k)), 3) for k in keys},
                "runs": {k: [round(v) for v in vs] for k, vs in runs.items()},
                "round_trip_runs": {k: [round(v) for v in vs] for k, vs in trips.items()}})
    out["load_average_1min_after"] = round(os.getloadavg()[0], 2)
    return out


def steps_per_s(summary: dict) -> float:
    """Lock-step steps (controller periods) per wall second of a run's summary."""
    wall = summary["simulated_time_s"] / summary["real_time_factor"]
    return (summary["samples"] - 1) / wall


def startup(domain_id: int, level: str = "full", mode: str = "preshape-friction", timeout: float = 120.0,
            record: bool = True, env: dict | None = None, fork: bool = True) -> dict:
    """Seconds from starting the graph as scripts/launch.sh does (recorder, evaluator, plant,
    controller, preshaper, planner at once, forked from a fork server started then, the plant
    and controller gated on the recorder) to the first lock-step step: the first joint_states
    stamped after t = 0, seen by a probe in this process. Also each node's peak RSS in MB, read
    once the motion is complete. `env`: extra environment of the nodes (NUMBA_CACHE_DIR=<empty
    dir>: a cold kernel cache); `fork` False: each node a new `python -m` process."""
    forker = NodeForker() if fork else None  # (its server starts with the first node)
    with tempfile.TemporaryDirectory(prefix="toc_ros_bench_") as tmp, \
            NodeGraph(tmp, domain_id, env, forker) as g:
        try:
            p = g.write_params(launch_params(mode, None, level, "lockstep", tmp)["/**"]["ros__parameters"])
            gate = ["-p", "wait_for_subscribers:=2"] if record else []

            def start():
                if record:
                    g.start("recorder", p, ["-p", f"output:={tmp}/run.mcap"])
                for node in ("evaluator", "plant", "controller", "preshaper", "planner"):
                    g.start(node, p, gate if node in ("plant", "controller") else ())

            def dead():
                gone = [k for k in g.procs if not g.alive(k)]
                return f"node {gone[0]} ended during start-up:\n{g.log(gone[0])[-2000:]}" if gone else None

            seconds = _first_step(domain_id, start, dead, timeout)
            g.summary(timeout)
            rss = {k: _peak_rss_mb(proc.pid) for k, proc in g.procs.items()}
            g.stop_all()
        finally:
            if forker is not None:
                forker.close()
    return {"startup_s": seconds, "peak_rss_mb": rss}


LAUNCH_SH = Path(__file__).resolve().parents[2] / "scripts" / "launch.sh"


def startup_launch_sh(domain_id: int, timeout: float = 120.0, args=()) -> float | None:
    """Seconds from running scripts/launch.sh ARGS (default lock-step run, its set-up skipped:
    TOC_ROS_SKIP_SETUP=1) to the first lock-step step, seen by a probe in this process. Its
    nodes import this copy of toc_ros (PYTHONPATH), whichever console scripts launch.sh finds
    (with --no-fork). None where this copy has no scripts/launch.sh (an installed package)."""
    if not LAUNCH_SH.is_file():
        return None
    root = str(LAUNCH_SH.parents[1])
    env = isolated_env(domain_id, TOC_ROS_SKIP_SETUP=1, PYTHONPATH=os.pathsep.join(
        [root] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]))
    env["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), env.get("PATH", "")])
    with tempfile.TemporaryDirectory(prefix="toc_ros_bench_") as tmp:
        box = {}

        def start():
            cmd = ["bash", str(LAUNCH_SH), "--out", tmp, "--timeout", str(int(timeout)), *args]
            box["p"] = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                        start_new_session=True)

        def dead():
            p = box["p"]
            return None if p.poll() is None else f"launch.sh ended with {p.returncode}: " \
                f"{p.stderr.read().decode(errors='replace')[-2000:]}"

        try:
            seconds = _first_step(domain_id, start, dead, timeout)
            box["p"].wait(timeout=timeout)  # (it stops its nodes once the summary is in)
        finally:
            if box["p"].poll() is None:
                os.killpg(box["p"].pid, signal.SIGTERM)
                box["p"].wait(timeout=10)
            box["p"].stderr.close()
    return seconds


def _first_step(domain_id: int, start, dead, timeout: float) -> float:
    """Seconds from `start()` to the first joint_states stamped after t = 0 on `domain_id`, seen
    by a probe node in this process (up before `start`); `dead()`: a reason to give up, or None."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    from . import topics
    from .wire import decode_joint_state

    os.environ.update({k: v for k, v in isolated_env(domain_id).items() if k in RUN_ENV})
    rclpy.init()
    first = []
    try:
        probe = Node("bench_startup_probe")
        ex = SingleThreadedExecutor()
        ex.add_node(probe)

        def on_state(data):
            if not first and decode_joint_state(data).ns > 0:
                first.append(time.monotonic())

        probe.create_subscription(JointState, topics.JOINT_STATES, on_state, topics.LOOP, raw=True)
        t0 = time.monotonic()
        start()
        while not first and time.monotonic() < t0 + timeout:
            ex.spin_once(timeout_sec=0.05)
            why = dead()
            if why:
                raise RuntimeError(f"bench: {why}")
        if not first:
            raise RuntimeError(f"bench: no lock-step step within {timeout} s of the start")
        return round(first[0] - t0, 3)
    finally:
        rclpy.try_shutdown()


def codec(n: int = 20000, repeats: int = 5) -> dict:
    """µs per JointState, encode and decode, by toc_ros.nodes.wire and by rclpy's serializer
    (`serialize_message` of a message built from the values, `deserialize_message` and reading
    its fields), alternated; the medians of `repeats` timings of `n` calls."""
    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import JointState

    from .convert import joint_state
    from .wire import JointStateDecoder, JointStateEncoder

    names, vals = ["joint1", "joint2"], ([0.1, -0.2], [0.3, -0.4], [0.5, -0.6])
    enc, dec = JointStateEncoder(names), JointStateDecoder(names)
    data = enc(1_000_000, *vals)

    def rclpy_encode():
        return serialize_message(joint_state(names, 1_000_000, *vals))

    def rclpy_decode():
        m = deserialize_message(data, JointState)
        return (m.header.stamp.sec, m.header.stamp.nanosec, list(m.name), tuple(m.position),
                tuple(m.velocity), tuple(m.effort))

    cases = {"wire_encode": lambda: enc(1_000_000, *vals), "wire_decode": lambda: dec(data),
             "rclpy_encode": rclpy_encode, "rclpy_decode": rclpy_decode}
    times = {k: [] for k in cases}
    for _ in range(repeats):
        for k, fn in cases.items():
            t0 = time.perf_counter()
            for _ in range(n):
                fn()
            times[k].append((time.perf_counter() - t0) / n * 1e6)
    out = {f"{k}_us": round(statistics.median(v), 2) for k, v in times.items()}
    wire = out["wire_encode_us"] + out["wire_decode_us"]
    out["wire_speedup"] = round((out["rclpy_encode_us"] + out["rclpy_decode_us"]) / wire, 1)
    return out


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
    from . import runtime

    default = runtime.READER
    pair = ["private", default] if default != "private" else ["private", "events"]
    out = {"cpus": os.cpu_count(), "load_average_1min": round(os.getloadavg()[0], 2), "reader": default}
    progress("JointState codec: toc_ros.nodes.wire against rclpy's serializer")
    out["codec"] = codec()
    rts = {k: [] for k in runtime.READERS}
    for i in range(2):  # the readers alternated, twice
        for kind in runtime.READERS:
            progress(f"bare rclpy round trip, {kind} reader, wire bytes: run {i + 1} of 2")
            rts[kind].append(roundtrip(domain, as_bytes=True, reader=kind)["round_trips_per_s"])
    out["readers"] = {k: {"round_trips_per_s": round(statistics.median(v)), "runs": v}
                      for k, v in rts.items()}
    best = out["readers"][default]["round_trips_per_s"]
    out["roundtrip"] = {"round_trips_per_s": best, "bound_x_real_time": round(best / 1000.0, 2),
                        "reader": default}
    out["round_trip_per_s"] = best
    progress(f"bare rclpy round trip, {default} reader, message objects converted by rclpy")
    out["roundtrip_messages"] = roundtrip(domain, as_bytes=False, reader=default)
    out["lockstep"], out["lockstep_steps_per_s"], out["loop_to_round_trip"] = {}, {}, {}
    rss_runs = {}
    for level in levels:
        runs = {k: [] for k in pair}
        trips = []  # the default reader's bare round trip right before each of its lock-step runs
        for i in range(repeats):
            for kind in pair:  # alternated
                if kind == default:
                    progress(f"bare rclpy round trip, {kind} reader, beside the lock-step run {i + 1}")
                    trips.append(roundtrip(domain, as_bytes=True, reader=kind)["round_trips_per_s"])
                progress(f"lock-step, {level} plant, {kind} reader: run {i + 1} of {repeats}")
                rss = {}
                runs[kind].append(graph_run(domain, level, reader=kind, rss=rss))
                for k, v in rss.items():
                    if v is not None:
                        rss_runs.setdefault(kind, {}).setdefault(k, []).append(v)
        per = {}
        for kind, ss in runs.items():
            per[kind] = {"x_real_time": round(statistics.median(s["real_time_factor"] for s in ss), 3),
                         "steps_per_s": round(statistics.median(steps_per_s(s) for s in ss)),
                         "runs": [round(s["real_time_factor"], 3) for s in ss]}
        # each run over the round trip measured just before it: the host's speed drifts by up
        # to 2x within minutes, and a pair minutes apart would measure that drift
        ratios = [steps_per_s(s) / r for s, r in zip(runs[default], trips)]
        out["lockstep"][level] = {**{k: per[default][k] for k in ("x_real_time", "runs")}, "readers": per,
                                  "round_trip_runs": trips,
                                  "loop_to_round_trip_runs": [round(x, 3) for x in ratios]}
        out["lockstep_steps_per_s"][level] = per[default]["steps_per_s"]
        out["loop_to_round_trip"][level] = round(statistics.median(ratios), 3)
    out["lockstep_peak_rss_mb"] = {kind: {k: max(v) for k, v in nodes.items()}
                                   for kind, nodes in rss_runs.items()}
    progress("start-up as scripts/launch.sh starts the graph, to the first lock-step step")
    out.update(startup(domain))
    progress("start-up with each node a new interpreter (launch.sh --no-fork)")
    out["startup_no_fork_s"] = startup(domain, fork=False)["startup_s"]
    progress("start-up with a cold numba cache (NUMBA_CACHE_DIR: an empty directory)")
    with tempfile.TemporaryDirectory(prefix="toc_ros_numba_") as cold:
        cold_run = startup(domain, env={"NUMBA_CACHE_DIR": cold})
    out["startup_cold_s"] = cold_run["startup_s"]
    progress("start-up of scripts/launch.sh itself, to the first lock-step step (and with --no-fork)")
    out["startup_launch_sh_s"] = startup_launch_sh(domain)
    out["startup_launch_sh_no_fork_s"] = startup_launch_sh(domain, args=["--no-fork"])
    if realtime:
        progress("real time, full plant")
        s = graph_run(domain, "full", "realtime")
        out["realtime"] = {"controller": s.get("controller_jitter"), "plant": s.get("plant_jitter"),
                           "mean_tracking_error_mm": s["mean_tracking_error_mm"],
                           "safe_stops": s.get("controller_safe_stops")}
    out["load_average_1min_after"] = round(os.getloadavg()[0], 2)
    return out


P99_BOUND_US = 200.0  # the real-time bound: controller period error p99, every run
BUSY_LOOP = "while True: pass"


class BackgroundLoad:
    """`count` CPU-bound processes (`python -c 'while True: pass'`) for as long as the context
    lasts; each is killed on exit, also when the body raised."""

    def __init__(self, count: int = 1):
        self.count = count
        self.procs: list[subprocess.Popen] = []

    def __enter__(self):
        for _ in range(self.count):
            self.procs.append(subprocess.Popen([sys.executable, "-c", BUSY_LOOP], stdin=subprocess.DEVNULL,
                                               start_new_session=True))
        return self

    def __exit__(self, *exc):
        for p in self.procs:
            p.kill()
        for p in self.procs:
            p.wait(timeout=10)
        self.procs = []
        return False


def _run_figures(summary: dict) -> dict:
    """The real-time figures of one run's summary."""
    c = summary.get("controller_jitter") or {}
    pl = summary.get("plant_jitter") or {}
    return {"p50_us": c.get("median_period_error_us"), "p99_us": c.get("p99_period_error_us"),
            "max_us": c.get("max_period_error_us"), "overruns": c.get("overruns"), "ticks": c.get("ticks"),
            "safe_stops": summary.get("controller_safe_stops", 0),
            "plant_p99_us": pl.get("p99_period_error_us"), "plant_overruns": pl.get("overruns"),
            "mean_tracking_error_mm": summary.get("mean_tracking_error_mm")}


def _aggregate(runs: list[dict]) -> dict:
    """Over the runs that gave a summary: the median and the worst of the per-run figures, the
    sums of the counts; `within_bound`: every run has a summary, p99 <= P99_BOUND_US, no safe stop."""
    done = [r for r in runs if r.get("p99_us") is not None]
    agg = {"runs": len(runs), "runs_with_summary": len(done),
           "runs_with_safe_stop": sum(1 for r in runs if r.get("safe_stops") or r.get("error")),
           "p99_bound_us": P99_BOUND_US}
    if done:
        agg.update({
            "p50_us_median": statistics.median(r["p50_us"] for r in done),
            "p99_us_median": statistics.median(r["p99_us"] for r in done),
            "p99_us_worst": max(r["p99_us"] for r in done),
            "max_us_worst": max(r["max_us"] for r in done),
            "overruns": sum(r["overruns"] or 0 for r in done), "ticks": sum(r["ticks"] or 0 for r in done),
            "runs_with_overrun": sum(1 for r in done if r["overruns"]),
            "safe_stops": sum(r["safe_stops"] or 0 for r in done)})
    agg["within_bound"] = bool(done) and len(done) == len(runs) and agg["runs_with_safe_stop"] == 0 \
        and agg["p99_us_worst"] <= P99_BOUND_US
    return agg


def realtime_runs(runs: int = 20, background: bool = False, level: str = "full",
                  mode: str = "preshape-friction", domain_id: int | None = None, timeout: float = 120.0,
                  progress=lambda msg: None) -> dict:
    """`runs` consecutive real-time runs of the graph (`graph_run`, one launch each), with one
    CPU-bound background process when `background`; the figures per run and over them all.
    A run that gives no summary (a node ended, a timeout) is counted and the next one starts."""
    claim = None
    if domain_id is None:
        claim = DomainClaim()
        domain_id = claim.id
    out = {"cpus": os.cpu_count(), "load_average_1min": round(os.getloadavg()[0], 2), "plant": level,
           "mode": mode, "background_processes": 1 if background else 0, "per_run": []}
    rss_max: dict = {}
    t0 = time.monotonic()
    try:
        with BackgroundLoad(1 if background else 0):
            for i in range(runs):
                rss = {}
                try:
                    r = _run_figures(graph_run(domain_id, level, "realtime", mode, timeout=timeout, rss=rss))
                except RuntimeError as exc:  # (the message ends with the nodes' log tails)
                    r = {"error": str(exc).splitlines()[0][:300], "error_detail": str(exc)[-4000:]}
                for k, v in rss.items():
                    if v is not None:
                        rss_max[k] = max(v, rss_max.get(k, 0.0))
                r["run"] = i + 1
                out["per_run"].append(r)
                progress(f"run {i + 1} of {runs}: " + (
                    f"error: {r['error']}" if "error" in r else
                    f"controller period error p50 {r['p50_us']:.0f} us, p99 {r['p99_us']:.0f} us, max "
                    f"{r['max_us']:.0f} us, overruns {r['overruns']} of {r['ticks']} ticks, safe stops "
                    f"{r['safe_stops']}" if r["p99_us"] is not None else f"no jitter report: {r}"))
    finally:
        if claim is not None:
            claim.release()
    out["aggregate"] = _aggregate(out["per_run"])
    out["peak_rss_mb"] = rss_max
    out["wall_s"] = round(time.monotonic() - t0, 1)
    out["load_average_1min_after"] = round(os.getloadavg()[0], 2)
    return out


def realtime_table(out: dict) -> list[str]:
    a = out["aggregate"]
    lines = [f"machine: {out['cpus']} CPUs, load average {out['load_average_1min']} before, "
             f"{out['load_average_1min_after']} after; {out['background_processes']} CPU-bound background "
             f"process(es); {out['plant']} plant, {out['mode']}, real time",
             f"{'run':>4}{'p50 us':>9}{'p99 us':>9}{'max us':>9}{'overruns':>10}{'ticks':>7}"
             f"{'safe stops':>12}"]
    for r in out["per_run"]:
        if "error" in r:
            lines.append(f"{r['run']:>4}  no summary: {r['error']}")
        else:
            lines.append(f"{r['run']:>4}{r['p50_us']:>9.0f}{r['p99_us']:>9.0f}{r['max_us']:>9.0f}"
                         f"{r['overruns']:>10}{r['ticks']:>7}{r['safe_stops']:>12}")
    if a["runs_with_summary"]:
        lines.append(f"over {a['runs']} runs: p50 median {a['p50_us_median']:.0f} us, p99 median "
                     f"{a['p99_us_median']:.0f} us, worst {a['p99_us_worst']:.0f} us "
                     f"(bound {a['p99_bound_us']:.0f}), max {a['max_us_worst']:.0f} us; overruns "
                     f"{a['overruns']} of {a['ticks']} ticks ({a['runs_with_overrun']} runs); safe stops "
                     f"{a['safe_stops']}; runs without a summary {a['runs'] - a['runs_with_summary']}")
    lines.append(f"within the bound (every run: p99 <= {a['p99_bound_us']:.0f} us, no safe stop): "
                 f"{'yes' if a['within_bound'] else 'no'}")
    if out.get("peak_rss_mb"):
        lines.append("peak RSS, MB  " + ", ".join(f"{k} {v}" for k, v in out["peak_rss_mb"].items()))
    return lines


def bench_realtime(args, progress) -> dict:
    """`toc-ros bench realtime`: `realtime_runs` as the bench command's rows and table."""
    out = realtime_runs(args.runs, args.background, progress=progress)
    return {"rows": out["per_run"], "table": realtime_table(out), **out}


def table(out: dict) -> list[str]:
    rt = out["roundtrip"]
    lines = [f"machine: {out['cpus']} CPUs, load average {out['load_average_1min']} before, "
             f"{out['load_average_1min_after']} after"]
    if "codec" in out:
        c = out["codec"]
        lines.append(f"JointState codec, us per message   wire: encode {c['wire_encode_us']}, decode "
                     f"{c['wire_decode_us']}   rclpy serializer: encode {c['rclpy_encode_us']}, decode "
                     f"{c['rclpy_decode_us']}   ({c['wire_speedup']}x)")
    for kind, r in out.get("readers", {}).items():
        lines.append(f"bare rclpy round trip, {kind:<7} reader  {r['round_trips_per_s']} /s  "
                     f"(runs {r['runs']})")
    lines.append(f"bare rclpy round trip      {rt['round_trips_per_s']} /s  (lock-step bound "
                 f"{rt['bound_x_real_time']}x real time; JointState bytes by toc_ros.nodes.wire; "
                 f"{rt.get('reader', 'private')} reader)")
    if "roundtrip_messages" in out:
        rm = out["roundtrip_messages"]
        lines.append(f"  ... with message objects {rm['round_trips_per_s']} /s  ({rm['bound_x_real_time']}x; "
                     "rclpy converts each JointState)")
    for level, r in out["lockstep"].items():
        lines.append(f"lock-step, {level:<8} plant  {r['x_real_time']:.2f}x real time  (runs {r['runs']})")
        for kind, p in r.get("readers", {}).items():
            lines.append(f"  ... {kind:<7} reader  {p['steps_per_s']} steps/s, {p['x_real_time']:.2f}x "
                         f"(runs {p['runs']})")
        if level in out.get("loop_to_round_trip", {}):
            lines.append(f"  ... loop / round trip {out['loop_to_round_trip'][level]}  (each run over the "
                         f"round trip just before it: {r.get('loop_to_round_trip_runs')}, round trips "
                         f"{r.get('round_trip_runs')} /s)")
    if "startup_s" in out:
        lines.append(f"start-up (launch.sh order) to the first lock-step step  {out['startup_s']} s "
                     f"(numba cache cold: {out.get('startup_cold_s')} s; each node a new interpreter: "
                     f"{out.get('startup_no_fork_s')} s)")
        lines.append(f"  ... scripts/launch.sh itself {out.get('startup_launch_sh_s')} s (--no-fork: "
                     f"{out.get('startup_launch_sh_no_fork_s')} s)")
        lines.append("peak RSS, MB  " + ", ".join(f"{k} {v}" for k, v in out["peak_rss_mb"].items()))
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
    """`toc-ros bench ros`: the figures above, as the bench command's rows and table; with
    --robot NAME the lock-step graph of that serial arm (`robot_runs`)."""
    repeats = max(1, min(int(getattr(args, "repeats", 3)), 3))
    if getattr(args, "robot", None):
        out = robot_runs(args.robot, repeats, progress=progress)
        ratio = out["loop_to_round_trip"]
        rows = [{"case": f"lockstep-{k}", "steps_per_s": v, "round_trips_per_s": out["round_trips_per_s"][k],
                 "loop_to_round_trip": ratio[k]} for k, v in out["steps_per_s"].items()]
        lines = [f"{r['case']:<20}{r['steps_per_s']:>8} steps/s, its messages' round trip "
                 f"{r['round_trips_per_s']:>6} per s, loop / round trip {r['loop_to_round_trip']:.3f}"
                 for r in rows]
        return {"rows": rows, "table": lines, **out}
    out = measure(repeats=repeats, progress=progress)
    rows = [{"case": f"lockstep-{k}", "x_real_time": v["x_real_time"],
             "steps_per_s": out["lockstep_steps_per_s"][k]} for k, v in out["lockstep"].items()]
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
    ap.add_argument("--robot", default=None, metavar="NAME",
                    help="only the lock-step graph of this packaged serial arm (e.g. ur5) beside the "
                    "five-bar's and the bare round trip")
    ap.add_argument("--pong", choices=["bytes", "messages"], help=argparse.SUPPRESS)
    ap.add_argument("--pong-joints", type=int, default=2, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.pong:
        return _pong(args.pong == "bytes", args.pong_joints)
    if args.robot:
        out = robot_runs(args.robot, args.repeats, args.domain,
                         lambda m: print(f"bench: {m}", file=sys.stderr, flush=True))
        print(json.dumps(out, indent=2))
        return 0
    out = measure(args.levels, args.repeats, not args.no_realtime, args.domain,
                  lambda m: print(f"bench: {m}", file=sys.stderr, flush=True))
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print("\n".join(table(out)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
