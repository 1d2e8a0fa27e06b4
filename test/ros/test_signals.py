"""SIGINT and SIGTERM end a node within 2 s with no traceback, whatever it is doing.

- while the process starts: loading its modules, in `rclpy.init`, building the node (the
  planner plans in its constructor), at delays spread over its start-up;
- while it is busy: the preshaper shaping a 100,000-point plan (some seconds of work in one
  callback).

The bound is the README's 2 s plus the margin a loaded 2-core machine needs for the
interpreter's exit (`STOP_MARGIN`, as in test_faults.py).
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest
from rclpy.duration import Duration
from trajectory_msgs.msg import JointTrajectory

from toc_ros.core.model.model import load_model
from toc_ros.core.planner import trapezoid
from toc_ros.nodes import topics
from toc_ros.nodes.convert import trajectory_to_msg
from toc_ros.nodes.runtime import SignalExit

STOP_LIMIT, STOP_MARGIN = 2.0, 1.0
LONG_PLAN_S = 100.0  # s at 1 kHz: 100,001 points


@pytest.fixture
def graph(spawned_graph):
    """Each node a new interpreter here: a node's start and end as a process of its own are under test."""
    return spawned_graph


def stop_time(graph, key: str, sig) -> tuple[float, int]:
    """Send `sig` to the node's process group; (seconds until it ended, its exit code)."""
    p = graph.procs[key]
    t0 = time.monotonic()
    graph.send_signal(key, sig)
    try:
        code = p.wait(timeout=STOP_LIMIT + STOP_MARGIN + 5.0)
    except subprocess.TimeoutExpired:
        code = None
    return time.monotonic() - t0, code


@pytest.mark.parametrize("delay", [0.2, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0])
def test_a_signal_while_the_node_starts_ends_it_quietly(graph, delay):
    sig = signal.SIGINT if int(delay * 2) % 2 == 0 else signal.SIGTERM
    graph.start("planner")  # builds the model and plans in its constructor
    time.sleep(delay)
    elapsed, code = stop_time(graph, "planner", sig)
    log = graph.log("planner")
    assert code is not None and elapsed < STOP_LIMIT + STOP_MARGIN, (elapsed, log[-2000:])
    assert code == 0, log[-2000:]
    assert "Traceback" not in log and "RCLError" not in log, log[-3000:]


def test_sigterm_while_the_preshaper_shapes_a_long_plan_ends_it(graph, probe):
    traj = trapezoid(load_model(), motion_time=LONG_PLAN_S)
    assert len(traj) == int(round(LONG_PLAN_S * 1000)) + 1
    pub = probe.publisher(JointTrajectory, topics.PLANNED, topics.LATCHED)
    graph.start("preshaper")
    probe.spin_until(lambda: pub.get_subscription_count() >= 1, 60, "the preshaper to subscribe")
    pub.publish(trajectory_to_msg(traj))
    assert pub.wait_for_all_acked(Duration(seconds=60)), "the preshaper did not take the plan"
    # reading and shaping 100,001 points takes the node some seconds (about 3 s on one core
    # of the 2-core machine): 0.5 s after it took the message it is at work on it
    probe.spin_for(0.5)
    elapsed, code = stop_time(graph, "preshaper", signal.SIGTERM)
    log = graph.log("preshaper")
    assert "published reference_trajectory" not in log, "the shaping ended before the signal: " + log
    assert code is not None and elapsed < STOP_LIMIT + STOP_MARGIN, (elapsed, log[-2000:])
    assert code == 0 and "Traceback" not in log, log[-3000:]


def test_after_a_signal_an_object_left_half_built_does_not_print_a_traceback():
    """An executor interrupted in its constructor raises from its __del__ later; once a signal
    ends the node, such noise is dropped (and before it, it is not)."""
    code = (
        "import os, signal\n"
        "from toc_ros.nodes.runtime import SignalExit\n"
        "class Half:\n"
        "    def __del__(self):\n"
        "        raise AttributeError('half-built')\n"
        "Half()\n"  # before any signal: reported as usual
        "s = SignalExit()\n"
        "try:\n"
        "    os.kill(os.getpid(), signal.SIGINT)\n"
        "except KeyboardInterrupt:\n"
        "    s.disarm()\n"  # as runtime.main does once it has the interrupt
        "Half()\n"  # after it: dropped
        "print('end')\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and p.stdout.strip() == "end", p.stderr
    assert p.stderr.count("half-built") == 1


@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM"])
def test_an_interrupt_inside_exec_of_a_string_still_ends_the_process_with_0(sig):
    """A signal that lands while a library runs `exec` on a string (scipy does while numba
    loads a node's first kernel) and is caught by the node's main ends the process with 0: a
    bare KeyboardInterrupt passing through such an exec makes CPython 3.11 end the process by
    SIGINT (-2) after its clean end."""
    code = (
        "import os, signal\n"
        "from toc_ros.nodes.runtime import SignalExit\n"
        "s = SignalExit()\n"
        "try:\n"
        f"    exec('os.kill(os.getpid(), signal.{sig}); import time; time.sleep(5)')\n"
        "except KeyboardInterrupt:\n"
        "    s.disarm()\n"
        "    print('caught')\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert (p.returncode, p.stdout.strip()) == (0, "caught"), p.stderr


def test_an_interrupt_lost_in_a_c_callback_comes_again():
    """A signal that lands in Python code C calls back (a ctypes callback, as numba's object
    cache is while a node loads its kernels) raises there, and ctypes reports and drops the
    exception: the interrupt is sent again until the node has it, so the node still ends at
    once rather than when it would next wait on rclpy."""
    code = (
        "import ctypes, os, signal, time\n"
        "from toc_ros.nodes.runtime import SignalExit\n"
        "s = SignalExit()\n"
        "def callback():\n"
        "    os.kill(os.getpid(), signal.SIGTERM)\n"  # raises here, and ctypes drops it
        "    time.sleep(10)\n"
        "t0 = time.monotonic()\n"
        "try:\n"
        "    ctypes.CFUNCTYPE(None)(callback)()\n"
        "    time.sleep(10)\n"
        "    print('not interrupted')\n"
        "except KeyboardInterrupt:\n"
        "    s.disarm()\n"
        "    print(f'caught {time.monotonic() - t0:.3f}')\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    words = p.stdout.split()
    assert p.returncode == 0 and words[:1] == ["caught"], (p.stdout, p.stderr)
    # the first repeat, SignalExit.REPEAT_S after the signal (without it: the 10 s sleep)
    assert SignalExit.REPEAT_S <= float(words[1]) < 1.0, p.stdout
