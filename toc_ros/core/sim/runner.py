"""Deterministic offline closed loop: reference -> PD controller <-> plant, one tick per period.

At tick k (t_k = k T) the controller reads the encoder position of the plant's measurement
at t_k and the reference y_k, and its command is held by the plant over [t_k, t_k+1); the
plant returns the measurement at t_k+1. The ticks go through `control.follower.ReferenceFollower`,
as the controller node's do. Nothing depends on wall time or random state, so two
runs with the same inputs give identical arrays.

`simulate` is the whole offline pipeline behind `toc-ros simulate`: plan, preshape according to the mode, run,
and keep everything for the metrics.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field, replace

import numpy as np

from ..config import PLANT_LEVELS, check_samples
from ..control.controller import PDController, PDGains
from ..control.follower import ReferenceFollower
from ..control.preshaper import DriverGains, Preshaper, Reference
from ..errors import ConfigError
from ..model.friction import LinearFriction
from ..plant.plant import Plant
from ..trajectory import Trajectory
from .modes import MODES
from .nominal import config_friction, nominal_plan
from .result import RunResult

log = logging.getLogger(__name__)

def run_closed_loop(model, trajectory: Trajectory | None, reference: Reference, plant, controller,
                    settle_time: float = 0.0, start=None) -> RunResult:
    """Run the loop over the reference, then `settle_time` s more holding its last value.

    Parameters
    ----------
    model : Model (for the tip positions) or None (no tip positions: a serial arm's run)
    trajectory : the nominal (only its duration is used when given; the reference carries
        the nominal samples)
    reference : Reference from `Preshaper.shape`
    plant : object with `period`, `reset(theta) -> Measurement`, `step(command) -> Measurement`
    controller : PDController (reset here, so a used one may be passed)
    settle_time : s
    start : the plant's last Measurement to continue from (the plant is not reset; the run's
        times then count from it); None: the plant is reset at the reference's first nominal point
    """
    period = float(plant.period)
    if abs(period - controller.period) > 1e-12:
        raise ConfigError(f"runner: plant period {period} s differs from the controller period "
                          f"{controller.period} s")
    if len(reference) > 1 and abs(reference.t[1] - reference.t[0] - period) > 1e-9 * period:
        raise ConfigError(f"runner: reference sampled every {reference.t[1] - reference.t[0]:.6g} s, "
                          f"the plant period is {period:.6g} s")
    check_samples(f"runner: reference ({len(reference)} samples) + settle time {settle_time:g} s / "
                  f"period {period:g} s", len(reference) + settle_time / period)
    n = len(reference) + int(round(settle_time / period))
    y = np.concatenate([reference.y, np.repeat(reference.y[-1:], n + 1 - len(reference), axis=0)])
    joints = reference.y.shape[1]
    theta = np.empty((n + 1, joints))
    theta_dot, position, velocity = np.empty_like(theta), np.empty_like(theta), np.empty_like(theta)
    command, torque = np.empty((n, joints)), np.empty((n, joints))
    saturated = np.zeros((n, joints), bool)
    t = np.empty(n + 1)

    # the tolerance only matters to `start_index`; the loop starts the plant at y's first point
    follower = ReferenceFollower(controller, start_tolerance=np.pi)
    wall = time.perf_counter()
    m = plant.reset(reference.theta_d[0]) if start is None else start
    follower.start(reference.y, 0)  # resets the controller; y is held after its last sample
    for k in range(n + 1):
        t[k] = m.t
        theta[k], theta_dot[k] = m.theta, m.theta_dot
        position[k], velocity[k] = m.position, m.velocity
        if k == n:
            break
        u = follower.tick(m.position)
        command[k] = u
        m = plant.step(u)
        torque[k] = m.torque
        saturated[k] = np.asarray(m.saturated, bool) | controller.saturated
    wall = time.perf_counter() - wall

    motion_time = trajectory.duration if trajectory is not None else reference.motion_time
    meta = {"mode": controller.mode, "refused_commands": int(getattr(m, "refused", 0)),
            "loop_wall_time_s": wall, "simulated_time_s": n * period}
    tip = model.arm.forward_kinematics(theta) if model is not None else None
    return RunResult(t, theta, theta_dot, position, velocity, y, tip, command, torque, saturated,
                     motion_time, meta)


# --------------------------------------------------------------------------------------
# the whole pipeline


@dataclass(frozen=True)
class Simulation:
    """Everything one `simulate` call produced."""

    mode: str
    plant_level: str
    torque_limit: float | None
    trajectory: Trajectory
    reference: Reference
    run: RunResult
    plan_motion_time: float
    meta: dict = field(default_factory=dict)


def make_controller(model, drive: str | None = None) -> PDController:
    cfg = model.config.controller
    return PDController.from_config(cfg, drive or cfg.mode)


def make_preshaper(model, mode: str, drive: str | None = None,
                   friction: LinearFriction | None = None) -> Preshaper:
    """The preshaper for a simulate mode; `friction` overrides the config's lines."""
    if mode not in MODES:
        raise ConfigError(f"mode: expected one of {', '.join(MODES)}, got {mode!r}")
    cfg = model.config
    drive = drive or cfg.controller.mode
    friction = config_friction(model, friction)
    driver = DriverGains.from_config(cfg) if drive == "velocity" else None
    return Preshaper(replace(cfg.preshaper, **MODES[mode]), driver,
                     PDGains.from_config(cfg.controller, drive), cfg.controller.period, friction, drive)


def simulate(model, mode: str = "preshape-friction", plant_level: str = "full",
             torque_limit: float | None = None, motion_time: float | None = None,
             settle_time: float | None = None, friction: LinearFriction | None = None,
             drive: str | None = None, plant_config=None, trajectory: Trajectory | None = None,
             trapezoid_accel: float = 8.0, plan_friction: bool = False) -> Simulation:
    """Plan -> preshape (per `mode`) -> closed loop on the plant at `plant_level`.

    `friction` overrides the config's friction lines (compensation, friction-aware plan);
    `plan_friction` plans with them inside the torque limits; `plant_config` replaces
    `model.config` for the plant only (e.g. encoder quantisation off); `trajectory` skips
    planning.
    """
    if mode not in MODES:
        raise ConfigError(f"mode: expected one of {', '.join(MODES)}, got {mode!r}")
    cfg = model.config
    drive = drive or cfg.controller.mode
    period = cfg.controller.period
    settle = cfg.runner.settle_time if settle_time is None else float(settle_time)
    friction = config_friction(model, friction)
    if trajectory is None:
        nominal = nominal_plan(model, "trapezoid" if mode == "trapezoid" else "optimal",
                               torque_limit=torque_limit, friction_aware=plan_friction, friction=friction,
                               trapezoid_accel=trapezoid_accel, motion_time=motion_time, period=period)
        trajectory, t_opt = nominal.trajectory, nominal.optimal_time
    else:
        t_opt = trajectory.duration
    check_samples(f"simulate: (motion time {trajectory.duration:.4g} s + settle time {settle:g} s) / "
                  f"controller.period {period:g} s", (trajectory.duration + settle) / period + 1)
    reference = make_preshaper(model, mode, drive, friction).shape(trajectory, settle)
    plant = Plant(model, plant_config or cfg, plant_level, drive)
    run = run_closed_loop(model, trajectory, reference, plant, make_controller(model, drive))
    run.meta["plant"] = plant_level
    return Simulation(mode, plant_level, torque_limit, trajectory, reference, run, t_opt,
                      {"plan_friction": bool(plan_friction)})


def loop_benchmark(model, levels=PLANT_LEVELS, mode: str = "preshape-friction",
                   repeats: int = 3, progress=None) -> list[dict]:
    """Wall time of the closed loop over the optimal motion (no settling), per plant level.

    The plan and the preshaping are done once, outside the timing; each level's loop runs
    once to warm up, then `repeats` times (fresh plant and controller each time): median and
    fastest are kept. `realtime_factor` = simulated time / median wall time (> 1: faster than
    real time).
    """
    cfg = model.config
    drive = cfg.controller.mode
    traj = nominal_plan(model, "trapezoid" if mode == "trapezoid" else "optimal").trajectory
    reference = make_preshaper(model, mode, drive).shape(traj)
    rows = []
    for level in levels:
        if progress is not None:
            progress(f"{level} plant ({repeats} repeats)")
        walls = []
        for _ in range(max(repeats, 1) + 1):
            plant = Plant(model, cfg, level, drive)
            run = run_closed_loop(model, traj, reference, plant, make_controller(model, drive))
            walls.append(run.meta["loop_wall_time_s"])
        walls = walls[1:]  # drop the warm-up
        sim_time = run.meta["simulated_time_s"]
        median = float(np.median(walls))
        rows.append({"level": level, "mode": mode, "simulated_time_s": sim_time, "wall_time_s": median,
                     "wall_time_min_s": float(min(walls)), "repeats": len(walls),
                     "realtime_factor": sim_time / median})
    return rows
