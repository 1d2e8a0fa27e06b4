"""How a planner's cost grows with the number of joints: its time per grid point.

`time_per_grid_point(models, methods, N)` times, on each model, `planner.plan` with each method
from the limits to the sampled 1 kHz trajectory on a path of its own each run (so that the
grid's path coefficients, the inner checks' coefficients and toppra's torque constraint are
evaluated in every run, as a user planning a new path pays them), and the evaluation of the
path coefficients at the grid nodes alone (three RNEA calls per node), after one warm-up run,
`repeats` times in turn in this one process. The figures to compare across arms are the time
per grid node and the ratios (medians of the ratios of the runs side by side); the absolute
times depend on the machine and its load.

`scaling_models()` builds the default set: the double pendulum (2 joints), the UR5 (6), the
Panda (7) and two UR5s in series (12, `model.chain_urdf`), each on a 5-waypoint path inside its
joint limits, with torque limits that can hold it (`study_limits`).
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from ..errors import InputError, PathError
from .planners import JointLimits

ROBOTS = ("double_pendulum", "ur5", "panda", "double_ur5")


def study_limits(arm, path) -> JointLimits:
    """Torque limits ±max(effort, 2 max |g(q)| along the path, 1 N m) per joint (the URDF's effort
    where it can hold the arm, room to move where it cannot or gives none) and the URDF's
    velocity limits where they are all > 0."""
    s = np.linspace(0.0, path.length, 101)
    hold = np.max(np.abs(arm.gravity_torque(path.joint(s))), axis=0)
    t = np.maximum.reduce([np.asarray(arm.effort_limit, float), 2.0 * hold, np.ones(arm.n)])
    v = np.asarray(arm.velocity_limit, float)
    return JointLimits(tuple(-t), tuple(t), tuple(v) if np.all(v > 0.0) else None)


def five_waypoint_path(arm, seed: int = 0, spread: float = 0.3):
    """A `JointPath` through 5 waypoints drawn uniformly within `spread` of each joint's range
    about its middle (at most ±spread π where the URDF gives no range), inside the limits."""
    from ..model.joint_path import JointPath

    lo, hi = np.asarray(arm.position_lower, float), np.asarray(arm.position_upper, float)
    limited = hi > lo
    mid = np.where(limited, 0.5 * (lo + hi), 0.0)
    half = spread * np.where(limited, np.minimum(0.5 * (hi - lo), np.pi), np.pi)
    bounds = (lo, hi) if np.all(limited) else (None, None)
    rng = np.random.default_rng(seed)
    for _ in range(100):
        w = rng.uniform(mid - half, mid + half, size=(5, arm.n))
        try:
            return JointPath(w, *bounds, arm.joint_names)
        except PathError:
            continue
    raise InputError(f"spread: {spread} gives no 5-waypoint spline inside the joint limits of {arm.source}")


def scaling_models(robots=ROBOTS, urdf_dir=None) -> dict:
    """{robot: model} (module docstring); each model has .arm, .path and .limits. The 12-joint
    chain's URDF is written to `urdf_dir` (default: a temporary directory)."""
    from ..model.chain_urdf import write_double_ur5
    from ..model.serial_arm import SerialArm

    out = {}
    for robot in robots:
        if robot == "double_ur5":
            d = Path(urdf_dir or tempfile.mkdtemp(prefix="toc_ros_chain_"))
            arm = SerialArm.from_urdf(write_double_ur5(d / "double_ur5.urdf"))
        else:
            arm = SerialArm.from_robot(robot)
        path = five_waypoint_path(arm)
        out[robot] = SimpleNamespace(config=None, arm=arm, path=path, limits=study_limits(arm, path))
    return out


METHODS = ("ni", "toppra")


def fresh(model):
    """`model` on a copy of its path: nothing of the planner's caches applies to it."""
    from ..model.joint_path import JointPath

    p = model.path
    return SimpleNamespace(config=None, arm=model.arm, limits=model.limits,
                           path=JointPath(p.waypoints, p.lower, p.upper, p.joint_names))


def _timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def time_per_grid_point(models, methods=METHODS, N: int = 1000, repeats: int = 7) -> list[dict]:
    """One row per model: robot, joints, N, nodes, coefficients_s (median) and
    coefficients_us_per_node, and per method <method>_s (median), <method>_us_per_node and
    <method>_over_coefficients (median of the per-run ratios); with both methods,
    toppra_over_ni (likewise).

    models : {name: model} with .arm, .path and .limits (`scaling_models`); methods : of METHODS.
    """
    from ..planner import plan
    from ..planner.grid import path_grid

    if isinstance(repeats, bool) or not isinstance(repeats, int) or repeats < 1:
        raise InputError(f"repeats: expected an integer >= 1, got {repeats!r}")
    unknown = [m for m in methods if m not in METHODS]
    if unknown:
        raise InputError(f"methods: {unknown} unknown; expected some of {', '.join(METHODS)}")
    rows = []
    for name, model in models.items():
        grid = path_grid(model, N)
        arm = model.arm
        runs = {"coefficients": lambda arm=arm, g=grid: arm.path_coefficients(g.theta, g.dtheta, g.ddtheta)}
        for m in methods:
            runs[m] = lambda m=m, model=model: plan(fresh(model), model.limits, method=m, grid_points=N,
                                                  check_toppra=False)
        for fn in runs.values():  # warm-up: imports, compiled kernels
            fn()
        times = {k: [] for k in runs}
        for _ in range(repeats):  # interleaved, so that a change of the machine's load hits all alike
            for k, fn in runs.items():
                times[k].append(_timed(fn))
        nodes = len(grid.s)
        coeff = statistics.median(times["coefficients"])
        row = {"robot": name, "joints": arm.n, "N": N, "nodes": nodes, "coefficients_s": coeff,
               "coefficients_us_per_node": coeff / nodes * 1e6}
        for m in methods:
            row[f"{m}_s"] = statistics.median(times[m])
            row[f"{m}_us_per_node"] = row[f"{m}_s"] / nodes * 1e6
            row[f"{m}_over_coefficients"] = statistics.median(
                t / c for t, c in zip(times[m], times["coefficients"]))
        if "ni" in methods and "toppra" in methods:
            row["toppra_over_ni"] = statistics.median(t / n for t, n in zip(times["toppra"], times["ni"]))
        rows.append(row)
    return rows
