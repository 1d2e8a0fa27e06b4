"""Time-optimal motion along a specified path under box torque limits (paper §2, §6.3).

`plan(model, ...)` returns a `PlanResult`: the rest-to-rest trajectory sampled at 1 kHz, the
motion time and the phase-plane data. Every column of the trajectory is a sample of one
analytic s(t) (`motion.py`), and the limits hold for that motion between the samples too.
Two methods:

- ``"ni"``: phase-plane numerical integration (the paper's method; `solver.py` drives
  `integrate.py`), exact at dynamic singularities and with the friction lines of eq. 19-20
  inside the constraint;
- ``"toppra"``: toppra's reachability analysis on the same grid, the cross-check
  (`toppra_backend.py`; it cannot take viscous friction).

`trapezoid` and `equivalent_trapezoid` build the paper's trapezoidal tip-speed profile
(`trapezoid.py`).

Examples
--------
>>> from toc_ros.core.model.model import load_model
>>> result = plan(load_model(), grid_points=500)
>>> round(result.motion_time, 2)
1.17
"""

from __future__ import annotations

import logging
import math
import re
import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError, PlanningError, TocError
from ..trajectory import Trajectory
from .bounds import hold_check, limit_arrays, make_bounds, per_joint_limit, speed_limit
from .grid import path_grid
from .integrate import pieces
from .motion import PathMotion
from .phase_plane import SwitchingPoint, switching_points
from .sampling import interior_usage, sample_motion
from .solver import solve_ni
from .trapezoid import TrapezoidInfo, equivalent_trapezoid, trapezoid

__all__ = ["plan", "PlanResult", "PhaseData", "SwitchingPoint", "trapezoid", "equivalent_trapezoid",
           "TrapezoidInfo", "limit_usage", "METHODS"]

log = logging.getLogger(__name__)
METHODS = ("ni", "toppra")


@dataclass(frozen=True)
class PhaseData:
    """The phase plane of a plan at the integration nodes (the grid's N + 1 nodes, the graded
    rest cells, any refinement around MVC touches and, with friction, the node pairs at the
    Coulomb jumps and the edges of their bands; m nodes).

    s : (m,) m; s_dot : (m,) m/s, the optimal ṡ(s); s_dot_mvc : (m,) m/s, the velocity limit
    curve (inf where nothing limits ṡ); t : (m,) s, the time law at the nodes;
    switching_points : the MVC's switching points with their kind; switches : the control
    switches of the optimal profile, (s, "alpha->beta" | "beta->alpha").
    """

    s: np.ndarray
    s_dot: np.ndarray
    s_dot_mvc: np.ndarray
    t: np.ndarray
    switching_points: tuple[SwitchingPoint, ...] = ()
    switches: tuple[tuple[float, str], ...] = ()


@dataclass(frozen=True)
class PlanResult:
    """A time-optimal plan: the sampled trajectory plus how it was obtained.

    meta: grid_time_s, pieces, motion (the `PathMotion` the trajectory samples), friction
    (the lines planned with, or None) and for "ni" junctions, refined_touches and
    tightened_cells (grid cells whose limits were moved in, `solver.py`)."""

    trajectory: Trajectory
    motion_time: float
    phase: PhaseData
    method: str
    grid_points: int
    solve_time_s: float
    meta: dict = field(default_factory=dict)

    def sample(self, model, sample_period: float) -> Trajectory:
        """The plan's motion (`meta["motion"]`, the one s(t)) on the clock `sample_period` (s),
        e.g. 1e-5 to look between the 1 kHz samples; `model` is the planned one."""
        grid = path_grid(model, self.grid_points)
        return sample_motion(model, grid, self.meta["motion"], sample_period, self.meta.get("friction"),
                             dict(self.trajectory.meta))


def plan(model, limits=None, method: str = "ni", grid_points: int = 1000, friction=None,
         sample_period: float = 1e-3, check_toppra: bool = True) -> PlanResult:
    """Minimum-time rest-to-rest motion of `model.arm` along `model.path`.

    Parameters
    ----------
    model : Model (or any object with `.arm.path_coefficients(θ, f′, f″) -> (a, b, c)`,
        `.path.sample(s)` and `.path.length`)
    limits : LimitsConfig-like, torque_min / torque_max per joint (N m); default
        `model.config.limits`
    method : "ni" (phase-plane integration) or "toppra"
    grid_points : N, the number of grid intervals along the path (N + 1 nodes; the grid adds
        2 x 7 graded nodes at the rest ends, see `grid.END_GRADING`)
    friction : LinearFriction or None. Given, the plan keeps the total motor torque
        u_d + T_f(θ̇) within the limits; `trajectory.torque` is then u_d + T_f and
        `trajectory.meta["rigid_torque"]` holds u_d.
    sample_period : s, the trajectory's clock (1e-3: 1 kHz)
    check_toppra : with method "toppra", also the torque of its motion inside the grid cells
        (`meta["interior_max_torque_ratio"]`, by the exact inverse dynamics at the cells' check
        points); False leaves it None, so that a timing of toppra covers toppra's own work

    Returns
    -------
    PlanResult; `solve_time_s` covers limits to sampled trajectory, `meta["grid_time_s"]`
    the evaluation of the path dynamics on the grid (once per model and N; then a lookup).

    Raises
    ------
    InputError for bad arguments (limits not finite, zero or of the wrong sign, grid too
    coarse, unknown method); PlanningError where the limits cannot hold or move the arm
    (naming s, in the path's unit `path.s_unit` (m if absent), and the joint).
    """
    try:
        return _plan(model, limits, method, grid_points, friction, sample_period, check_toppra)
    except TocError as exc:
        unit = getattr(model.path, "s_unit", "m")
        if unit == "m":
            raise
        cls = PlanningError if isinstance(exc, PlanningError) else type(exc)
        raise cls(in_path_units(str(exc), unit)) from None


def in_path_units(message: str, unit: str) -> str:
    """A planner message with the path's arc lengths in `unit` (the core words them in m, the
    five-bar's tip path): "s=0.1234 m" -> "s=0.1234 rad", "m/s" -> "rad/s"."""
    message = re.sub(r"\bm/s\b", f"{unit}/s", message)
    return re.sub(r"(\d) m\b", rf"\1 {unit}", message)


def _plan(model, limits, method, grid_points, friction, sample_period, check_toppra=True) -> PlanResult:
    t0 = time.perf_counter()
    if method not in METHODS:
        raise InputError(f"planner.method: expected one of {', '.join(METHODS)}, got {method!r}")
    if not (isinstance(sample_period, (int, float)) and math.isfinite(sample_period)
            and 0.0 < sample_period <= 0.1):
        raise InputError(f"planner.sample_period: expected a number in (0, 0.1] s, got {sample_period!r}")
    if limits is None:
        limits = model.config.limits
    tg = time.perf_counter()
    grid = path_grid(model, grid_points)  # cached per (path, arm, N): limit-independent
    grid_time = time.perf_counter() - tg
    n = grid.a.shape[1]
    tmin, tmax = limit_arrays(limits, n)
    vmax = per_joint_limit(limits, "velocity_max", n)
    amax = per_joint_limit(limits, "acceleration_max", n)
    hold_check(grid.s, grid.c, tmin, tmax)
    if method == "ni":
        rows, lo, hi = grid, tmin, tmax
        if amax is not None:  # the joint accelerations as rows after the torques
            rows = grid.with_acceleration_rows()
            cap = np.minimum(amax, 1e300)  # a joint without a limit: a row that never binds
            lo, hi = np.concatenate([tmin, -cap]), np.concatenate([tmax, cap])
        sol = solve_ni(rows, lo, hi, friction, sample_period, model.arm, velocity_max=vmax)
        profile, s_nodes, bounds, x_mvc = sol.profile, sol.s, sol.bounds, sol.x_mvc
        motion = PathMotion.from_pieces(pieces(profile, s_nodes, sol.h), grid.length)
        x_nodes = profile.x
        # the switching points of the torque MVC: not along a joint velocity cap, where α < β
        x_torque = x_mvc if sol.follow is None else np.where(sol.follow, np.inf, x_mvc)
        sw = switching_points(bounds, x_torque, sol.u_mvc, x_nodes, friction, sol.dtheta,
                              np.searchsorted(s_nodes, grid.s[grid.piece_nodes[1:-1]]))
        switches = tuple(profile.switches)
        extra = {"junctions": len(profile.junctions), "refined_touches": len(profile.touches),
                 "tightened_cells": sol.tightened_cells}
        inside = sol.interior_max_torque_ratio
    else:
        from .toppra_backend import solve_toppra

        bounds = make_bounds(grid.s, grid.a, grid.b, grid.c, tmin, tmax, friction, grid.dtheta)
        x_mvc = bounds.mvc()
        if vmax is not None:
            x_mvc = np.minimum(x_mvc, speed_limit(grid.dtheta, vmax))
        s_nodes = grid.s
        extra_limits = {k: v for k, v in (("velocity_max", vmax), ("acceleration_max", amax))
                        if v is not None}
        x_nodes, cols = solve_toppra(model, grid, tmin, tmax, friction, **extra_limits)
        motion = PathMotion.from_pieces(cols, grid.length, linear=False)
        sw, switches, extra = [], (), {}
        inside = float(interior_usage(motion, grid, model.arm, tmin, tmax, friction).max()) \
            if check_toppra else None
    motion_time = motion.duration
    meta = {"method": method, "grid_points": grid_points, "grid_intervals": grid.n_intervals,
            "motion_time_s": motion_time,
            "torque_min": tmin.tolist(), "torque_max": tmax.tolist(),
            "velocity_max": None if vmax is None else vmax.tolist(),
            "acceleration_max": None if amax is None else amax.tolist(),
            "friction_aware": friction is not None,
            "interior_max_torque_ratio": inside}
    traj = sample_motion(model, grid, motion, sample_period, friction, meta)
    t_nodes = _node_times(motion, s_nodes)
    phase = PhaseData(s_nodes, np.sqrt(np.maximum(x_nodes, 0.0)), np.sqrt(x_mvc), t_nodes,
                      tuple(sw), switches)
    solve = time.perf_counter() - t0
    result_meta = {"grid_time_s": grid_time, "pieces": len(motion.s0), "motion": motion,
                   "friction": friction, **extra}
    log.debug("plan %s N=%d: T=%.5f s in %.2f ms", method, grid_points, motion_time, solve * 1e3)
    return PlanResult(traj, motion_time, phase, method, int(grid_points), solve - grid_time, result_meta)


def limit_usage(trajectory, limits, torque=None, rel_tol: float = 1e-3) -> dict:
    """How a trajectory uses the torque limits.

    torque : (m, n) N m to assess (default `trajectory.torque`). Returns max_torque_ratio
    (max over samples and joints of τ/τ_max or τ/τ_min, whichever side τ is on) and
    saturated_fraction (share of samples with some joint within `rel_tol` of a limit).
    """
    tmin, tmax = limit_arrays(limits, trajectory.torque.shape[1])
    tau = trajectory.torque if torque is None else np.asarray(torque, float)
    ratio = np.maximum(tau / tmax, tau / tmin)
    per_sample = ratio.max(axis=1)
    return {"max_torque_ratio": float(per_sample.max()),
            "saturated_fraction": float(np.mean(per_sample >= 1.0 - rel_tol))}


def _node_times(motion, s_nodes):
    """Time at each grid node from the piece start times (pieces start at nodes or inside)."""
    s0, t_start = motion.s0, motion.t0
    idx = np.searchsorted(s0, s_nodes, side="left")
    idx = np.clip(idx, 0, len(s0))
    t = np.empty(len(s_nodes))
    inner = idx < len(s0)
    t[~inner] = t_start[-1]
    t[inner] = t_start[idx[inner]]
    return t
