"""Robustness of a planner on random joint-space paths of serial arms (the UR5, the Panda).

Each path is a natural cubic spline (`JointPath`) through 3 to 8 waypoints drawn uniformly
inside the arm's joint limits shrunk by `margin` (a fraction of each joint's range, at both
ends). A spline can still overshoot the limits between waypoints; `JointPath` refuses such a
path, and the study draws again, counting the redraws. Path i of a robot comes from its own
generator `numpy.random.default_rng([seed, robot index, i])`, so any one path can be drawn
again alone (`random_path`).

Each path is planned under the URDF's torque and velocity limits (`planners.arm_limits`) by
the method under study (a name of `planners.PLANNERS` or any callable
`plan_one(model, limits, grid_points)` returning an object with `motion_time`) and, unless
switched off, by a reference (toppra on 10,000 grid intervals). The result counts the
failures by exception type and message (digits masked, so that one kind of failure at
different places counts as one), summarises the motion times and, where both succeed, the
relative difference of the method's motion time to the reference's, and checks the URDF's
torque and velocity limits on the 1 kHz samples of each plan's trajectory (its own torque
column: the arm's inverse dynamics of the samples).
"""

from __future__ import annotations

import re
import sys
import time
from collections import Counter
from types import SimpleNamespace

import numpy as np

from ..errors import InputError, PathError
from .planners import arm_limits, planner

ROBOTS = ("ur5", "panda")
MIN_WAYPOINTS, MAX_WAYPOINTS = 3, 8
REFERENCE = ("toppra", 10_000)
MAX_REDRAWS = 1000  # per path
PROGRESS_EVERY = 50
LIMIT_TOL = 2e-3  # a sampled limit counts as exceeded above (1 + LIMIT_TOL) x the limit


def _stderr(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def random_waypoints(rng, lower, upper, margin: float):
    """3 to 8 waypoints (k, n) uniform in [lower + m, upper - m], m = margin (upper - lower)."""
    lo, hi = np.asarray(lower, float), np.asarray(upper, float)
    span = hi - lo
    k = int(rng.integers(MIN_WAYPOINTS, MAX_WAYPOINTS + 1))
    return rng.uniform(lo + margin * span, hi - margin * span, size=(k, len(lo)))


def random_path(arm, seed: int, robot_index: int, i: int, margin: float = 0.1):
    """(JointPath, redraws): path i of the study of `arm` (module docstring)."""
    if not 0.0 <= margin < 0.5:
        raise InputError(f"margin: expected a fraction in [0, 0.5) of each joint's range, got {margin!r}")
    from ..model.joint_path import JointPath

    rng = np.random.default_rng([int(seed), int(robot_index), int(i)])
    for redraws in range(MAX_REDRAWS + 1):
        w = random_waypoints(rng, arm.position_lower, arm.position_upper, margin)
        try:
            return JointPath(w, arm.position_lower, arm.position_upper, arm.joint_names), redraws
        except PathError:
            continue
    raise InputError(f"margin: {margin} leaves no room: {MAX_REDRAWS} random splines in a row left the "
                     "joint limits; raise the margin")


def failure_key(exc: BaseException) -> tuple[str, str]:
    """(exception type, message with every number masked as #)."""
    msg = re.sub(r"[-+]?\d+(\.\d+)?([eE][-+]?\d+)?", "#", str(exc).splitlines()[0] if str(exc) else "")
    return type(exc).__name__, msg


def limit_ratios(trajectory, limits) -> tuple[float, float | None]:
    """Worst τ/limit and |θ̇|/velocity_max (None without one) over the samples of a trajectory."""
    tmin, tmax = np.asarray(limits.torque_min, float), np.asarray(limits.torque_max, float)
    tau = np.asarray(trajectory.torque, float)
    torque = float(np.max(np.maximum(tau / tmax, tau / tmin)))
    vmax = getattr(limits, "velocity_max", None)
    if vmax is None:
        return torque, None
    return torque, float(np.max(np.abs(trajectory.theta_dot) / np.asarray(vmax, float)))


def _try(plan_one, model, limits, grid_points):
    """(motion time or None, failure key or None, seconds, limit ratios or None)."""
    t0 = time.perf_counter()
    try:
        result = plan_one(model, limits, grid_points)
    except Exception as exc:  # noqa: BLE001 - a study counts every failure, by type
        return None, failure_key(exc), time.perf_counter() - t0, None
    dt = time.perf_counter() - t0
    traj = getattr(result, "trajectory", None)
    return float(result.motion_time), None, dt, None if traj is None else limit_ratios(traj, limits)


def _summary(values) -> dict | None:
    v = np.asarray([x for x in values if x is not None], float)
    if v.size == 0:
        return None
    return {"min": float(v.min()), "median": float(np.median(v)), "max": float(v.max())}


def _failures(keys) -> dict:
    """{type: {masked message: count}} of the failure keys."""
    out: dict = {}
    for (kind, msg), count in Counter(k for k in keys if k is not None).most_common():
        out.setdefault(kind, {})[msg] = count
    return out


def _excess(rows) -> dict:
    """Over the paths with a sampled trajectory: the worst torque and velocity ratios and how
    many paths exceed a limit by more than LIMIT_TOL."""
    out = {}
    for key in ("max_torque_ratio", "max_velocity_ratio"):
        v = [(row["path"], row[key]) for row in rows if row.get(key) is not None]
        if v:
            worst = max(v, key=lambda p: p[1])
            over = sum(r > 1.0 + LIMIT_TOL for _, r in v)
            out[key] = {"max": worst[1], "path": worst[0], "paths_over": over, "paths": len(v)}
    return out


def robustness(robots=ROBOTS, paths: int = 1000, grid_points: int = 1000, seed: int = 0,
               method="ni", reference=REFERENCE, margin: float = 0.1, progress=_stderr,
               arms=None) -> dict:
    """The study (module docstring) on each robot of `robots` (names for `SerialArm.from_robot`).

    method : a name of `planners.PLANNERS` or a callable plan_one(model, limits, grid_points);
    reference : (method, grid_points) planned on every path as well, or None; skipped when it is
    the method under study at the same grid; progress(text) every 50 paths (None: silent);
    arms : {robot: SerialArm} to use instead of loading `robots`.

    Returns {robot: {...}}: paths, redrawn (splines refused and drawn again), grid_points,
    succeeded, failures ({type: {message: count}}), motion_time_s (min, median, max),
    solve_time_s (median, s per path) and, with a reference, reference (its method,
    grid_points, succeeded, failures) and relative_difference ((T - T_ref)/T_ref where both
    succeed: count, median, max_abs, and the paths of the largest five), limits (for a plan
    with a sampled trajectory: max_torque_ratio and max_velocity_ratio, each with its worst
    path and the number of paths above 1 + LIMIT_TOL), plus per_path [{path, waypoints,
    redraws, motion_time_s, max_torque_ratio, max_velocity_ratio, reference_time_s}].
    """
    if isinstance(paths, bool) or not isinstance(paths, (int, np.integer)) or paths < 1:
        raise InputError(f"paths: expected an integer >= 1, got {paths!r}")
    plan_one = planner(method)
    name = method if isinstance(method, str) else getattr(method, "__name__", "callable")
    ref = None
    if reference is not None:
        ref_method, ref_grid = reference
        if not (ref_method == method and int(ref_grid) == int(grid_points)):
            ref = (planner(ref_method), ref_method, int(ref_grid))
    from ..model.serial_arm import SerialArm

    out = {}
    for r, robot in enumerate(robots):
        arm = (arms or {}).get(robot) or SerialArm.from_robot(robot)
        limits = arm_limits(arm)
        rows, keys, ref_keys, solve = [], [], [], []
        redrawn = 0
        for i in range(paths):
            path, redraws = random_path(arm, seed, r, i, margin)
            redrawn += redraws
            model = SimpleNamespace(config=None, arm=arm, path=path)
            t, key, dt, ratios = _try(plan_one, model, limits, grid_points)
            keys.append(key)
            solve.append(dt)
            row = {"path": i, "waypoints": len(path.waypoints), "redraws": redraws, "motion_time_s": t}
            if key is not None:
                row["failure"] = list(key)
            if ratios is not None:
                row["max_torque_ratio"], row["max_velocity_ratio"] = ratios
            if ref is not None:
                t_ref, key_ref, _, _ = _try(ref[0], model, limits, ref[2])
                ref_keys.append(key_ref)
                row["reference_time_s"] = t_ref
                if key_ref is not None:
                    row["reference_failure"] = list(key_ref)
            rows.append(row)
            if progress is not None and ((i + 1) % PROGRESS_EVERY == 0 or i + 1 == paths):
                failed = sum(k is not None for k in keys)
                progress(f"robustness {robot} {name} N={grid_points}: {i + 1}/{paths} paths, "
                         f"{failed} failed, {redrawn} redrawn")
        res = {"method": name, "paths": paths, "redrawn": redrawn, "margin": margin,
               "grid_points": int(grid_points), "joints": arm.n,
               "succeeded": sum(k is None for k in keys), "failures": _failures(keys),
               "motion_time_s": _summary(row["motion_time_s"] for row in rows),
               "solve_time_s": {"median": float(np.median(solve))},
               "limits": _excess(rows)}
        if ref is not None:
            res["reference"] = {"method": ref[1], "grid_points": ref[2],
                                "succeeded": sum(k is None for k in ref_keys),
                                "failures": _failures(ref_keys)}
            both = [(row["path"], (row["motion_time_s"] - row["reference_time_s"]) / row["reference_time_s"])
                    for row in rows if row["motion_time_s"] is not None and row.get("reference_time_s")]
            rel = np.array([d for _, d in both])
            worst = sorted(both, key=lambda p: -abs(p[1]))[:5]
            res["relative_difference"] = {
                "count": len(both),
                "median": float(np.median(rel)) if len(rel) else None,
                "max_abs": float(np.max(np.abs(rel))) if len(rel) else None,
                "largest": [{"path": i, "relative_difference": float(d)} for i, d in worst]}
        res["per_path"] = rows
        out[robot] = res
    return out
