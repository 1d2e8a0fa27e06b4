"""The offline closed loop of a serial arm: plan -> preshape -> PD controller <-> `SerialPlant`.

The same loop as the five-bar's (`runner.run_closed_loop`, one tick per controller period), on
a `SerialModel` whose config has `plant` and `controller` sections (docs/robots.md). The PD runs
in torque mode; the modes are the five-bar's preshaper stages (`modes.MODES`) except the
trapezoid, which is a tip-space profile of the five-bar:

- ``pd``: the planned positions straight into the PD (y = θ_d);
- ``preshape``: y = θ_d + z with the discrete PD's output on the nominal exactly the nominal
  drive torque (`controller.invert_pd`);
- ``preshape-friction``: as preshape, the friction model's torque T_f(θ̇_d) added first (eq. 21).

The nominal drive torque is what the drives must deliver on the planned motion: the rigid
body's u_d (the plan's) plus the rotors' N² J_r θ̈_d, which the planner does not know. The
friction model is the config's `friction` lines when it has them, else the plant's own viscous
and Coulomb friction as lines (offset ±F_c, slope b).
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from ..config import check_samples
from ..control.controller import PDController, PDGains
from ..control.preshaper import Preshaper, extend_at_rest
from ..errors import ConfigError
from ..model.friction import LinearFriction
from ..planner import plan
from ..plant.serial_plant import SerialPlant
from ..robot_config import DRIVE_LEVELS
from ..trajectory import Trajectory
from .metrics import joint_metrics, tool_metrics
from .modes import MODES
from .runner import Simulation, run_closed_loop

SERIAL_MODES = ("pd", "preshape", "preshape-friction")


def _sections(model):
    cfg = model.config
    if cfg.plant is None or cfg.controller is None:
        missing = " and ".join(k for k in ("plant", "controller") if getattr(cfg, k) is None)
        raise ConfigError(f"{missing}: the serial-arm config has no {missing} section; simulating needs "
                          "them (docs/robots.md, 'Simulating a serial arm'; config/ur5.yaml has both)")
    return cfg


def plant_friction(model) -> LinearFriction:
    """The friction lines the preshaper compensates: the config's `friction` section, else the
    plant's viscous and Coulomb friction (offset ±F_c, slope b per joint)."""
    cfg = _sections(model)
    if cfg.friction is not None:
        return LinearFriction.from_config(cfg.friction)
    p = cfg.plant
    coulomb, viscous = np.array(p.coulomb, float), np.array(p.viscous, float)
    return LinearFriction(coulomb, viscous, -coulomb, viscous)


def drive_trajectory(model, trajectory: Trajectory, settle_time: float = 0.0) -> Trajectory:
    """`trajectory` followed by `settle_time` s at rest at its end point, with its torque (and
    `rigid_torque`) the drives' nominal torque: the plan's plus the rotors' N² J_r θ̈_d, and at
    rest the gravity torque g(θ_end) that holds the arm there."""
    p = _sections(model).plant
    extended = extend_at_rest(trajectory, settle_time)
    rest = np.arange(len(extended.t)) >= len(trajectory.t)
    added = np.array(p.gear_ratio, float) ** 2 * np.array(p.rotor_inertia, float) * extended.theta_ddot
    added[rest] = model.arm.gravity_torque(trajectory.theta[-1])[0]
    meta = dict(extended.meta)
    if "rigid_torque" in meta:
        meta["rigid_torque"] = np.asarray(meta["rigid_torque"], float) + added
    return replace(extended, torque=extended.torque + added, meta=meta)


def make_serial_controller(model) -> PDController:
    """The torque-mode PD of the config's `controller` section."""
    return PDController.from_config(_sections(model).controller, "torque")


def _check_mode(mode: str) -> None:
    if mode not in SERIAL_MODES:
        raise ConfigError(f"mode: expected one of {', '.join(SERIAL_MODES)} for a serial arm, got {mode!r}")


def make_serial_preshaper(model, mode: str) -> Preshaper:
    """The torque-mode preshaper of a serial-arm mode (`SERIAL_MODES`)."""
    _check_mode(mode)
    return serial_preshaper(model, replace(_sections(model).preshaper, **MODES[mode]))


def serial_preshaper(model, stages=None) -> Preshaper:
    """The torque-mode preshaper with the stages of `stages` (a `PreshaperConfig`; default the
    config's `preshaper` section), inverting the config's PD and compensating `plant_friction`."""
    cfg = _sections(model)
    gains = PDGains.from_config(cfg.controller, "torque")
    return Preshaper(cfg.preshaper if stages is None else stages, None, gains, cfg.controller.period,
                     plant_friction(model), "torque")


def simulate_serial(model, mode: str = "preshape-friction", plant_level: str = "friction",
                    settle_time: float | None = None, trajectory: Trajectory | None = None) -> Simulation:
    """Plan (`planner.plan` with the config's planner section) -> preshape (per `mode`) ->
    closed loop on the `SerialPlant` at `plant_level`; `trajectory` skips planning.
    `Simulation.meta` holds `metrics.joint_metrics` and `metrics.tool_metrics` of the run
    ("joint_metrics", "tool_metrics")."""
    _check_mode(mode)  # before planning
    cfg = _sections(model)
    period = cfg.controller.period
    settle = cfg.runner.settle_time if settle_time is None else float(settle_time)
    if not (np.isfinite(settle) and settle >= 0):
        raise ConfigError(f"settle_time: expected a time >= 0 s, got {settle_time!r}")
    plant = SerialPlant.from_model(model, plant_level)  # checks the level before planning
    if trajectory is None:
        trajectory = plan(model, method=cfg.planner.method, grid_points=cfg.planner.grid_points,
                          sample_period=period).trajectory
    check_samples(f"simulate: (motion time {trajectory.duration:.4g} s + settle time {settle:g} s) / "
                  f"controller.period {period:g} s", (trajectory.duration + settle) / period + 1)
    reference = make_serial_preshaper(model, mode).shape(drive_trajectory(model, trajectory, settle))
    run = run_closed_loop(None, trajectory, reference, plant, make_serial_controller(model))
    run.meta["plant"] = plant_level
    return Simulation(mode, plant_level, None, trajectory, reference, run, trajectory.duration,
                      {"joint_metrics": joint_metrics(trajectory, run),
                       "tool_metrics": tool_metrics(model.arm, model.path, trajectory, run)})


def serial_loop_cases(model, levels=None, mode: str = "preshape-friction") -> dict:
    """Timing cases of a serial arm's closed loop over its optimal motion (no settling): level
    (default: every level of the config's drive) ->
    run(), each call one run on a fresh plant and controller returning (simulated time, wall time
    of the loop, wall time of the plant alone replaying the loop's commands), s. Plan and
    preshaping are done here, once, outside the timing."""
    cfg = _sections(model)
    traj = plan(model, method=cfg.planner.method, grid_points=cfg.planner.grid_points,
                sample_period=cfg.controller.period).trajectory
    reference = make_serial_preshaper(model, mode).shape(drive_trajectory(model, traj))

    def case(level):
        def run_once():
            plant = SerialPlant.from_model(model, level)
            run = run_closed_loop(None, traj, reference, plant, make_serial_controller(model))
            plant.reset(reference.theta_d[0])
            wall = time.perf_counter()
            for u in run.command:
                plant.step(u)
            return run.meta["simulated_time_s"], run.meta["loop_wall_time_s"], time.perf_counter() - wall
        return run_once

    return {level: case(level) for level in levels or DRIVE_LEVELS[cfg.plant.drive]}
