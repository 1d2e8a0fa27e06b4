"""Writes plant_reference.npz: the plant's outputs on fixed command sequences, for
test_plant_kernels.py.

For every level (ideal, friction, full), driver mode (velocity, torque) and inverter model
(averaged, switching), with the arm-as-built effects (model error, computation delay, base
mode, friction structure) off and on: per step the host position, the velocity estimate,
the torque, θ, θ̇, the saturation flags, the limiter counts and the base angle, and the
energy terms every 50 steps. The file committed beside this script was made by the plant
with the hand-written (pure Python) integrator, driver and inverter loops, before the
compiled kernels replaced them.

    python test/core/data/make_plant_reference.py
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from toc_ros.core.model.model import load_model
from toc_ros.core.plant.plant import Plant

OUT = Path(__file__).resolve().parent / "plant_reference.npz"
LEVELS = ("ideal", "friction", "full")
MODES = ("velocity", "torque")
PWMS = ("averaged", "switching")
STEPS = 400
ENERGY = ("electrical_in", "copper", "magnetic", "motor_work", "friction_work")


def config(model, pwm: str, as_built: bool):
    """The model's config with `driver.pwm` set and the as-built blocks switched off or on."""
    cfg = model.config
    pc = cfg.plant
    if not as_built:
        pc = dataclasses.replace(
            pc, model_error=dataclasses.replace(pc.model_error, enabled=False),
            drive_dynamics=dataclasses.replace(pc.drive_dynamics, enabled=False),
            base=dataclasses.replace(pc.base, enabled=False),
            friction_structure=dataclasses.replace(pc.friction_structure, enabled=False))
    else:
        pc = dataclasses.replace(
            pc, model_error=dataclasses.replace(pc.model_error, enabled=True),
            drive_dynamics=dataclasses.replace(pc.drive_dynamics, enabled=True),
            base=dataclasses.replace(pc.base, enabled=True),
            friction_structure=dataclasses.replace(pc.friction_structure, enabled=True))
    return dataclasses.replace(cfg, plant=pc, driver=dataclasses.replace(cfg.driver, pwm=pwm))


def commands(mode: str, n: int = STEPS) -> np.ndarray:
    """Fixed commands: both joints driven and reversing, a pause inside the break-away bands
    (joints stop and stick), one joint driven with the other held, twice the ratings
    (limits, limiter), and one non-finite command (refused)."""
    t = np.arange(n) * 1e-3
    if mode == "torque":
        c = np.stack([6.0 * np.sin(2 * np.pi * 3.0 * t), 5.0 * np.cos(2 * np.pi * 2.0 * t) - 1.0], 1)
        c[(t > 0.10) & (t < 0.20)] = (-1.0, 0.5)
        c[(t > 0.20) & (t < 0.25), 1] = 0.2
        c[(t > 0.25) & (t < 0.30), 0] = 1.0
        c[(t > 0.30) & (t < 0.36)] = (60.0, -60.0)
        c[(t > 0.36)] = (-60.0, 60.0)
    else:
        c = np.stack([0.8 * np.sin(2 * np.pi * 3.0 * t), 0.6 * np.cos(2 * np.pi * 2.0 * t) - 0.2], 1)
        c[(t > 0.10) & (t < 0.20)] = (0.0, 0.0)
        c[(t > 0.20) & (t < 0.25), 1] = 0.5
        c[(t > 0.30) & (t < 0.36)] = (40.0, -40.0)
        c[(t > 0.36)] = (-40.0, 40.0)
    c[57] = (math.nan, 1.0)
    return c


def run(model, level: str, mode: str, pwm: str, as_built: bool) -> dict:
    p = Plant(model, config(model, pwm, as_built), level=level, mode=mode)
    theta0 = model.path.joint([0.5 * model.path.length])[0]
    p.reset(theta0, (0.4, -0.3))
    rows, flags, energies = [], [], []
    for k, c in enumerate(commands(mode)):
        m = p.step(c)
        rows.append(np.r_[m.t, m.position, m.velocity, m.torque, m.theta, m.theta_dot, m.base])
        flags.append(np.r_[m.saturated, m.limited, m.refused])
        if (k + 1) % 50 == 0:
            e = p.energy()
            energies.append([e[key] for key in ENERGY])
    return {"rows": np.array(rows), "flags": np.array(flags, dtype=np.int64),
            "energy": np.array(energies)}


def main() -> None:
    model = load_model()
    out = {}
    for level in LEVELS:
        for mode in MODES:
            for pwm in PWMS:
                for as_built in (False, True):
                    key = f"{level}_{mode}_{pwm}_{'asbuilt' if as_built else 'nominal'}"
                    for name, value in run(model, level, mode, pwm, as_built).items():
                        out[f"{key}/{name}"] = value
                    print(key)
    np.savez_compressed(OUT, **out)


if __name__ == "__main__":
    main()
