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

A step is one call of the compiled kernel `plant_step` (numba), which composes the pieces'
kernels (driver, delay, current drives and motors, ripple, arm integration, base mode,
encoders); the state it advances lives in float64/int64 arrays of the `Plant` and its parts.
The kernels are cached on disk (`cache=True`: compiled once per machine, about 15 s, then
loaded in about 0.3 s), keyed on all the kernels' source files (`core.kernel_cache`).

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
from dataclasses import dataclass, field, replace

import numpy as np
from numba import njit

from ..config import DRIVE_MODES, PLANT_LEVELS, Config, check_choice
from ..errors import InputError
from ..model.arm import FiveBarArm
from ..model.arm_scalar import ARM_PARAMS, OK, ScalarArm
from ..model.friction import LinearFriction
from .as_built import (
    BaseMode,
    CommandDelay,
    FrictionRipple,
    base_step,
    delay_step,
    ripple_torque,
    true_arm,
    true_driver,
    true_friction,
    true_motor,
)
from .driver import (
    DRIVE_PARAMS,
    DRIVE_STATE,
    DRIVER_PARAMS,
    IA,
    IB,
    CurrentDrive,
    Driver,
    averaged_period,
    check_timing,
    current_command,
    switching_period,
)
from .encoder import Encoder, quantise, velocity_update
from .joint_friction import FRICTION_PARAMS, JointFriction
from .mechanics import A1, MECH_STATE, MOTOR_WORK, TH1, TH2, W1, ArmIntegrator, advance, raise_kinematics
from .motor import Motor

LEVEL_CODES = {"ideal": 0, "friction": 1, "full": 2}
FULL = 2
# the step's settings (floats)
(PERIOD, LEVEL, VELOCITY_MODE, SWITCHING, N_PWM, SUBSTEPS, T_PWM, DELAYED, BASE_ON, RIPPLE_ON,
 FRICTION_ON, HOST_STEP, NATIVE_STEP, ALPHA, KT1, KT2) = range(16)
SETTINGS = 16
# the counters (int64): refused commands, limiter periods per joint, the delay ring's head,
# the arm's status after the step, the joints' directions
REFUSED, LIMITED1, LIMITED2, HEAD, STATUS, DIR1, DIR2 = range(7)
COUNTERS = 7
# blocks of the parameter array: settings, arm, friction rows, driver rows, drive rows, base,
# ripple rows
P_ARM = SETTINGS
P_FRICTION = P_ARM + ARM_PARAMS
P_DRIVER = P_FRICTION + 2 * FRICTION_PARAMS
P_DRIVE = P_DRIVER + 2 * DRIVER_PARAMS
P_BASE = P_DRIVE + 2 * DRIVE_PARAMS
P_RIPPLE = P_BASE + 6
PARAMS = P_RIPPLE + 4
# blocks of the state array: running sums, mechanics, velocity estimates, drive rows, base,
# the delay's ring (to the end)
S_SUMS = 0
S_MECH = S_SUMS + 8
S_EST = S_MECH + MECH_STATE
S_DRIVE = S_EST + 4
S_BASE = S_DRIVE + 2 * DRIVE_STATE
S_QUEUE = S_BASE + 2
# the running sums (floats): time, electrical energy in, copper loss, ripple work, the
# period's mean motor torques, the command held
TIME, ENERGY_IN, COPPER, RIPPLE_WORK, TORQUE1, TORQUE2, LAST1, LAST2 = range(8)
# the measurement's floats (`plant_measure`)
O_T, O_POS, O_VEL, O_TORQUE, O_THETA, O_THETA_DOT, O_BASE = 0, 1, 3, 5, 7, 9, 11
MEASURED = 12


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
    trial : int, optional
        Repetition index of the motion this plant runs (0: the first): selects the friction
        drift of that repetition (`as_built.friction_drift`).

    Attributes
    ----------
    step_torques : ndarray (n, 2)
        The motor torques (N m) of the last period's n internal steps, as the arm received
        them (the ripple included).
    """

    def __init__(self, model, config: Config | None = None, level: str | None = None,
                 mode: str | None = None, trial: int = 0):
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
        self.n_pwm, self.substeps = 1, 1
        self.drive_params = np.zeros((2, DRIVE_PARAMS))
        self.drive_state = np.zeros((2, DRIVE_STATE))
        if level == "ideal":
            friction, n = None, 1
        elif level == "friction":
            lines = LinearFriction.from_config(cfg.friction) if cfg.friction else LinearFriction.paper()
            friction, n = JointFriction.from_linear(lines), cfg.plant.friction_substeps
        else:
            friction = JointFriction.from_config(true_friction(pc.friction, pc.friction_structure, pc.seed,
                                                                   trial))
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
            for j, d in enumerate(self.drives):
                self.drive_params[j] = d.params
        self.friction = friction
        self.internal_steps = n
        self.mech = ArmIntegrator(self.arm, friction)
        self.step_torques = np.zeros((n, 2))
        st = np.zeros(SETTINGS)
        st[PERIOD], st[LEVEL], st[VELOCITY_MODE] = self.period, LEVEL_CODES[level], mode == "velocity"
        st[SWITCHING] = full and cfg.driver.pwm == "switching"
        st[N_PWM], st[SUBSTEPS], st[T_PWM] = self.n_pwm, self.substeps, self.period / self.n_pwm
        st[DELAYED], st[BASE_ON] = delay > 0, self.base is not None
        st[RIPPLE_ON] = self.ripple is not None and self.ripple.active
        st[FRICTION_ON] = self.mech.friction is not None
        st[HOST_STEP], st[NATIVE_STEP], st[ALPHA] = self.encoder.host_step, self.encoder.native_step, \
            self.driver.alpha
        st[KT1], st[KT2] = self.kt
        base = self.base if self.base is not None else BaseMode(1.0, 1.0, 0.0, self.period)
        ripple = self.ripple.params if self.ripple is not None else np.zeros((2, 2))
        # one parameter array, one state array and one counter array for the kernel (fewer
        # arguments: less call overhead); the parts keep views of their blocks
        self.params = np.concatenate([st, self.mech.fast.params, self.mech.friction_params.ravel(),
                                      self.driver.params.ravel(), self.drive_params.ravel(), base.params,
                                      ripple.ravel()])
        assert self.params.size == PARAMS
        self.state = np.zeros(S_QUEUE + self.delay.queue.size)
        self.measured = np.zeros(MEASURED)
        self.saturated = np.zeros(2, dtype=bool)
        self.counters = np.zeros(COUNTERS, dtype=np.int64)
        self.settings = self.params[:SETTINGS]
        self.sums = self.state[S_SUMS:S_MECH]
        self.mech.state = self.state[S_MECH:S_EST]
        self.mech.directions = self.counters[DIR1:DIR2 + 1]
        self.driver.estimate = self.state[S_EST:S_DRIVE].reshape(2, 2)
        self.drive_state = self.state[S_DRIVE:S_BASE].reshape(2, DRIVE_STATE)
        self.drive_params = self.params[P_DRIVE:P_BASE].reshape(2, DRIVE_PARAMS)
        for j, d in enumerate(self.drives if full else ()):  # the drives' arrays: rows of the plant's
            d.params, d.state = self.drive_params[j], self.drive_state[j]
        base.state = self.state[S_BASE:S_QUEUE]
        self.delay.queue = self.state[S_QUEUE:].reshape(-1, 2)
        self._load_kernels(model.path.joint([0.0])[0])
        self._started = False

    def _load_kernels(self, theta) -> None:
        """Load the step kernel from numba's cache (or compile it, once per install) now, with
        one step from rest at `theta` on scratch copies of the state: a node's first step of a
        run then does not wait for it."""
        self.reset(theta)
        plant_step(0.0, 0.0, self.params, self.state.copy(), self.counters.copy(), self.step_torques.copy(),
                   self.measured.copy(), self.saturated.copy())

    # ------------------------------------------------------------------ public

    def reset(self, theta, theta_dot=(0.0, 0.0)) -> Measurement:
        """Place the arm at θ (rad) moving at θ̇ (rad/s), time 0, currents zero."""
        theta = self._vector(theta, "theta")
        theta_dot = self._vector(theta_dot, "theta_dot")
        self.counters[:] = 0
        self.sums[:] = 0.0
        self.drive_state[:] = 0.0
        self.mech.reset(theta, theta_dot)  # its directions are counters
        self.driver.reset(theta, theta_dot)
        self.delay.reset()
        if self.base is not None:
            self.base.reset()
        self._started = True
        self.saturated[:] = False
        plant_measure(self.settings, self.sums, self.mech.state, self.driver.estimate,
                      self.state[S_BASE:S_QUEUE], self.measured)
        return self._measurement()

    def step(self, command) -> Measurement:
        """Advance one control period holding `command` (rad/s in velocity mode, N m in
        torque mode, one value per joint). A non-finite command is refused: the last valid
        command is held and `refused` counts it. None: no command has come yet, zero (the
        five-bar needs no brakes: it moves in the horizontal plane)."""
        if not self._started:
            raise InputError("plant.step: call reset(theta) first")
        if command is None:
            command = (0.0, 0.0)
        try:
            c0, c1 = command
            c0, c1 = float(c0), float(c1)
        except (TypeError, ValueError):
            raise InputError(f"plant.step: command: expected two numbers, got {command!r}") from None
        status = plant_step(c0, c1, self.params, self.state, self.counters, self.step_torques,
                            self.measured, self.saturated)
        if status != OK:
            raise_kinematics(status, self.mech.state)
        return self._measurement()

    def new_trial(self, trial: int, payload_factor: float = 1.0) -> None:
        """Repetition `trial` of a motion from here on, the state carrying on: the friction drift
        of that trial (`as_built.friction_drift`) and the true payload times `payload_factor`
        (the arm as built changes, the model does not). Only the `full` level has either."""
        if self.level != "full":
            if payload_factor != 1.0:
                raise InputError(f"plant.new_trial: a payload change needs the full level, not {self.level}")
            return
        if not (np.isfinite(payload_factor) and payload_factor > 0):
            raise InputError(f"plant.new_trial: payload_factor: expected a number > 0, got "
                             f"{payload_factor!r}")
        pc = self.config.plant
        friction = JointFriction.from_config(true_friction(pc.friction, pc.friction_structure, pc.seed,
                                                           trial))
        self.friction = self.mech.friction = friction
        self.params[P_FRICTION:P_DRIVER] = friction.params.ravel()
        arm_config = true_arm(self.model.arm.config, pc.model_error)
        self.arm = FiveBarArm(replace(arm_config, payload_mass=arm_config.payload_mass * payload_factor))
        self.mech.fast = ScalarArm(self.arm)
        self.params[P_ARM:P_FRICTION] = self.mech.fast.params

    def measurement(self) -> Measurement:
        """The measurement of the present state (what the last reset or step returned)."""
        if not self._started:
            raise InputError("plant.measurement: call reset(theta) first")
        return self._measurement()

    def energy(self) -> dict:
        """Energy bookkeeping since reset (J): electrical input, copper losses, magnetic
        energy now, motor work and friction work on the joints (full level: all; other
        levels: the mechanical terms)."""
        mag = sum(m.magnetic_energy(*i) for m, i in zip(self.motors, self.currents)) \
            if self.level == "full" else 0.0
        return {"electrical_in": self.energy_in, "copper": self.copper, "magnetic": mag,
                "motor_work": self.mech.motor_work,
                "friction_work": self.mech.friction_work + self.ripple_work}

    @property
    def t(self) -> float:
        """Time since reset (s)."""
        return float(self.sums[TIME])

    @property
    def refused(self) -> int:
        """Non-finite commands refused since reset."""
        return int(self.counters[REFUSED])

    @property
    def limited(self) -> list[int]:
        """Per joint, the periods since reset in which the current limiter acted."""
        return self.counters[LIMITED1:LIMITED2 + 1].tolist()

    @property
    def energy_in(self) -> float:
        return float(self.sums[ENERGY_IN])

    @property
    def copper(self) -> float:
        return float(self.sums[COPPER])

    @property
    def ripple_work(self) -> float:
        """Work of the friction ripple since reset (J)."""
        return float(self.sums[RIPPLE_WORK])

    @property
    def currents(self) -> list[list[float]]:
        """Per motor, the αβ currents (A)."""
        return self.drive_state[:, IA:IB + 1].tolist()

    # ------------------------------------------------------------------ internals

    @staticmethod
    def _vector(v, name) -> tuple[float, float]:
        a = np.asarray(v, float)
        if a.shape != (2,) or not np.all(np.isfinite(a)):
            raise InputError(f"plant.reset: {name}: expected two finite numbers, got {v!r}")
        return float(a[0]), float(a[1])

    def _measurement(self) -> Measurement:
        out, c = self.measured.copy(), self.counters
        return Measurement(float(out[O_T]), out[O_POS:O_POS + 2], out[O_VEL:O_VEL + 2],
                           out[O_TORQUE:O_TORQUE + 2], out[O_THETA:O_THETA + 2],
                           out[O_THETA_DOT:O_THETA_DOT + 2], self.saturated.copy(), int(c[REFUSED]),
                           c[LIMITED1:LIMITED2 + 1].copy(), float(out[O_BASE]))


@njit(cache=True)
def plant_measure(st, sums, x, est, base_state, out):
    """The measurement's floats into `out`: time, the host's encoder positions (the rotors
    against the base frame), the driver's velocity estimates, the period's mean motor
    torques, θ, θ̇ and the base angle (`O_*` indices)."""
    phi = base_state[0] if st[BASE_ON] != 0.0 else 0.0
    out[O_T] = sums[TIME]
    for j in range(2):
        enc = x[TH1 + j] - phi if st[BASE_ON] != 0.0 else x[TH1 + j]
        out[O_POS + j] = quantise(enc, st[HOST_STEP])
        out[O_VEL + j] = est[j, 1]
        out[O_TORQUE + j] = sums[TORQUE1 + j]
        out[O_THETA + j] = x[TH1 + j]
        out[O_THETA_DOT + j] = x[W1 + j]
    out[O_BASE] = phi


@njit(cache=True)
def plant_step(c1, c2, params, state, counters, torques, out, saturated):
    """One control period of the plant holding the command (c1, c2): `period_step` on the
    blocks of the parameter, state and counter arrays (`P_*`, `S_*` and the counter
    indices); torques: the internal steps' torques, out: the measurement's floats,
    saturated: the saturation flags (all three written). Returns the arm's status."""
    fr = params[P_FRICTION:P_DRIVER].reshape((2, FRICTION_PARAMS))
    drv = params[P_DRIVER:P_DRIVE].reshape((2, DRIVER_PARAMS))
    dp = params[P_DRIVE:P_BASE].reshape((2, DRIVE_PARAMS))
    ripple = params[P_RIPPLE:PARAMS].reshape((2, 2))
    est = state[S_EST:S_DRIVE].reshape((2, 2))
    ds = state[S_DRIVE:S_BASE].reshape((2, DRIVE_STATE))
    queue = state[S_QUEUE:].reshape(((state.shape[0] - S_QUEUE) // 2, 2))
    return period_step(c1, c2, params[:SETTINGS], counters, state[S_SUMS:S_MECH], state[S_MECH:S_EST],
                       counters[DIR1:DIR2 + 1], params[P_ARM:P_FRICTION], fr, drv, est, dp, ds, queue,
                       params[P_BASE:P_RIPPLE], state[S_BASE:S_QUEUE], ripple, torques, out, saturated)


@njit(cache=True)
def period_step(c1, c2, st, counters, sums, x, d, arm, fr, drv, est, dp, ds, queue, base_p, base_s,
                ripple, torques, out, saturated):
    """One control period of the plant holding the command (c1, c2); writes the
    measurement's floats into `out` (`plant_measure`) and the saturation flags into
    `saturated`, and returns the arm's status (also left in counters[STATUS]).

    The driver forms the current commands from the velocity estimates (`current_command`),
    the computation delay holds them back (`delay_step`); on the full level each joint's
    current drive and motor turn them into the internal steps' torques over the rotor's
    predicted path (`averaged_period` or `switching_period`), on the others the torque is
    K_t i. The ripple acts against the motion, `advance` integrates the arm, the base mode
    follows the reaction torques (`base_step`), and the encoders sample the rotors against
    the base (`velocity_update`).
    """
    if math.isfinite(c1) and math.isfinite(c2):
        sums[LAST1], sums[LAST2] = c1, c2
    else:
        counters[REFUSED] += 1
    velocity_mode = st[VELOCITY_MODE] != 0.0
    i1, sat1 = current_command(drv[0], velocity_mode, sums[LAST1], est[0, 1])
    i2, sat2 = current_command(drv[1], velocity_mode, sums[LAST2], est[1, 1])
    if st[DELAYED] != 0.0:
        i1, i2, counters[HEAD] = delay_step(queue, counters[HEAD], i1, i2)
    if st[LEVEL] == FULL:
        n_pwm, k = int(st[N_PWM]), int(st[SUBSTEPS])
        e_total = cu_total = 0.0
        for j in range(2):
            w0, a = (x[W1 + j], x[A1 + j]) if d[j] != 0 else (0.0, 0.0)
            i_j = i1 if j == 0 else i2
            if st[SWITCHING] != 0.0:
                total, e_in, cu, limited, clipped = switching_period(dp[j], ds[j], i_j, x[TH1 + j], w0, a,
                                                                     st[T_PWM], n_pwm, k, torques, j)
            else:
                total, e_in, cu, limited, clipped = averaged_period(dp[j], ds[j], i_j, x[TH1 + j], w0, a,
                                                                    st[T_PWM], n_pwm, k, torques, j)
            if limited or clipped:
                if j == 0:
                    sat1 = True
                else:
                    sat2 = True
            if clipped:
                counters[LIMITED1 + j] += 1
            e_total += e_in
            cu_total += cu
            sums[TORQUE1 + j] = total / (n_pwm * k)
        sums[ENERGY_IN] += e_total
        sums[COPPER] += cu_total
    else:
        tau1, tau2 = st[KT1] * i1, st[KT2] * i2
        torques[:, 0] = tau1
        torques[:, 1] = tau2
        sums[TORQUE1], sums[TORQUE2] = tau1, tau2
    friction = st[FRICTION_ON] != 0.0
    if st[RIPPLE_ON] != 0.0:
        # held over the period from its start; its work r Δθ is friction work
        r1 = ripple_torque(d[0], ripple[0, 0], ripple[0, 1], x[TH1])
        r2 = ripple_torque(d[1], ripple[1, 0], ripple[1, 1], x[TH2])
        start1, start2 = x[TH1], x[TH2]
        torques[:, 0] -= r1
        torques[:, 1] -= r2
        counters[STATUS] = advance(x, d, torques, st[PERIOD], arm, fr, friction)
        work = r1 * (x[TH1] - start1) + r2 * (x[TH2] - start2)
        sums[RIPPLE_WORK] += work
        x[MOTOR_WORK] += work
    else:
        counters[STATUS] = advance(x, d, torques, st[PERIOD], arm, fr, friction)
    if st[BASE_ON] != 0.0:
        base_s[0], base_s[1] = base_step(base_p, base_s[0], base_s[1], sums[TORQUE1] + sums[TORQUE2])
    sums[TIME] += st[PERIOD]
    phi = base_s[0] if st[BASE_ON] != 0.0 else 0.0
    for j in range(2):
        enc = x[TH1 + j] - phi if st[BASE_ON] != 0.0 else x[TH1 + j]
        est[j, 0], est[j, 1] = velocity_update(est[j, 0], est[j, 1], enc, st[NATIVE_STEP], st[PERIOD],
                                               st[ALPHA])
    saturated[0], saturated[1] = sat1, sat2
    plant_measure(st, sums, x, est, base_s, out)
    return counters[STATUS]
