"""What the arm as built has that the nominal model lacks (the `full` level's effects).

The planner and the preshaper use the identified model; the real arm differs from it in
the ways the paper names (§5-6): the identified parameters are off by a few per cent, the
driver has dynamics of its own (the overshoots after each switch of Fig 20), the base frame
has structural modes (they bounded the paper's PD gains), and the friction is not the
straight lines of eq. 19-20. Each effect is a config block under `plant` with an `enabled`
switch (docs/plant.md):

- `model_error`: the plant integrates an arm whose masses, centres of mass, inertias and
  payload are the nominal ones times (1 + error) (`true_arm`), and its driver's velocity-loop
  gains and motors' torque constants differ from the settings the preshaper inverts
  (`true_driver`, `true_motor`);
- `drive_dynamics`: the current command the driver computes from an encoder sample takes
  effect `computation_delay` loop periods later (`CommandDelay`);
- `base`: a torsional mode of the base frame, driven by both motors' reaction torques; the
  encoders measure each rotor against the base (`BaseMode`);
- `friction_structure`: the Stribeck dip from break-away to Coulomb, a position-dependent
  ripple (`FrictionRipple`) and a trial-to-trial drift of the whole friction drawn from
  `plant.seed`, correlated between consecutive repetitions of a motion (`true_friction`).

The per-step pieces are compiled kernels (numba) the plant's step calls: `ripple_torque`,
`delay_step` and `base_step`; the classes hold their parameters and state in float64 arrays.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from numba import njit
from scipy.linalg import expm

from ..config import (
    ArmConfig,
    DriverConfig,
    FrictionStructureConfig,
    JointFrictionConfig,
    ModelErrorConfig,
    MotorConfig,
)
from ..errors import InputError


def true_arm(arm: ArmConfig, error: ModelErrorConfig) -> ArmConfig:
    """The arm as built: each parameter the nominal one times (1 + its error)."""
    if not error.enabled:
        return arm
    links = tuple(replace(link, mass=link.mass * (1.0 + em), com=link.com * (1.0 + ec),
                          inertia=link.inertia * (1.0 + ei))
                  for link, em, ec, ei in zip(arm.links, error.link_mass, error.link_com,
                                              error.link_inertia))
    return replace(arm, links=links, rotor_inertia=_scaled(arm.rotor_inertia, error.rotor_inertia),
                   payload_mass=arm.payload_mass * (1.0 + error.payload_mass))


def _scaled(values, errors) -> tuple[float, ...]:
    return tuple(v * (1.0 + e) for v, e in zip(values, errors))


def true_driver(driver: DriverConfig, error: ModelErrorConfig) -> DriverConfig:
    """The driver as built: its velocity-loop gains K_va, K_fv times (1 + error)."""
    return replace(driver, velocity_loop_gain=_scaled(driver.velocity_loop_gain, error.velocity_loop_gain),
                   velocity_feedback_gain=_scaled(driver.velocity_feedback_gain,
                                                  error.velocity_feedback_gain))


def true_motor(motor: MotorConfig, error: ModelErrorConfig) -> MotorConfig:
    """The motors as built: torque (= back-EMF) constant K_t times (1 + error)."""
    return replace(motor, torque_constant=_scaled(motor.torque_constant, error.torque_constant))


def friction_drift(structure: FrictionStructureConfig, seed: int, trial: int = 0) -> tuple[float, float]:
    """Per joint, the factor (1 + drift z) of the friction in repetition `trial` of a motion.

    z is standard normal per joint and an AR(1) process over the trials, drawn from `seed`:
    z_0 ~ N(0, 1), z_k = ρ z_(k−1) + sqrt(1 − ρ²) w_k with w_k ~ N(0, 1) and
    ρ = `structure.drift_correlation`, so every trial has the configured spread and consecutive
    trials differ by drift sqrt(2 (1 − ρ)) (one standard deviation). The same seed and trial
    give the same factors.
    """
    if not structure.enabled or structure.drift == 0.0:
        return (1.0, 1.0)
    if trial < 0:
        raise InputError(f"plant trial: expected a repetition index >= 0, got {trial!r}")
    rng = np.random.default_rng(seed)
    z = rng.standard_normal(2)
    rho = structure.drift_correlation
    for _ in range(trial):
        z = rho * z + math.sqrt(1.0 - rho * rho) * rng.standard_normal(2)
    return tuple(float(max(1.0 + structure.drift * x, 0.0)) for x in z)


def true_friction(joints: tuple[JointFrictionConfig, ...], structure: FrictionStructureConfig,
                  seed: int, trial: int = 0) -> tuple[JointFrictionConfig, ...]:
    """The true joint friction of repetition `trial`: the config's scaled by the drift; without
    the structure, Coulomb + viscous with the break-away at Coulomb (no Stribeck dip)."""
    out = []
    for joint, f in zip(joints, friction_drift(structure, seed, trial)):
        sides = []
        for d in (joint.positive, joint.negative):
            breakaway = d.breakaway if structure.enabled else d.coulomb
            sides.append(replace(d, breakaway=breakaway * f, coulomb=d.coulomb * f, viscous=d.viscous * f))
        out.append(replace(joint, positive=sides[0], negative=sides[1]))
    return tuple(out)


class FrictionRipple:
    """Position-dependent friction: a · sin(n θ) against the motion of each moving joint (N m).

    It averages to zero over each ripple period, so the lines identified from long square
    waves are not biased by it; compensating with the lines leaves it as a residual.
    `params`: per joint (rows) the amplitude and the cycles per radian."""

    def __init__(self, structure: FrictionStructureConfig):
        on = structure.enabled
        self.amplitude = tuple(a if on else 0.0 for a in structure.ripple)
        self.cycles = structure.ripple_cycles
        self.active = any(self.amplitude)
        self.params = np.array([(self.amplitude[j], self.cycles[j]) for j in range(2)], dtype=float)

    def torque(self, theta, direction) -> tuple[float, float]:
        """Friction torque on each joint at angles θ (rad), moving in `direction` (+1, −1, 0)."""
        return tuple(ripple_torque(int(d), a, float(n), float(th)) for th, d, a, n in
                     zip(theta, direction, self.amplitude, self.cycles))


@njit(cache=True)
def ripple_torque(d, a, n, theta):
    """The ripple d · a · sin(n θ) (N m) of a joint at θ (rad) moving in direction d."""
    return d * a * math.sin(n * theta)


class CommandDelay:
    """The driver's computation delay: the current command computed at one loop instant takes
    effect `periods` loop periods later (before the first, the arm's start commands zero).

    `queue`: the commands waiting (a ring of `periods` rows, the oldest at `head`)."""

    def __init__(self, periods: int):
        self.periods = periods
        self.queue = np.zeros((max(periods, 1), 2))
        self.reset()

    def reset(self) -> None:
        self.queue[:] = 0.0
        self.head = 0

    def __call__(self, current):
        """The current command (A, per joint) that acts this period, given this period's new one."""
        if self.periods == 0:
            return current
        i0, i1, self.head = delay_step(self.queue, self.head, float(current[0]), float(current[1]))
        return [i0, i1]


@njit(cache=True)
def delay_step(queue, head, i0, i1):
    """Push this period's command (i0, i1) into the ring `queue` (oldest at row `head`) and
    take out the one that acts now; returns it and the new head."""
    out0, out1 = queue[head, 0], queue[head, 1]
    queue[head, 0], queue[head, 1] = i0, i1
    return out0, out1, (head + 1) % queue.shape[0]


class BaseMode:
    """Torsional mode of the base frame: J φ̈ + 2ζωJ φ̇ + Jω² φ = −(τ1 + τ2).

    Integrated exactly over each control period with the period's mean motor torques held
    (zero-order hold: a matrix exponential computed once; `params` holds its entries a00, a01,
    a10, a11, b0, b1). The encoders see θ − φ; the base's rotation is small (micro-radians):
    its effect on the arm's own dynamics and on the motors' commutation is neglected.
    `state`: φ (rad) and φ̇ (rad/s).
    """

    def __init__(self, inertia: float, frequency: float, damping_ratio: float, period: float):
        w = 2.0 * math.pi * frequency
        a = np.array([[0.0, 1.0, 0.0], [-w * w, -2.0 * damping_ratio * w, -1.0 / inertia],
                      [0.0, 0.0, 0.0]])
        ad = expm(a * period)  # the third state is the held reaction torque τ1 + τ2
        self.params = np.array((ad[0, 0], ad[0, 1], ad[1, 0], ad[1, 1], ad[0, 2], ad[1, 2]))
        self.stiffness = inertia * w * w
        self.state = np.zeros(2)

    def reset(self) -> None:
        self.state[:] = 0.0

    @property
    def angle(self) -> float:
        """φ (rad)."""
        return float(self.state[0])

    @property
    def rate(self) -> float:
        """φ̇ (rad/s)."""
        return float(self.state[1])

    def step(self, torque_sum: float) -> None:
        """Advance one period under the motors' torques τ1 + τ2 (N m; the base gets −τ1 − τ2)."""
        self.state[0], self.state[1] = base_step(self.params, self.state[0], self.state[1], float(torque_sum))


@njit(cache=True)
def base_step(p, phi, rate, torque_sum):
    """One period of the base mode (`BaseMode.params` p) from φ, φ̇ under τ1 + τ2 held."""
    return (p[0] * phi + p[1] * rate + p[4] * torque_sum,
            p[2] * phi + p[3] * rate + p[5] * torque_sum)
