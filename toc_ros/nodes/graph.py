"""Start toc_ros nodes as processes and always stop them: used by the benchmark and the tests.

Each node runs `python -m toc_ros.nodes.<name>_node` (the working tree's code when run from
it) in its own process group, with the environment of one isolated run: a ROS_DOMAIN_ID of
its own, discovery limited to this machine, and the DDS discovery timing of `DDS_PROFILE`.
`NodeGraph` is a context manager: leaving it
stops every node it started (SIGTERM to the group, SIGKILL after a grace period), also when
the body raised.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

NODES = ("evaluator", "plant", "controller", "preshaper", "planner")
DOMAIN_LOCKS = Path(tempfile.gettempdir()) / "toc_ros_domains"


class DomainClaim:
    """A ROS_DOMAIN_ID (1..101) no other claimant on this host holds: a lock file per id,
    flock'ed for as long as the claim lives (test sessions and benchmarks running at the same
    time must not hear each other's nodes). Use as a context manager or call release()."""

    def __init__(self, start: int | None = None):
        DOMAIN_LOCKS.mkdir(exist_ok=True)
        first = (os.getpid() if start is None else start) % 101
        for i in range(101):
            d = 1 + (first + i) % 101
            fh = open(DOMAIN_LOCKS / f"{d}.lock", "w")
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                fh.close()
                continue
            self.id, self._fh = d, fh
            return
        raise RuntimeError("no free ROS domain id in 1..101")

    def release(self) -> None:
        if self._fh is not None:
            self._fh.close()  # closing drops the lock
            self._fh = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.release()
        return False


# Fast DDS (rmw_fastrtps_cpp, the default RMW) announces a participant 5 times 0.1 s apart and
# then every 3 s. Six node processes starting on two cores are seconds apart in their start-up,
# so a node often heard of another only at its next 3 s announcement, and a latched plan or
# reference waited for it. Here: 10 initial announcements 50 ms apart, then one every 0.2 s
# (six participants on one host: a few small packets a second).
DDS_PROFILE = """<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="toc_ros_discovery" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <initialAnnouncements>
            <count>10</count>
            <period><nanosec>50000000</nanosec></period>
          </initialAnnouncements>
          <leaseAnnouncement><nanosec>200000000</nanosec></leaseAnnouncement>
          <leaseDuration><sec>10</sec></leaseDuration>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
"""
DDS_PROFILE_ENV = "FASTRTPS_DEFAULT_PROFILES_FILE"  # (Fast DDS 2.x)
# the variables that make a process one of an isolated run's (a probe in this process copies them)
RUN_ENV = ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", DDS_PROFILE_ENV)


def dds_profile_file() -> str:
    """The path of a file holding `DDS_PROFILE` (written once per content, in the temp dir)."""
    digest = hashlib.sha256(DDS_PROFILE.encode()).hexdigest()[:12]
    path = Path(tempfile.gettempdir()) / f"toc_ros_fastdds_{digest}.xml"
    if not path.exists() or path.read_text() != DDS_PROFILE:
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(DDS_PROFILE)
        os.replace(tmp, path)
    return str(path)


def isolated_env(domain_id: int, **extra) -> dict:
    """Environment for one isolated run of the graph (a profiles file the environment already
    names in FASTRTPS_DEFAULT_PROFILES_FILE is kept)."""
    env = dict(os.environ)
    env.update({"ROS_DOMAIN_ID": str(domain_id), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
                "PYTHONUNBUFFERED": "1", "RCUTILS_LOGGING_BUFFERED_STREAM": "0"})
    if DDS_PROFILE_ENV not in env:
        env[DDS_PROFILE_ENV] = dds_profile_file()
    env.update({k: str(v) for k, v in extra.items()})
    return env


class NodeGraph:
    """A set of node processes sharing one domain; stopped on exit.

    Parameters
    ----------
    out_dir : where node logs go (`<node>.log`) and params files are written
    domain_id : ROS_DOMAIN_ID of the run (0..101 on Linux)
    env : extra environment variables
    forker : a `forker.NodeForker` to fork the nodes from (None: each node a new `python -m`)
    """

    def __init__(self, out_dir, domain_id: int, env: dict | None = None, forker=None):
        self.out = Path(out_dir)
        self.out.mkdir(parents=True, exist_ok=True)
        self.env = isolated_env(domain_id, **(env or {}))
        self.forker = forker
        self.procs: dict[str, subprocess.Popen] = {}
        self._logs = {}

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop_all()
        return False

    def write_params(self, params: dict, name: str = "params.yaml") -> Path:
        """A params file with one `/**` section (every node reads what it declares)."""
        path = self.out / name
        path.write_text(yaml.safe_dump({"/**": {"ros__parameters": params}}, sort_keys=False))
        return path

    def start(self, node: str, params_file=None, ros_args=(), key: str | None = None) -> subprocess.Popen:
        """Start `node` ("plant", ...); `key` names the process when one node runs twice."""
        key = key or node
        args = [] if params_file is None else ["--params-file", str(params_file)]
        args += list(ros_args)
        # with neither, the node is started with no arguments at all, as by hand
        args = ["--ros-args", *args] if args else []
        log = self.out / f"{key}.log"
        if self.forker is not None:
            self.procs[key] = self.forker.start(node, args, self.env, log)
            return self.procs[key]
        self._logs[key] = open(log, "ab")
        self.procs[key] = subprocess.Popen([sys.executable, "-m", f"toc_ros.nodes.{node}_node", *args],
                                           stdout=self._logs[key], stderr=subprocess.STDOUT, env=self.env,
                                           start_new_session=True)
        return self.procs[key]

    def start_all(self, params_file=None, nodes=NODES) -> None:
        for n in nodes:
            self.start(n, params_file)

    def log(self, key: str) -> str:
        path = self.out / f"{key}.log"
        return path.read_text(errors="replace") if path.exists() else ""

    def alive(self, key: str) -> bool:
        p = self.procs.get(key)
        return p is not None and p.poll() is None

    def send_signal(self, key: str, sig) -> None:
        """Send `sig` to the node's process group (e.g. SIGSTOP/SIGCONT to freeze a node)."""
        os.killpg(self.procs[key].pid, sig)

    def stop(self, key: str, sig=signal.SIGTERM, grace: float = 2.0) -> int | None:
        """Signal the node's process group (sig None: already signalled); SIGKILL after
        `grace` s. Returns the exit code."""
        p = self.procs.pop(key, None)
        if p is None:
            return None
        if sig is not None:
            try:
                os.killpg(p.pid, sig)
            except ProcessLookupError:
                pass
        try:
            code = p.wait(timeout=grace)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            code = p.wait()
        try:
            os.killpg(p.pid, signal.SIGKILL)  # anything the node left in its group
        except ProcessLookupError:
            pass
        if key in self._logs:
            self._logs.pop(key).close()
        return code

    def stop_all(self, sig=signal.SIGTERM, grace: float = 2.0) -> dict:
        keys = list(self.procs)
        for k in keys:
            try:
                os.killpg(self.procs[k].pid, sig)
            except ProcessLookupError:
                pass
        return {k: self.stop(k, None, grace) for k in keys}

    def wait_for_file(self, path, timeout: float, what: str = "") -> Path:
        """Wait until `path` exists; RuntimeError naming the dead node or the timeout."""
        path = Path(path)
        end = time.monotonic() + timeout
        while not path.exists():
            for k, p in self.procs.items():
                if p.poll() is not None:
                    raise RuntimeError(f"node {k} ended with code {p.returncode} while waiting for "
                                       f"{what or path}; its log:\n{self.log(k)[-3000:]}")
            if time.monotonic() > end:
                tails = "".join(f"\n--- {k}.log\n{self.log(k)[-1500:]}" for k in self.procs)
                raise RuntimeError(f"no {what or path} after {timeout} s{tails}")
            time.sleep(0.05)
        return path

    def wait_for_log(self, key: str, text: str, timeout: float) -> None:
        end = time.monotonic() + timeout
        while text not in self.log(key):
            if not self.alive(key):
                raise RuntimeError(f"node {key} ended while waiting for {text!r}:\n{self.log(key)[-3000:]}")
            if time.monotonic() > end:
                raise RuntimeError(f"{key}: no {text!r} in the log after {timeout} s:\n"
                                   f"{self.log(key)[-3000:]}")
            time.sleep(0.05)

    def summary(self, timeout: float = 60.0) -> dict:
        """The evaluator's summary.json in the out dir (the evaluator's `output_dir` must be it)."""
        path = self.wait_for_file(self.out / "summary.json", timeout, "evaluator summary")
        return json.loads(path.read_text())
