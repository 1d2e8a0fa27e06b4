"""The five-bar's direct drive on each joint of a serial arm: driver, current drive, motor, encoder.

Each joint has the five-bar's Dynaserv drive (`driver`, `motor`, `encoder`) with its own
parameters (`SerialDirectDriveConfig`), commanded in torque: once per control period the driver
limits the torque command to the rated peak and forms the current command i = T / K_t (clamped
to the current limit, zero while the joint is over its rated speed in the direction of i:
`driver.current_command`).

- ``ideal`` and ``friction`` levels: the motor torque is K_t i over the whole period.
- ``full`` level: the PI current loop, the averaged PWM inverter with its bus limit and dead
  time, the motor's electrics with its flux harmonic and the amplifier's direction asymmetry,
  and the current limiter (`driver.averaged_period`), over `motor_steps` steps per PWM period
  along the rotor's path predicted from the period's start (θ + ω t + a t² / 2, a the last
  period's mean acceleration), as the five-bar's full level does.

The rigid body integrates (`SerialPlant`) with each of its internal steps' torque the mean of
the drive's steps inside it. The encoder on each joint (a direct drive has no gear) has
`counts_per_rev` native counts, from which the driver estimates the velocity (the count
difference over the period), and the host reads the position divided by `divider`.

The joint friction (viscous and Coulomb at the joint, `SerialPlant`'s smooth model) acts at the
``friction`` and ``full`` levels. At ``full`` the drives as built (`as_built`): the motors' true
torque constants (the driver commands with the nominal), the driver's computation delay (the
current command acts `computation_delay` periods after its encoder sample) and the friction
ripple a sin(n θ) against the motion (`ripple_torque`, applied by the plant). The five-bar's
base mode, stiction and trial drift are not part of it.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..config import DriverConfig, EncoderConfig, MotorConfig
from ..errors import ConfigError
from .driver import (
    DRIVE_PARAMS,
    DRIVE_STATE,
    IA,
    IB,
    KT,
    CurrentDrive,
    Driver,
    averaged_period,
    check_timing,
    current_command,
)
from .encoder import Encoder, quantise, velocity_update
from .motor import Motor


class DirectDrives:
    """The direct drives of a serial arm's n joints (module docstring).

    Parameters
    ----------
    config : SerialDirectDriveConfig
        One value per joint where a list.
    period : float
        Control period, s (the driver's loop period).
    steps : int
        The rigid body's internal steps per period: the drive's torques come as one row per step.
    level : "ideal", "friction" or "full"
    as_built : SerialAsBuiltConfig or None
        At the full level, if enabled: the motors' true torque constants, the driver's
        computation delay and the friction ripple (`as_built`, None otherwise).
    """

    def __init__(self, config, period: float, steps: int, level: str, as_built=None):
        c = config
        n = len(c.torque_constant)
        motor = MotorConfig(torque_constant=c.torque_constant, resistance=c.resistance,
                            inductance=c.inductance, rotor_teeth=c.rotor_teeth, flux_harmonic=c.flux_harmonic,
                            peak_torque=c.peak_torque, peak_speed=c.peak_speed)
        # torque mode: the velocity loop's gains are not used
        driver = DriverConfig(velocity_loop_gain=(1.0,) * n, velocity_feedback_gain=(0.0,) * n,
                              loop_period=period, current_limit=c.current_limit, bus_voltage=c.bus_voltage,
                              pwm_frequency=c.pwm_frequency, current_loop_bandwidth=c.current_loop_bandwidth,
                              dead_time=c.dead_time, current_gain_asymmetry=c.current_gain_asymmetry)
        self.n, self.steps = n, steps
        self.full = level == "full"
        self.as_built = built = as_built if self.full and as_built is not None and as_built.enabled else None

        def as_built_list(key):  # one value per joint, zeros where the arm is as nominal
            values = getattr(built, key) if built is not None else None
            return np.zeros(n) if values is None else np.array(values, float)

        # the driver commands with the nominal K_t, the motors have the true one
        true_kt = np.array(c.torque_constant) * (1.0 + as_built_list("torque_constant"))
        self.queue = np.zeros((built.computation_delay if built else 0, n))  # the delayed commands' ring
        self.head = np.zeros(1, np.int64)
        self.ripple = np.stack([as_built_list("ripple"), as_built_list("ripple_cycles")], axis=1)  # (n, 2)
        self.rippled = bool(self.ripple[:, 0].any())  # (else the plant skips `ripple_torque`)
        self.encoder = Encoder(EncoderConfig(counts_per_rev=c.counts_per_rev, divider=c.divider))
        self.driver = Driver(driver, motor, self.encoder, "torque")
        self.torque_limit = np.array(c.torque_limits())  # the current limiter's torque
        self.n_pwm, self.motor_steps = 1, 1
        self.params = np.zeros((n, DRIVE_PARAMS))
        self.state = np.zeros((n, DRIVE_STATE))
        self.motors = []
        if self.full:
            self.n_pwm = check_timing(driver, period, "plant.direct_drive.pwm_frequency")
            self.motor_steps = c.motor_steps
            self.motors = [Motor(true_kt[j], c.resistance[j], c.inductance[j], c.rotor_teeth[j],
                                 c.flux_harmonic[j]) for j in range(n)]
            for j, m in enumerate(self.motors):
                self.params[j] = CurrentDrive(driver, m, c.current_gain_asymmetry[j], self.encoder,
                                              self.torque_limit[j]).params
        rows = self.n_pwm * self.motor_steps if self.full else steps
        if rows % steps:
            raise ConfigError(f"plant.direct_drive.pwm_frequency: the full level's {rows} drive steps per "
                              f"control period (PWM periods x motor_steps) must be a whole number per "
                              f"internal step of the rigid body ({steps} per period)")
        self.rows = np.zeros((rows, n))
        self.t_pwm = period / self.n_pwm
        self.alpha = self.driver.alpha
        self.energy_in = self.copper = 0.0

    def reset(self, theta, theta_dot):
        """Velocity estimators started at θ moving at θ̇, currents and integrators zero; returns
        the host's encoder positions (n,) rad and the velocity estimates (n,) rad/s."""
        self.driver.reset(theta, theta_dot)
        self.state[:] = 0.0
        self.queue[:] = 0.0  # before the first command the delay holds zero current
        self.head[0] = 0
        self.energy_in = self.copper = 0.0
        position = np.array([quantise(float(t), self.encoder.host_step) for t in theta])
        return position, self.driver.estimate[:, 1].copy()

    def period(self, command, theta, theta_dot, acceleration):
        """For the torque command (n,) N m held over the period from the state θ, θ̇ and the last
        acceleration: the torques of the rigid body's internal steps ((steps, n) N m, each the mean
        of the drive's steps inside it), their mean over the period (n,), the joints a driver or bus
        limit acted on, and the joints whose current limiter clipped (fresh arrays)."""
        steps, mean = np.empty((self.steps, self.n)), np.empty(self.n)
        saturated, clipped = np.empty(self.n, np.bool_), np.empty(self.n, np.bool_)
        e_in, cu = drive_period(command, self.driver.params, self.driver.estimate, self.full, self.params,
                                self.state, self.queue, self.head, theta, theta_dot, acceleration, self.t_pwm,
                                self.n_pwm, self.motor_steps, self.rows, steps, mean, saturated, clipped)
        self.energy_in += e_in
        self.copper += cu
        return steps, mean, saturated, clipped

    def read(self, theta):
        """The host's encoder positions (n,) rad and the driver's velocity estimates (n,) rad/s at
        the end of a period with the joints at θ."""
        return encoder_period(theta, self.driver.estimate, self.encoder.native_step, self.encoder.host_step,
                              self.driver.period, self.alpha)

    def ripple_torque(self, theta, theta_dot) -> np.ndarray:
        """The friction ripple (n,) N m on each joint at θ moving at θ̇: sign(θ̇) a sin(n θ) (zero
        without `as_built.ripple`)."""
        a, cycles = self.ripple[:, 0], self.ripple[:, 1]
        return np.sign(theta_dot) * a * np.sin(cycles * theta)

    def magnetic_energy(self) -> float:
        """Energy in the windings now (J), full level (0 otherwise)."""
        return sum(m.magnetic_energy(self.state[j, IA], self.state[j, IB]) for j, m in enumerate(self.motors))


@njit(cache=True)
def drive_period(command, drv, est, full, dp, ds, queue, head, theta, theta_dot, acc, t_pwm, n_pwm, k, rows,
                 steps, mean, saturated, clipped):
    """One control period of each joint's driver in torque mode (`current_command` from the driver
    row drv[j] and its velocity estimate est[j]; the computation delay's ring `queue` (d, n), its
    oldest row at head[0], holds the current commands back d periods) and, at the full level, of
    its current drive and motor (`averaged_period` with the drive row dp[j] and state ds[j], along
    θ + θ̇ t + acc t²/2); else the torque K_t i. The drive's steps' torques go to rows[:, j], their
    means over each of the rigid body's steps to steps[:, j] and over the period to mean[j], the
    flags to saturated[j] and clipped[j]; returns the electrical energy in and the copper loss (J).
    """
    e_in = cu = 0.0
    per_step = rows.shape[0] // steps.shape[0]
    delayed = queue.shape[0] > 0
    for j in range(command.size):
        i, sat = current_command(drv[j], False, command[j], est[j, 1])
        if delayed:
            i, queue[head[0], j] = queue[head[0], j], i
        clip = False
        if full:
            _, de, dcu, bus, clip = averaged_period(dp[j], ds[j], i, theta[j], theta_dot[j], acc[j], t_pwm,
                                                    n_pwm, k, rows, j)
            sat = sat or bus or clip
            e_in += de
            cu += dcu
        else:
            rows[:, j] = drv[j, KT] * i
        saturated[j] = sat
        clipped[j] = clip
        for s in range(steps.shape[0]):
            steps[s, j] = rows[s * per_step:(s + 1) * per_step, j].mean()
        mean[j] = rows[:, j].mean()
    if delayed:
        head[0] = (head[0] + 1) % queue.shape[0]
    return e_in, cu


@njit(cache=True)
def encoder_period(theta, est, native_step, host_step, period, alpha):
    """Each joint's encoder sampled at θ: the driver's velocity estimate est[j] updated
    (`velocity_update`), and the host's quantised positions and the estimates returned."""
    position = np.empty(theta.size)
    velocity = np.empty(theta.size)
    for j in range(theta.size):
        est[j, 0], est[j, 1] = velocity_update(est[j, 0], est[j, 1], theta[j], native_step, period, alpha)
        position[j] = quantise(theta[j], host_step)
        velocity[j] = est[j, 1]
    return position, velocity
