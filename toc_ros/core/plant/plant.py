"""The simulated plant: two Dynaserv drivers, two Yokogawa motors, the encoders, the arm.

Levels (`plant.level`):

- ``ideal``: the motor torque is exactly K_t times the driver's current command; rigid
  arm, no friction.
- ``friction``: ideal plus the paper's eq. 19-20 lines (config `friction`, else the
  paper's) as the TRUE joint friction; at zero speed a joint sticks while the torque on it
  lies between the two line offsets (break-away = offsets), so v = 0 never chatters.
- ``full``: motor electrics (eq. 17-18, flux harmonic), PI current loop, PWM inverter with
  bus limit and dead time, direction asymmetry, and the true friction with stiction
  (config `plant.friction`); and the arm as built (`as_built`, each switched in its config
  block): model error, the driver's computation delay, the base frame's structural mode,
  and friction beyond the lines (Stribeck dip, position ripple, trial drift).

All levels share the driver (limits, velocity servo loop) and the encoders. Every step
holds the command for one control period (1 ms).

Examples
--------
>>> from toc_ros.core.model.model import load_model
>>> model = load_model()
>>> plant = Plant(model, level="ideal", mode="torque")
>>> m = plant.reset(model.path.joint([0.0])[0])
>>> m = plant.step([1.0, 0.0])
>>> round(m.t, 6), m.torque.tolist()
(0.001, [1.0, 0.0])
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..config import DRIVE_MODES, PLANT_LEVELS, Config, check_choice
from ..errors import InputError
from ..model.arm import FiveBarArm
from ..model.friction import LinearFriction
from .as_built import BaseMode, CommandDelay, FrictionRipple, true_arm, true_driver, true_friction, true_motor
from .driver import CurrentDrive, Driver, check_timing
from .encoder import Encoder
from .joint_friction import JointFriction
from .mechanics import ArmIntegrator
from .motor import Motor


@dataclass(slots=True)
class Measurement:
    """What the plant reports after a step (arrays of shape (2,), SI units).

    t: time (s); position: encoder position the host reads (quantised, rad; against the base
    frame); velocity: the driver's velocity estimate (rad/s); torque: actual motor torque
    averaged over the period (N m); theta, theta_dot: true state (for metrics only); base:
    rotation of the base frame (rad, 0 without its mode); saturated: a driver or bus limit
    acted on the joint this period; refused: non-finite commands refused so far; limited: per
    joint, the periods so far in which the driver's current limiter held the motor torque at
    the rated peak (`full` level).
    """

    t: float
    position: np.ndarray
    velocity: np.ndarray
    torque: np.ndarray
    theta: np.ndarray
    theta_dot: np.ndarray
    saturated: np.ndarray
    refused: int
    limited: np.ndarray = field(default_factory=lambda: np.zeros(2, int))
    base: float = 0.0


class Plant:
    """The plant of both joints.

    Parameters
    ----------
    model : Model
        Arm (and path) from `load_model`.
    config : Config, optional
        Full configuration (default: `model.config`); its motor, driver, encoder, plant and
        friction sections are used (the arm of the `full` level is `model.arm` with the
        config's `plant.model_error`).
    level : "ideal", "friction" or "full", optional
        Default: `config.plant.level`.
    mode : "velocity" or "torque", optional
        Driver mode; default `config.plant.mode`.
    """

    def __init__(self, model, config: Config | None = None, level: str | None = None,
                 mode: str | None = None):
        cfg = config if config is not None else model.config
        level = cfg.plant.level if level is None else level
        mode = cfg.plant.mode if mode is None else mode
        check_choice("plant.level", level, PLANT_LEVELS)
        check_choice("plant.mode", mode, DRIVE_MODES)
        self.model = model
        self.config = cfg
        self.level = level
        self.mode = mode
        self.period = cfg.driver.loop_period
        self.encoder = Encoder(cfg.encoder)
        pc = cfg.plant
        full = level == "full"
        errors = full and pc.model_error.enabled
        # the driver as built: its velocity-loop gains differ from the settings the preshaper uses
        self.driver = Driver(true_driver(cfg.driver, pc.model_error) if errors else cfg.driver,
                             cfg.motor, self.encoder, mode)
        self.kt = cfg.motor.torque_constant
        self.arm = FiveBarArm(true_arm(model.arm.config, pc.model_error)) if errors else model.arm
        delay = pc.drive_dynamics.computation_delay if full and pc.drive_dynamics.enabled else 0
        self.delay = CommandDelay(delay)
        self.base = BaseMode(pc.base.inertia, pc.base.frequency, pc.base.damping_ratio, self.period) \
            if full and pc.base.enabled else None
        self.ripple = FrictionRipple(pc.friction_structure) if full else None
        if level == "ideal":
            friction, n = None, 1
        elif level == "friction":
            lines = LinearFriction.from_config(cfg.friction) if cfg.friction else LinearFriction.paper()
            friction, n = JointFriction.from_linear(lines), cfg.plant.friction_substeps
        else:
            friction = JointFriction.from_config(true_friction(pc.friction, pc.friction_structure, pc.seed))
            self.n_pwm = check_timing(cfg.driver, self.period)
            self.substeps = cfg.plant.substeps
            n = self.n_pwm * self.substeps
            mc = true_motor(cfg.motor, pc.model_error) if errors else cfg.motor
            self.motors = [Motor(mc.torque_constant[j], mc.resistance[j], mc.inductance[j],
                                 mc.rotor_teeth[j], mc.flux_harmonic[j]) for j in range(2)]
            # the limiter's torque: the rated peak, or less where the current limit is lower
            self.drives = [CurrentDrive(cfg.driver, self.motors[j], cfg.driver.current_gain_asymmetry[j],
                                        self.encoder, self.driver.i_max[j] * self.kt[j])
                           for j in range(2)]
        self.friction = friction
        self.internal_steps = n
        self.mech = ArmIntegrator(self.arm, friction)
        self._started = False

    # ------------------------------------------------------------------ public

    def reset(self, theta, theta_dot=(0.0, 0.0)) -> Measurement:
        """Place the arm at θ (rad) moving at θ̇ (rad/s), time 0, currents zero."""
        theta = self._vector(theta, "theta")
        theta_dot = self._vector(theta_dot, "theta_dot")
        self.mech.reset(theta, theta_dot)
        self.driver.reset(theta, theta_dot)
        self.delay.reset()
        if self.base is not None:
            self.base.reset()
        self.ripple_work = 0.0
        self.t = 0.0
        self.refused = 0
        self.limited = [0, 0]
        self._last = [0.0, 0.0]
        self._torque = [0.0, 0.0]
        self.energy_in = 0.0
        self.copper = 0.0
        if self.level == "full":
            self.currents = [[0.0, 0.0], [0.0, 0.0]]
            for d in self.drives:
                d.reset()
        self._started = True
        return self._measure([False, False])

    def step(self, command) -> Measurement:
        """Advance one control period holding `command` (rad/s in velocity mode, N m in
        torque mode, one value per joint). A non-finite command is refused: the last valid
        command is held and `refused` counts it."""
        if not self._started:
            raise InputError("plant.step: call reset(theta) first")
        try:
            c0, c1 = command
            c0, c1 = float(c0), float(c1)
        except (TypeError, ValueError):
            raise InputError(f"plant.step: command: expected two numbers, got {command!r}") from None
        if math.isfinite(c0) and math.isfinite(c1):
            self._last = [c0, c1]
        else:
            self.refused += 1
        i_cmd, sat = self.driver.current_command(self._last)
        i_cmd = self.delay(i_cmd)
        if self.level == "full":
            torques = self._electrical(i_cmd, sat)
        else:
            tau = (self.kt[0] * i_cmd[0], self.kt[1] * i_cmd[1])
            torques = [tau] * self.internal_steps
            self._torque = list(tau)
        mech = self.mech
        if self.ripple is not None and self.ripple.active:
            # held over the period from its start; its work r Δθ is friction work
            r0, r1 = self.ripple.torque(mech.theta, mech.direction)
            start = tuple(mech.theta)
            torques = [(a - r0, b - r1) for a, b in torques]
            mech.advance(torques, self.period)
            work = r0 * (mech.theta[0] - start[0]) + r1 * (mech.theta[1] - start[1])
            self.ripple_work += work
            mech.motor_work += work
        else:
            mech.advance(torques, self.period)
        if self.base is not None:
            self.base.step(self._torque[0] + self._torque[1])
        self.t += self.period
        self.driver.sample(self._measured_angles())
        return self._measure(sat)

    def energy(self) -> dict:
        """Energy bookkeeping since reset (J): electrical input, copper losses, magnetic
        energy now, motor work and friction work on the joints (full level: all; other
        levels: the mechanical terms)."""
        mag = sum(m.magnetic_energy(*i) for m, i in zip(self.motors, self.currents)) \
            if self.level == "full" else 0.0
        return {"electrical_in": self.energy_in, "copper": self.copper, "magnetic": mag,
                "motor_work": self.mech.motor_work,
                "friction_work": self.mech.friction_work + self.ripple_work}

    # ------------------------------------------------------------------ internals

    @staticmethod
    def _vector(v, name) -> tuple[float, float]:
        a = np.asarray(v, float)
        if a.shape != (2,) or not np.all(np.isfinite(a)):
            raise InputError(f"plant.reset: {name}: expected two finite numbers, got {v!r}")
        return float(a[0]), float(a[1])

    def _measured_angles(self) -> list[float]:
        """The rotors' angles against the base frame, which the encoders measure (rad)."""
        th = self.mech.theta
        if self.base is None:
            return th
        phi = self.base.angle
        return [th[0] - phi, th[1] - phi]

    def _measure(self, sat) -> Measurement:
        th, w = self.mech.theta, self.mech.theta_dot
        enc = self._measured_angles()
        pos = self.encoder.host_position
        v = self.driver.velocity
        a = np.array((pos(enc[0]), pos(enc[1]), v[0], v[1], self._torque[0], self._torque[1],
                      th[0], th[1], w[0], w[1]))
        return Measurement(self.t, a[0:2], a[2:4], a[4:6], a[6:8], a[8:10], np.array(sat), self.refused,
                           np.array(self.limited), self.base.angle if self.base is not None else 0.0)

    def _electrical(self, i_cmd, sat) -> list:
        """Currents and torques of both motors over one control period (full level).

        The rotor path over the period is the mechanics' prediction θ0 + ω0 t + a t²/2
        (the mechanical time scale is far longer than a PWM period); the torques it returns,
        one (τ1, τ2) per internal step of the mechanics, are held over those steps.
        """
        mech = self.mech
        n_pwm, k = self.n_pwm, self.substeps
        t_pwm = self.period / n_pwm
        per_joint = []
        e_total = cu_total = 0.0
        for j in range(2):
            drive = self.drives[j]
            w0, a = (mech.theta_dot[j], mech.accel[j]) if mech.direction[j] else (0.0, 0.0)
            ia, ib = self.currents[j]
            if drive.switching:
                tq, total, e_in, cu, limited, clipped, ia, ib = self._switching(
                    drive, i_cmd[j], mech.theta[j], w0, a, ia, ib)
            else:
                tq, total, e_in, cu, limited, clipped, ia, ib = drive.averaged_period(
                    i_cmd[j], mech.theta[j], w0, a, ia, ib, t_pwm, n_pwm, k)
            if limited or clipped:
                sat[j] = True
            if clipped:
                self.limited[j] += 1
            e_total += e_in
            cu_total += cu
            per_joint.append(tq)
            self.currents[j] = [ia, ib]
            self._torque[j] = total / (n_pwm * k)
        self.energy_in += e_total
        self.copper += cu_total
        return list(zip(*per_joint))

    def _switching(self, drive, i_j, th0, w0, a, ia, ib):
        """`CurrentDrive.averaged_period` with the inverter switch by switch: each PWM
        period's mean torque, through the current limiter, is held over its k internal steps
        (same returns)."""
        n_pwm, k = self.n_pwm, self.substeps
        t_pwm = self.period / n_pwm
        native = self.encoder.native_step
        step = drive.motor.step
        torques = []
        total = e_total = cu_total = 0.0
        limited_any = clipped_any = False
        for p in range(n_pwm):
            t0 = p * t_pwm
            th_s = th0 + t0 * (w0 + 0.5 * a * t0)
            ra, rb = drive.reference(i_j, math.floor(th_s / native + 0.5) * native)
            va, vb, legs, limited = drive.voltages(ra, rb, ia, ib)
            limited_any = limited_any or limited
            tm = t0 + 0.5 * t_pwm
            th_m, w_m = th0 + tm * (w0 + 0.5 * a * tm), w0 + a * tm
            tq = e_p = cu_p = 0.0
            ia0, ib0 = ia, ib
            for dt, ua, ub in drive.switching_intervals(legs):
                ia, ib, t_i, e_in, cu = step(ia, ib, ua, ub, th_m, w_m, dt)
                tq += t_i * dt
                e_p += e_in
                cu_p += cu
            ia, ib, tq, e_p, cu_p, clipped = drive.limit(ia0, ib0, w_m, t_pwm, ia, ib, tq / t_pwm, e_p, cu_p)
            if clipped:
                clipped_any = True
                drive.hold_integration()
            e_total += e_p
            cu_total += cu_p
            torques.extend([tq] * k)
            total += tq * k
        return torques, total, e_total, cu_total, limited_any, clipped_any, ia, ib
