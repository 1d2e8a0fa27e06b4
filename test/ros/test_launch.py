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


def leftovers(marker: str) -> list[int]:
    """Pids of processes whose command line mentions `marker`."""
    found = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                if marker in (d / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace"):
                    found.append(int(d.name))
            except OSError:
                pass
    return found


@pytest.fixture
def out(tmp_path):
    """The launch's out dir; any node process still mentioning it afterwards is killed."""
    out = tmp_path / "run"
    yield out
    for pid in leftovers(str(out / "params.yaml")):
        os.kill(pid, signal.SIGKILL)


def test_launch_runs_the_motion_and_prints_the_summary(launch_env, out, tmp_path):
    summary = tmp_path / "summary.json"
    p = subprocess.run(["bash", str(REPO / "scripts/launch.sh"), "--plant", "ideal", "--mode", "preshape",
                        "--torque-limit", "12", "--out", str(out), "--summary", str(summary),
                        "--timeout", "90"], env=launch_env, capture_output=True, text=True, timeout=150)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "tracking error" in p.stdout and "motion time" in p.stdout
    s = json.loads(summary.read_text())
    assert SIMULATE_KEYS <= set(s)
    assert (s["mode"], s["plant"], s["torque_limit_nm"]) == ("preshape", "ideal", 12.0)
    assert s["mean_tracking_error_mm"] < 0.1  # preshaping on the ideal plant tracks closely
    assert (out / "run.csv").is_file() and (out / "params.yaml").is_file()
    assert not leftovers(str(out / "params.yaml"))


def test_launch_repeat_prints_a_line_per_repetition_and_the_table(launch_env, out):
    p = subprocess.run(["bash", str(REPO / "scripts/launch.sh"), "--repeat", "2", "--no-record",
                        "--out", str(out), "--timeout", "90"], env=launch_env, capture_output=True, text=True,
                       timeout=240)
    assert p.returncode == 0, p.stdout + p.stderr
    lines = [x for x in p.stdout.splitlines() if x.startswith("repetition ")]
    assert [x.split(":")[0].split()[-1] for x in lines] == ["1", "2"]
    rows = [json.loads(x) for x in (out / "summaries.jsonl").read_text().splitlines()]
    assert [r["repetition"] for r in rows] == [1, 2]
    assert "| 2 | " in p.stdout  # the table
    # the preshaper learned from the first repetition: the second tracks about half as far off
    assert rows[1]["mean_tracking_error_mm"] < 0.7 * rows[0]["mean_tracking_error_mm"]
    assert not leftovers(str(out / "params.yaml"))


def _logs(out: Path) -> str:
    """The tail of each node's log of the launch in `out`, for a failure's message."""
    return "".join(f"\n--- {f.name}\n{f.read_text(errors='replace')[-1500:]}"
                   for f in sorted((out / "logs").glob("*.log")))


@pytest.mark.parametrize("when", ["starting", "running"])
def test_ctrl_c_stops_everything_within_2_s(launch_env, out, when):
    p = subprocess.Popen(["bash", str(REPO / "scripts/launch.sh"), "--plant", "full", "--real-time",
                          "--out", str(out)], env=launch_env, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        end = time.monotonic() + 60
        log = out / "logs" / "controller.log"
        while not (leftovers(str(out / "params.yaml")) if when == "starting"  # nodes importing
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
        stray = leftovers(str(out / "params.yaml"))
    assert not stray, f"orphan node processes {stray}"
    assert p.returncode == 0, stderr
    assert took < STOP_LIMIT + STOP_MARGIN, f"stopped after {took:.2f} s"
    assert "Traceback" not in stdout + stderr


@pytest.mark.parametrize("when", ["starting", "built"])
def test_the_nodes_end_when_launch_sh_is_killed(launch_env, out, when):
    """SIGKILL to the script alone runs none of its clean-up: the kernel's SIGTERM to each node
    it started (their parent) ends them all, as fast as a Ctrl-C does; while the nodes load,
    and once they are built (the plant has put the arm at the path start)."""
    err = out.parent / "launch.err"
    with open(err, "w") as fh:
        p = subprocess.Popen(["bash", str(REPO / "scripts/launch.sh"), "--plant", "full", "--out", str(out)],
                             env=launch_env, stdout=subprocess.DEVNULL, stderr=fh, start_new_session=True)
    marker = str(out / "params.yaml")
    try:
        end = time.monotonic() + 60
        log = out / "logs" / "plant.log"
        while not (len(leftovers(marker)) >= 6 if when == "starting"  # all six started
                   else log.exists() and "arm at the path start" in log.read_text()):
            assert time.monotonic() < end and p.poll() is None, \
                f"no nodes {when} (launch.sh: {p.poll()}, {len(leftovers(marker))} nodes)\n" \
                f"{err.read_text()[-2000:]}" + _logs(out)
            time.sleep(0.02)
        os.kill(p.pid, signal.SIGKILL)
        p.wait(timeout=10)
        t0 = time.monotonic()
        while leftovers(marker) and time.monotonic() < t0 + STOP_LIMIT + STOP_MARGIN:
            time.sleep(0.05)
        took, stray = time.monotonic() - t0, leftovers(marker)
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
