"""ROS 2 nodes of toc_ros: planner, preshaper, controller, plant and evaluator.

Each `<name>_node.py` holds one `Node` subclass and a tiny `main()`; the nodes only convert
messages to arrays and back and call the core (`toc_ros.core`). Shared node plumbing:
`convert` (messages <-> arrays, validation), `params` (ROS parameters from the config
metadata), `runtime` (main(), the executor thread, waiting on a hot topic directly).
"""

import gc as _gc
import os as _os
import signal as _signal
import sys as _sys


def _quiet_exit(signum, frame):
    # at once, not by raising: an exception raised inside a C extension's initialisation
    # (scipy, numpy) comes out as an ImportError with a traceback. Nothing is open yet: no
    # context, no output written.
    _os._exit(0)


def end_quietly_on_signals() -> None:
    """SIGINT and SIGTERM end this process at once with 0 (until `runtime.main` takes them)."""
    for sig in (_signal.SIGINT, _signal.SIGTERM):
        _signal.signal(sig, _quiet_exit)


def set_parent_death_signal(sig: int) -> None:
    """Have the kernel send `sig` to this process when its parent ends (0: never; Linux only)."""
    if _sys.platform.startswith("linux"):
        import ctypes

        ctypes.CDLL(None).prctl(1, int(sig), 0, 0, 0)  # PR_SET_PDEATHSIG


def set_process_name(name: str) -> None:
    """Name this process `name` (at most 15 bytes) where `ps -e`, `top` and `pgrep` look (Linux
    only; its command line stays)."""
    if _sys.platform.startswith("linux"):
        import ctypes

        ctypes.CDLL(None).prctl(15, name.encode()[:15], 0, 0, 0)  # PR_SET_NAME


def _end_with_launcher() -> None:
    # scripts/launch.sh names itself in TOC_ROS_LAUNCHER_PID: a node it started (in a session of
    # its own, out of reach of the terminal) gets SIGTERM from the kernel when the script dies,
    # also by SIGKILL, which runs none of its clean-up. Only for the script's own child (not
    # under `ros2 run`, whose process would be the parent), and at once when it is gone already.
    launcher = _os.environ.get("TOC_ROS_LAUNCHER_PID", "")
    if not launcher.isdigit() or not _sys.platform.startswith("linux"):
        return
    pid = int(launcher)
    set_parent_death_signal(_signal.SIGTERM)
    if _os.getppid() != pid:
        set_parent_death_signal(0)
        try:
            _os.kill(pid, 0)
        except ProcessLookupError:
            _os._exit(0)


# A node process (`toc-ros-<node>`, `python -m toc_ros.nodes.<node>_node`, and the fork server
# `python -m toc_ros.nodes.forker` that the nodes of scripts/launch.sh come from) interrupted while its
# modules load (numpy, scipy, rclpy: a second or more) ends quietly; `runtime.main` takes the
# signals over before rclpy.init. Its cyclic garbage collector is off until the node is built
# (`runtime.main` turns it on): its passes over the growing heap of imported modules cost some
# 10 % of the imports' CPU time, and six processes start on two cores. Other programs importing
# this package keep their handlers and their collector.
_argv = getattr(_sys, "orig_argv", [])[1:4]  # (the script, or -m and the module, after an option)
if any(_os.path.basename(a).startswith("toc-ros-") or a == "toc_ros.nodes.forker"
       or (a.startswith("toc_ros.nodes.") and a.endswith("_node")) for a in _argv):
    end_quietly_on_signals()
    _gc.disable()
    _end_with_launcher()
