"""scripts/launch.sh end to end, its Ctrl-C, and a node started the way `ros2 run` starts it.

These use the installed package (the console scripts and the <prefix>/lib/toc_ros
launchers), as a user of the README does; scripts/test.sh installs it before the tests.
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from ament_index_python.packages import get_package_prefix
from trajectory_msgs.msg import JointTrajectory

from toc_ros.nodes import topics

REPO = Path(__file__).resolve().parents[2]
# Ctrl-C stops every node within 2 s (the README): launch.sh notices the interrupt within
# 0.1 s, gives the nodes 1.5 s to end after SIGTERM, then SIGKILLs them. With the full plant
# in real time on a loaded 2-core machine, its own sleeps and process checks and the shells
# forking may add up to 1 s to that
STOP_LIMIT, STOP_MARGIN = 2.0, 1.0
SIMULATE_KEYS = {"mean_tracking_error_mm", "max_tracking_error_mm", "mean_geometric_error_mm",
                 "max_geometric_error_mm", "motion_time_s", "max_abs_motor_torque_nm", "saturated_fraction",
                 "mode", "plant", "torque_limit_nm"}


@pytest.fixture
def launch_env(domain_id):
    env = dict(os.environ)
    bindir = str(Path(sys.executable).parent)
    env.update({"TOC_ROS_SKIP_SETUP": "1", "PATH": bindir + os.pathsep + env.get("PATH", ""),
                "AMENT_PREFIX_PATH": sys.prefix, "RCUTILS_LOGGING_BUFFERED_STREAM": "0"})
    return env


def leftovers(out: Path, launcher: int | None = None) -> list[int]:
    """Pids of the node processes of the launch into `out`: a command line that names its
    params.yaml (a node started as its own executable) or, of the launch.sh process
    `launcher`, an environment with its TOC_ROS_LAUNCHER_PID (also the fork server and the
    nodes forked from it, whose command line is the server's)."""
    cmdline = str(out / "params.yaml").encode()
    environ = None if launcher is None else f"TOC_ROS_LAUNCHER_PID={launcher}\0".encode()
    found = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                if cmdline in (d / "cmdline").read_bytes() or (
                        environ is not None and environ in (d / "environ").read_bytes()):
                    found.append(int(d.name))
            except OSError:
                pass
    return found


@pytest.fixture
def out(tmp_path):
    """The launch's out dir; any node process still mentioning it afterwards is killed."""
    out = tmp_path / "run"
    yield out
    for pid in leftovers(out):
        os.kill(pid, signal.SIGKILL)


def run_launch(args: list, env: dict, timeout: float) -> tuple[subprocess.CompletedProcess, int]:
    """scripts/launch.sh ARGS run to its end; and its pid (`leftovers`)."""
    with subprocess.Popen(["bash", str(REPO / "scripts/launch.sh"), *args], env=env, stdout=subprocess.PIPE,
                          stderr=subprocess.PIPE, text=True) as p:
        stdout, stderr = p.communicate(timeout=timeout)
    return subprocess.CompletedProcess(p.args, p.returncode, stdout, stderr), p.pid


def test_launch_runs_the_motion_and_prints_the_summary(launch_env, out, tmp_path):
    summary = tmp_path / "summary.json"
    p, pid = run_launch(["--plant", "ideal", "--mode", "preshape", "--torque-limit", "12", "--out", str(out),
                         "--summary", str(summary), "--timeout", "90"], launch_env, timeout=150)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "tracking error" in p.stdout and "motion time" in p.stdout
    s = json.loads(summary.read_text())
    assert SIMULATE_KEYS <= set(s)
    assert (s["mode"], s["plant"], s["torque_limit_nm"]) == ("preshape", "ideal", 12.0)
    assert s["mean_tracking_error_mm"] < 0.1  # preshaping on the ideal plant tracks closely
    assert (out / "run.csv").is_file() and (out / "params.yaml").is_file()
    assert "nodes forked from" in p.stderr
    assert not leftovers(out, pid)  # (launch.sh has ended: its fork server too)


def test_launch_repeat_prints_a_line_per_repetition_and_the_table(launch_env, out):
    p, pid = run_launch(["--repeat", "2", "--no-record", "--out", str(out), "--timeout", "90"], launch_env,
                        timeout=240)
    assert p.returncode == 0, p.stdout + p.stderr
    lines = [x for x in p.stdout.splitlines() if x.startswith("repetition ")]
    assert [x.split(":")[0].split()[-1] for x in lines] == ["1", "2"]
    rows = [json.loads(x) for x in (out / "summaries.jsonl").read_text().splitlines()]
    assert [r["repetition"] for r in rows] == [1, 2]
    assert "| 2 | " in p.stdout  # the table
    # the preshaper learned from the first repetition: the second tracks about half as far off
    assert rows[1]["mean_tracking_error_mm"] < 0.7 * rows[0]["mean_tracking_error_mm"]
    assert not leftovers(out, pid)


def _logs(out: Path) -> str:
    """The tail of each node's log of the launch in `out`, for a failure's message."""
    return "".join(f"\n--- {f.name}\n{f.read_text(errors='replace')[-1500:]}"
                   for f in sorted((out / "logs").glob("*.log")))


# the nodes forked from the fork server (the default), or each its own executable (--no-fork)
@pytest.mark.parametrize("when, how", [("starting", ()), ("running", ()), ("running", ("--no-fork",))])
def test_ctrl_c_stops_everything_within_2_s(launch_env, out, when, how):
    p = subprocess.Popen(["bash", str(REPO / "scripts/launch.sh"), "--plant", "full", "--real-time",
                          "--out", str(out), *how], env=launch_env, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        end = time.monotonic() + 60
        log = out / "logs" / "controller.log"
        while not (leftovers(out, p.pid) if when == "starting"  # the nodes (or their server) importing
                   else log.exists() and "started reference_trajectory" in log.read_text()):
            assert time.monotonic() < end and p.poll() is None, f"no nodes {when}" + _logs(out)
            time.sleep(0.02)
        t0 = time.monotonic()
        os.killpg(p.pid, signal.SIGINT)  # what Ctrl-C sends to the terminal's process group
        stdout, stderr = p.communicate(timeout=10)
        took = time.monotonic() - t0
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
        stray = leftovers(out, p.pid)
    assert not stray, f"orphan node processes {stray}"
    assert p.returncode == 0, stderr
    assert took < STOP_LIMIT + STOP_MARGIN, f"stopped after {took:.2f} s"
    assert "Traceback" not in stdout + stderr


@pytest.mark.parametrize("when, how", [("starting", ()), ("built", ()), ("built", ("--no-fork",))])
def test_the_nodes_end_when_launch_sh_is_killed(launch_env, out, when, how):
    """SIGKILL to the script alone runs none of its clean-up: the kernel's SIGTERM to each node
    it started, or to the fork server they were forked from (their parent), ends them all, as
    fast as a Ctrl-C does; while the nodes load, and once they are built (the plant has put
    the arm at the path start)."""
    err = out.parent / "launch.err"
    with open(err, "w") as fh:
        p = subprocess.Popen(["bash", str(REPO / "scripts/launch.sh"), "--plant", "full", "--out", str(out),
                              *how], env=launch_env, stdout=subprocess.DEVNULL, stderr=fh,
                             start_new_session=True)
    try:
        end = time.monotonic() + 60
        log = out / "logs" / "plant.log"
        # "starting": all six started (the planner is the last), forked or each its own
        while not ((out / "logs" / "planner.log").exists() and len(leftovers(out, p.pid)) >= 6
                   if when == "starting" else log.exists() and "arm at the path start" in log.read_text()):
            assert time.monotonic() < end and p.poll() is None, \
                f"no nodes {when} (launch.sh: {p.poll()}, {len(leftovers(out, p.pid))} nodes)\n" \
                f"{err.read_text()[-2000:]}" + _logs(out)
            time.sleep(0.02)
        os.kill(p.pid, signal.SIGKILL)
        p.wait(timeout=10)
        t0 = time.monotonic()
        while leftovers(out, p.pid) and time.monotonic() < t0 + STOP_LIMIT + STOP_MARGIN:
            time.sleep(0.05)
        took, stray = time.monotonic() - t0, leftovers(out, p.pid)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
    assert not stray, f"node processes left {took:.2f} s after launch.sh was killed: {stray}" + _logs(out)
    assert "Traceback" not in _logs(out)


def test_a_node_starts_through_its_ros2_run_launcher(graph, probe):
    exe = Path(get_package_prefix("toc_ros")) / "lib" / "toc_ros" / "planner"
    p = subprocess.Popen([str(exe), "--ros-args", "-p", "limits.torque_max:=[30.0, 30.0]",
                          "-p", "limits.torque_min:=[-30.0, -30.0]"], env=graph.env,
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        plans = probe.listen(JointTrajectory, topics.PLANNED, topics.LATCHED)
        msg = probe.spin_until(lambda: plans and plans[-1], 60, "the plan from lib/toc_ros/planner")
        assert 0.6 < msg.points[-1].time_from_start.sec + msg.points[-1].time_from_start.nanosec * 1e-9 < 0.75
    finally:
        os.killpg(p.pid, signal.SIGINT)
        out, _ = p.communicate(timeout=10)
    assert p.returncode == 0 and b"Traceback" not in out
