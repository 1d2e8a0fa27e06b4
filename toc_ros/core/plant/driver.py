"""The Dynaserv driver: command limits, velocity servo loop, current loop and PWM inverter.

Per joint, once per loop period (1 kHz, paper §4):

    velocity mode:  i = K_va (E_dc − K_fv θ̇_est)     E_dc clamped to the rated speed
    torque mode:    i = T / K_t                       T clamped to the rated torque

then i is clamped to the current limit (and to the peak torque / K_t), and set to zero while
the joint is over its rated speed in the direction of i (the driver's over-speed
protection). Every clamp is reported as saturation. θ̇_est is the native encoder count
difference over the loop period.

At the `full` plant level `CurrentDrive` turns i into phase voltages: commutation from the
encoder angle, a PI current loop in the stationary (αβ) frame sampled at the PWM frequency,
and a three-phase inverter with a bus-voltage limit (min-max common mode, i.e. space-vector
range) and dead time. Its current limiter clips the winding currents of any step whose torque
would exceed the rated peak (current-loop transients, amplifier gain, flux ripple), so that
the motor never delivers more than the rating. The inverter is simulated either averaged
over each PWM period (the default) or switch by switch; `docs/plant.md` shows the two agree
at the 1 ms scale.

The arithmetic is in compiled kernels (numba), one per piece: `current_command` (limits and
velocity loop), `current_reference` (commutation), `pwm_voltages` with `inverter_leg` (PI,
bus limit, dead time), `current_limit`, `switching_intervals`, and the control-period
compositions `averaged_period` and `switching_period` with `motor_step`; `Driver` and
`CurrentDrive` hold their parameters and state in float64 arrays and call them.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..config import DriverConfig, MotorConfig
from ..errors import ConfigError
from .encoder import Encoder, quantise, velocity_update
from .motor import Motor, magnetic_energy, motor_coefficients, motor_step

_SQ3 = math.sqrt(3.0)


# a driver's parameter row per joint (`Driver.params`)
KVA, KFV, KT, T_MAX, W_MAX, I_MAX = range(6)
DRIVER_PARAMS = 6
# a current drive's parameter row (`CurrentDrive.params`)
(D_K, D_R, D_L, D_N, D_K5, D_ASYM, D_KP, D_KIT, D_VDC, D_VDEAD, D_LIMIT, D_NATIVE, D_TPWM) = range(13)
DRIVE_PARAMS = 13
# a current drive's state row: PI integrators, what the last PWM period added to them, currents
ZA, ZB, DZA, DZB, IA, IB = range(6)
DRIVE_STATE = 6


class Driver:
    """Command limits and the velocity servo loop of each joint's driver (both on the five-bar).

    Parameters
    ----------
    driver, motor : DriverConfig, MotorConfig
    encoder : Encoder
    mode : "velocity" or "torque"

    Attributes
    ----------
    params : ndarray (n, 6)
        Per joint K_va, K_fv, K_t, peak torque, peak speed, current limit.
    estimate : ndarray (n, 2)
        Per joint the velocity estimator's last native count and its estimate (rad/s).
    """

    def __init__(self, driver: DriverConfig, motor: MotorConfig, encoder: Encoder, mode: str):
        self.config = driver
        self.mode = mode
        self.encoder = encoder
        self.period = driver.loop_period
        self.kva = driver.velocity_loop_gain
        self.kfv = driver.velocity_feedback_gain
        self.kt = motor.torque_constant
        self.t_max = motor.peak_torque
        # the current that gives the peak torque bounds the command as the limit does
        self.i_max = [min(i, t / k) for i, t, k in zip(driver.current_limit, self.t_max, self.kt)]
        self.w_max = motor.peak_speed
        tau = driver.velocity_filter
        self.alpha = 1.0 if tau <= 0.0 else 1.0 - math.exp(-driver.loop_period / tau)
        self.params = np.array([(self.kva[j], self.kfv[j], self.kt[j], self.t_max[j], self.w_max[j],
                                 self.i_max[j]) for j in range(len(self.kt))], dtype=float)
        self.estimate = np.zeros((len(self.kt), 2))

    def reset(self, theta, theta_dot) -> list[float]:
        """Start the velocity estimators at θ moving at θ̇ (the previous count extrapolated
        back); returns the estimates (rad/s)."""
        enc, T = self.encoder, self.period
        for j in range(len(self.estimate)):
            count = enc.native_count(theta[j])
            prev = enc.native_count(theta[j] - theta_dot[j] * T)
            self.estimate[j] = (count, (count - prev) * enc.native_step / T)
        return self.velocity

    def sample(self, theta) -> list[float]:
        """New encoder sample at the loop instant; returns the velocity estimates (rad/s)."""
        for j in range(len(self.estimate)):
            count, value = self.estimate[j]
            self.estimate[j] = velocity_update(count, value, float(theta[j]), self.encoder.native_step,
                                               self.period, self.alpha)
        return self.velocity

    @property
    def velocity(self) -> list[float]:
        return self.estimate[:, 1].tolist()

    def current_command(self, command) -> tuple[list[float], list[bool]]:
        """Current command (A) per joint for this loop period, and the saturation flags.

        `command` is E_dc (rad/s) in velocity mode, the torque command (N m) in torque mode.
        """
        out = [current_command(self.params[j], self.mode == "velocity", float(command[j]),
                               float(self.estimate[j, 1])) for j in range(len(self.estimate))]
        return [i for i, _ in out], [bool(s) for _, s in out]


@njit(cache=True)
def current_command(p, velocity_mode, c, w):
    """One joint's current command (A) and whether a limit acted, for driver parameter row p
    (`Driver.params`), command c (E_dc rad/s in velocity mode, N m in torque mode) and
    velocity estimate w (rad/s)."""
    sat = False
    if velocity_mode:
        lim = p[W_MAX]
        if abs(c) > lim:
            c, sat = math.copysign(lim, c), True
        i = p[KVA] * (c - p[KFV] * w)
    else:
        lim = p[T_MAX]
        if abs(c) > lim:
            c, sat = math.copysign(lim, c), True
        i = c / p[KT]
    if abs(w) > p[W_MAX] and i * w > 0.0:
        i, sat = 0.0, True
    if abs(i) > p[I_MAX]:
        i, sat = math.copysign(p[I_MAX], i), True
    return i, sat


class CurrentDrive:
    """Current loop and PWM inverter of one joint's driver, feeding one `Motor`.

    The commanded current i becomes the αβ phase-current reference
    i* = −(2/3) g(i) (sin x̂, −cos x̂) with x̂ = N θ_enc, so that a sinusoidal motor gives
    T = K_t i (eq. 18); g(i) = (1 ± a) i is the amplifier's direction asymmetry. A PI
    controller (zero on the winding pole, gain 2π f_c L) sampled at the start of each PWM
    period sets the voltage held over the period.

    The current limiter (`limit`) acts on the winding currents: a step whose mean torque
    would exceed `torque_limit` (N m, the rated peak torque) has its currents scaled so that
    it delivers exactly the limit, and the PI controller does not integrate over a PWM
    period in which the limiter acted (`hold_integration`), so that it does not wind up
    against the limit.

    `params` (13 floats, indices D_*) and `state` (6 floats: PI integrators, their last
    increments, the currents) are what the kernels read; the plant passes views of its own
    arrays as `state`.
    """

    def __init__(self, driver: DriverConfig, motor: Motor, asymmetry: float, encoder: Encoder,
                 torque_limit: float):
        if not torque_limit > 0.0:
            raise ConfigError(f"motor.peak_torque: expected a positive torque limit, got {torque_limit!r}")
        self.motor = motor
        self.torque_limit = float(torque_limit)
        self.encoder = encoder
        self.asym = asymmetry
        self.vdc = driver.bus_voltage
        self.t_pwm = 1.0 / driver.pwm_frequency
        self.kp = 2.0 * math.pi * driver.current_loop_bandwidth * motor.L
        self.ki = self.kp * motor.R / motor.L
        self.v_dead = driver.dead_time / self.t_pwm * self.vdc  # mean voltage lost per leg
        self.switching = driver.pwm == "switching"
        self.params = np.array((motor.K, motor.R, motor.L, float(motor.N), motor.k5, asymmetry, self.kp,
                                self.ki * self.t_pwm, self.vdc, self.v_dead, self.torque_limit,
                                encoder.native_step, self.t_pwm))
        self.state = np.zeros(DRIVE_STATE)

    @property
    def za(self) -> float:
        return float(self.state[ZA])

    @property
    def zb(self) -> float:
        return float(self.state[ZB])

    def reset(self) -> None:
        """PI integrators, their last increments and the currents to zero."""
        self.state[:] = 0.0

    def reference(self, i_cmd: float, theta_enc: float) -> tuple[float, float]:
        """αβ phase-current reference (A) for current command `i_cmd` at encoder angle."""
        return current_reference(i_cmd, self.asym, float(self.motor.N), theta_enc)

    def voltages(self, ra: float, rb: float, ia: float, ib: float):
        """One PWM period: PI voltage command, bus limit, dead time.

        Returns the mean αβ phase voltages over the period (V), the three mean leg voltages
        (V, centred on V_dc/2, dead time included) and whether the bus limited.
        """
        p, z = self.params, self.state
        va, vb, da, db, dc, limited, dza, dzb = pwm_voltages(
            ra, rb, ia, ib, z[ZA], z[ZB], p[D_KP], p[D_KIT], p[D_VDC], p[D_VDEAD])
        z[ZA] += dza
        z[ZB] += dzb
        z[DZA], z[DZB] = dza, dzb
        return va, vb, (da, db, dc), limited

    def limit(self, ia0: float, ib0: float, omega: float, h: float, ia: float, ib: float,
              torque: float, energy_in: float, copper: float):
        """The current limiter on one `Motor.step` of h s at speed ω (rad/s) from currents
        (ia0, ib0) (A), given its result (end currents A, mean torque N m, energy in and
        copper loss J); see `current_limit`. Returns the five values and whether it acted."""
        out = current_limit(self.torque_limit, self.motor.L, ia0, ib0, omega, h, ia, ib, torque,
                            energy_in, copper)
        return out[:5] + (bool(out[5]),)

    def hold_integration(self) -> None:
        """Take back what the last `voltages` call integrated: no integration over a PWM
        period in which the current limiter acted."""
        z = self.state
        z[ZA] -= z[DZA]
        z[ZB] -= z[DZB]
        z[DZA] = z[DZB] = 0.0

    def averaged_period(self, i_cmd: float, th0: float, w0: float, acc: float, ia: float, ib: float,
                        t_pwm: float, n_pwm: int, k: int):
        """One control period of the averaged inverter and the motor (`averaged_period`
        kernel) from currents (ia, ib). Returns (torques of the n_pwm k steps (N m), their
        sum, electrical energy in (J), copper loss (J), whether the bus limited, whether the
        current limiter acted, i_α, i_β (A))."""
        z = self.state
        z[IA], z[IB] = ia, ib
        torques = np.empty((n_pwm * k, 2))
        total, e_in, cu, limited, clipped = averaged_period(
            self.params, z, float(i_cmd), float(th0), float(w0), float(acc), float(t_pwm), n_pwm, k,
            torques, 0)
        return (torques[:, 0].tolist(), total, e_in, cu, bool(limited), bool(clipped),
                float(z[IA]), float(z[IB]))

    def switching_intervals(self, legs) -> list[tuple[float, float, float]]:
        """Centre-aligned PWM of one period for mean leg voltages `legs` (V, ±V_dc/2):
        the sub-intervals (duration s, v_α V, v_β V) with each leg at +V_dc/2 or −V_dc/2."""
        out = np.empty((7, 3))
        n = switching_intervals(float(legs[0]), float(legs[1]), float(legs[2]), self.vdc, self.t_pwm, out)
        return [tuple(row) for row in out[:n].tolist()]


@njit(cache=True)
def current_reference(i_cmd, asym, N, theta_enc):
    """αβ phase-current reference (A) for current command `i_cmd` at encoder angle θ_enc:
    −(2/3) g(i) (sin N θ_enc, −cos N θ_enc), g(i) = (1 ± a) i."""
    g = i_cmd * (1.0 + asym if i_cmd >= 0.0 else 1.0 - asym)
    x = N * theta_enc
    k = -2.0 / 3.0 * g
    return k * math.sin(x), -k * math.cos(x)


@njit(cache=True)
def inverter_leg(u, i, dv, half):
    """Mean voltage (V) of one inverter leg commanded to u (V, centred on V_dc/2 = `half`)
    with phase current i: a switching leg loses dv = t_d/T_pwm V_dc against its current; a
    leg held at a rail does not switch and loses nothing."""
    if -half < u < half:
        if i > 0.0:
            u -= dv
        elif i < 0.0:
            u += dv
        return half if u > half else (-half if u < -half else u)
    return half if u > 0.0 else -half


@njit(cache=True)
def pwm_voltages(ra, rb, ia, ib, za, zb, kp, kit, vdc, dv):
    """One PWM period of the PI current loop and the inverter: from the αβ reference (ra, rb)
    and currents (ia, ib) (A), PI integrators (za, zb) (V), gains kp and ki T_pwm, bus
    V_dc and dead-time loss dv, the PI voltage command with the min-max common mode
    (space-vector range), scaled back onto the hexagon beyond the bus (then not
    integrating: anti-windup), and the dead time per leg. Returns the mean αβ phase voltages
    (V), the three mean leg voltages (V, centred on V_dc/2), whether the bus limited and the
    integrators' increments."""
    ea, eb = ra - ia, rb - ib
    va = kp * ea + za + kit * ea
    vb = kp * eb + zb + kit * eb
    ua, ub, uc = va, -0.5 * va + 0.5 * _SQ3 * vb, -0.5 * va - 0.5 * _SQ3 * vb
    hi, lo = max(ua, ub, uc), min(ua, ub, uc)
    span = hi - lo
    limited = span > vdc
    if limited:  # scale the voltage vector back onto the hexagon, keep its direction
        k = vdc / span
        ua, ub, uc, hi, lo = ua * k, ub * k, uc * k, hi * k, lo * k
        dza = dzb = 0.0
    else:  # conditional integration (anti-windup): integrate only when not limited
        dza, dzb = kit * ea, kit * eb
    cm = -0.5 * (hi + lo)
    half = 0.5 * vdc
    i_b = -0.5 * ia + 0.5 * _SQ3 * ib
    da = inverter_leg(ua + cm, ia, dv, half)
    db = inverter_leg(ub + cm, i_b, dv, half)
    dc = inverter_leg(uc + cm, -ia - i_b, dv, half)
    return (2.0 / 3.0) * (da - 0.5 * db - 0.5 * dc), (db - dc) / _SQ3, da, db, dc, limited, dza, dzb


@njit(cache=True)
def current_limit(lim, L, ia0, ib0, omega, h, ia, ib, torque, energy_in, copper):
    """The current limiter on one motor step of h s at speed ω (rad/s) from currents
    (ia0, ib0) (A), given its result (end currents A, mean torque N m, energy in and copper
    loss J). Beyond ±lim the step's current path is scaled by s = lim / |torque|, so that it
    delivers the limit: with W = T ω h the work of the unscaled step, the inverter gives
    s² (E_in − W) + s W, the windings lose s² times the copper loss plus the magnetic energy
    (1 − s²) E_mag(i0) the limiter takes out of the start currents, and the energy balance
    stays exact. Returns the five values and whether it acted."""
    if torque > lim or torque < -lim:
        s = lim / abs(torque)
        ss = s * s
        w = torque * omega * h
        e = ss * (energy_in - w) + s * w
        c = ss * copper + magnetic_energy(L, ia0, ib0) * (1.0 - ss)
        return ia * s, ib * s, (lim if torque > 0.0 else -lim), e, c, True
    return ia, ib, torque, energy_in, copper, False


@njit(cache=True)
def switching_intervals(la, lb, lc, vdc, t, out):
    """Centre-aligned PWM of one period t for mean leg voltages (la, lb, lc) (V, ±V_dc/2):
    the sub-intervals (duration s, v_α V, v_β V) with each leg at +V_dc/2 or −V_dc/2, into
    the rows of `out` (7 at most); returns their number."""
    half = 0.5 * vdc
    on_a = min(max(0.5 + la / vdc, 0.0), 1.0) * t  # high time per leg
    on_b = min(max(0.5 + lb / vdc, 0.0), 1.0) * t
    on_c = min(max(0.5 + lc / vdc, 0.0), 1.0) * t
    edges = np.sort(np.array((0.5 * (t - on_a), 0.5 * (t - on_b), 0.5 * (t - on_c), 0.5 * (t + on_a),
                              0.5 * (t + on_b), 0.5 * (t + on_c), 0.0, t)))
    n = 0
    for i in range(7):
        t0, t1 = edges[i], edges[i + 1]
        if t1 - t0 <= 0.0:
            continue
        mid = 0.5 * (t0 + t1)
        ua = half if abs(mid - 0.5 * t) < 0.5 * on_a else -half
        ub = half if abs(mid - 0.5 * t) < 0.5 * on_b else -half
        uc = half if abs(mid - 0.5 * t) < 0.5 * on_c else -half
        out[n, 0] = t1 - t0
        out[n, 1] = (2.0 / 3.0) * (ua - 0.5 * ub - 0.5 * uc)
        out[n, 2] = (ub - uc) / _SQ3
        n += 1
    return n


@njit(cache=True)
def averaged_period(p, z, i_cmd, th0, w0, acc, t_pwm, n_pwm, k, torques, col):
    """One control period of the averaged inverter and the motor of one joint: n_pwm PWM
    periods of t_pwm s, each `current_reference` at the encoder angle of its start,
    `pwm_voltages`, then k `motor_step` calls each through `current_limit`, and no
    integration over a PWM period in which the limiter acted; the rotor follows
    θ0 + ω0 t + acc t²/2. p: `CurrentDrive.params`; z: the drive's state row (updated).
    The steps' torques go to torques[:, col]; returns their sum, the electrical energy in
    (J), the copper loss (J), whether the bus limited and whether the limiter acted."""
    K, R, L, N, k5 = p[D_K], p[D_R], p[D_L], p[D_N], p[D_K5]
    h = t_pwm / k
    e, m, q = motor_coefficients(L, R, h)
    ia, ib, za, zb = z[IA], z[IB], z[ZA], z[ZB]
    dza, dzb = z[DZA], z[DZB]
    total = e_in = cu = 0.0
    limited_any = clipped_any = False
    for pwm in range(n_pwm):
        t0 = pwm * t_pwm
        th_s = th0 + t0 * (w0 + 0.5 * acc * t0)
        ra, rb = current_reference(i_cmd, p[D_ASYM], N, quantise(th_s, p[D_NATIVE]))
        va, vb, _, _, _, limited, dza, dzb = pwm_voltages(ra, rb, ia, ib, za, zb, p[D_KP], p[D_KIT],
                                                          p[D_VDC], p[D_VDEAD])
        za += dza
        zb += dzb
        limited_any = limited_any or limited
        clipped_pwm = False
        for s in range(k):
            tm = t0 + (s + 0.5) * h
            w = w0 + acc * tm
            a1, b1, tq, de, dcu = motor_step(K, R, N, k5, e, m, q, ia, ib, va, vb,
                                             th0 + tm * (w0 + 0.5 * acc * tm), w, h)
            ia, ib, tq, de, dcu, clipped = current_limit(p[D_LIMIT], L, ia, ib, w, h, a1, b1, tq, de, dcu)
            clipped_pwm = clipped_pwm or clipped
            torques[pwm * k + s, col] = tq
            total += tq
            e_in += de
            cu += dcu
        if clipped_pwm:
            clipped_any = True
            za -= dza
            zb -= dzb
            dza = dzb = 0.0
    z[IA], z[IB], z[ZA], z[ZB], z[DZA], z[DZB] = ia, ib, za, zb, dza, dzb
    return total, e_in, cu, limited_any, clipped_any


@njit(cache=True)
def switching_period(p, z, i_cmd, th0, w0, acc, t_pwm, n_pwm, k, torques, col):
    """`averaged_period` with the inverter switch by switch: each PWM period's
    `switching_intervals` of `motor_step` at the period's midpoint angle and speed, its mean
    torque through `current_limit` held over its k internal steps (same arguments and
    returns)."""
    K, R, L, N, k5 = p[D_K], p[D_R], p[D_L], p[D_N], p[D_K5]
    ia, ib, za, zb = z[IA], z[IB], z[ZA], z[ZB]
    dza, dzb = z[DZA], z[DZB]
    intervals = np.empty((7, 3))
    total = e_total = cu_total = 0.0
    limited_any = clipped_any = False
    for pwm in range(n_pwm):
        t0 = pwm * t_pwm
        th_s = th0 + t0 * (w0 + 0.5 * acc * t0)
        ra, rb = current_reference(i_cmd, p[D_ASYM], N, quantise(th_s, p[D_NATIVE]))
        _, _, la, lb, lc, limited, dza, dzb = pwm_voltages(ra, rb, ia, ib, za, zb, p[D_KP], p[D_KIT],
                                                           p[D_VDC], p[D_VDEAD])
        za += dza
        zb += dzb
        limited_any = limited_any or limited
        tm = t0 + 0.5 * t_pwm
        th_m, w_m = th0 + tm * (w0 + 0.5 * acc * tm), w0 + acc * tm
        tq = e_p = cu_p = 0.0
        ia0, ib0 = ia, ib
        for i in range(switching_intervals(la, lb, lc, p[D_VDC], p[D_TPWM], intervals)):
            dt, ua, ub = intervals[i, 0], intervals[i, 1], intervals[i, 2]
            e, m, q = motor_coefficients(L, R, dt)
            ia, ib, t_i, de, dcu = motor_step(K, R, N, k5, e, m, q, ia, ib, ua, ub, th_m, w_m, dt)
            tq += t_i * dt
            e_p += de
            cu_p += dcu
        ia, ib, tq, e_p, cu_p, clipped = current_limit(p[D_LIMIT], L, ia0, ib0, w_m, t_pwm, ia, ib,
                                                       tq / t_pwm, e_p, cu_p)
        if clipped:
            clipped_any = True
            za -= dza
            zb -= dzb
            dza = dzb = 0.0
        e_total += e_p
        cu_total += cu_p
        for s in range(k):
            torques[pwm * k + s, col] = tq
        total += tq * k
    z[IA], z[IB], z[ZA], z[ZB], z[DZA], z[DZB] = ia, ib, za, zb, dza, dzb
    return total, e_total, cu_total, limited_any, clipped_any


def check_timing(driver: DriverConfig, period: float, where: str = "driver.pwm_frequency") -> int:
    """PWM periods per control period; raises ConfigError naming `where` unless it is a whole
    number."""
    n = period * driver.pwm_frequency
    if abs(n - round(n)) > 1e-9 * max(n, 1.0) or round(n) < 1:
        raise ConfigError(f"{where}: expected a whole number of PWM periods per "
                          f"control period {period} s, got {driver.pwm_frequency!r} Hz")
    return int(round(n))
