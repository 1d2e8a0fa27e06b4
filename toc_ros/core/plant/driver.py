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
"""

from __future__ import annotations

import math

from ..config import DriverConfig, MotorConfig
from ..errors import ConfigError
from .encoder import Encoder, VelocityEstimator
from .motor import Motor

_SQ3 = math.sqrt(3.0)


class Driver:
    """Command limits and the velocity servo loop of both joints' drivers.

    Parameters
    ----------
    driver, motor : DriverConfig, MotorConfig
    encoder : Encoder
    mode : "velocity" or "torque"
    """

    def __init__(self, driver: DriverConfig, motor: MotorConfig, encoder: Encoder, mode: str):
        self.config = driver
        self.mode = mode
        self.kva = driver.velocity_loop_gain
        self.kfv = driver.velocity_feedback_gain
        self.kt = motor.torque_constant
        self.t_max = motor.peak_torque
        # the current that gives the peak torque bounds the command as the limit does
        self.i_max = [min(i, t / k) for i, t, k in zip(driver.current_limit, self.t_max, self.kt)]
        self.w_max = motor.peak_speed
        self.estimators = [VelocityEstimator(encoder, driver.loop_period, driver.velocity_filter)
                           for _ in range(2)]

    def reset(self, theta, theta_dot) -> list[float]:
        """Start the velocity estimators; returns the estimates (rad/s)."""
        return [e.reset(th, w) for e, th, w in zip(self.estimators, theta, theta_dot)]

    def sample(self, theta) -> list[float]:
        """New encoder sample at the loop instant; returns the velocity estimates (rad/s)."""
        e1, e2 = self.estimators
        return [e1.update(theta[0]), e2.update(theta[1])]

    @property
    def velocity(self) -> list[float]:
        e1, e2 = self.estimators
        return [e1.value, e2.value]

    def current_command(self, command) -> tuple[list[float], list[bool]]:
        """Current command (A) per joint for this loop period, and the saturation flags.

        `command` is E_dc (rad/s) in velocity mode, the torque command (N m) in torque mode.
        """
        out, sat = [0.0, 0.0], [False, False]
        for j in range(2):
            c = command[j]
            w = self.estimators[j].value
            if self.mode == "velocity":
                lim = self.w_max[j]
                if abs(c) > lim:
                    c, sat[j] = math.copysign(lim, c), True
                i = self.kva[j] * (c - self.kfv[j] * w)
            else:
                lim = self.t_max[j]
                if abs(c) > lim:
                    c, sat[j] = math.copysign(lim, c), True
                i = c / self.kt[j]
            if abs(w) > self.w_max[j] and i * w > 0.0:
                i, sat[j] = 0.0, True
            if abs(i) > self.i_max[j]:
                i, sat[j] = math.copysign(self.i_max[j], i), True
            out[j] = i
        return out, sat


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
        self._const = {}  # (t_pwm, n_pwm, k) -> `_averaged_constants`
        self.reset()

    def reset(self) -> None:
        self.za = self.zb = 0.0  # PI integrator states (V)
        self._dz = (0.0, 0.0)  # what the last `voltages` call added to them

    def reference(self, i_cmd: float, theta_enc: float) -> tuple[float, float]:
        """αβ phase-current reference (A) for current command `i_cmd` at encoder angle."""
        g = i_cmd * (1.0 + self.asym if i_cmd >= 0.0 else 1.0 - self.asym)
        x = self.motor.N * theta_enc
        k = -2.0 / 3.0 * g
        return k * math.sin(x), -k * math.cos(x)

    def voltages(self, ra: float, rb: float, ia: float, ib: float):
        """One PWM period: PI voltage command, bus limit, dead time.

        Returns the mean αβ phase voltages over the period (V), the three mean leg voltages
        (V, centred on V_dc/2, dead time included) and whether the bus limited.
        """
        ea, eb = ra - ia, rb - ib
        va = self.kp * ea + self.za + self.ki * self.t_pwm * ea
        vb = self.kp * eb + self.zb + self.ki * self.t_pwm * eb
        # phase voltages, min-max common mode (space-vector range): legs within ±V_dc/2
        ua, ub, uc = va, -0.5 * va + 0.5 * _SQ3 * vb, -0.5 * va - 0.5 * _SQ3 * vb
        hi, lo = max(ua, ub, uc), min(ua, ub, uc)
        span = hi - lo
        limited = span > self.vdc
        if limited:  # scale the voltage vector back onto the hexagon, keep its direction
            k = self.vdc / span
            va, vb, ua, ub, uc, hi, lo = va * k, vb * k, ua * k, ub * k, uc * k, hi * k, lo * k
            self._dz = (0.0, 0.0)
        else:  # conditional integration (anti-windup): integrate only when not limited
            self._dz = (self.ki * self.t_pwm * ea, self.ki * self.t_pwm * eb)
            self.za += self._dz[0]
            self.zb += self._dz[1]
        cm = -0.5 * (hi + lo)
        # dead time (`_leg`)
        dv, half = self.v_dead, 0.5 * self.vdc
        i_b = -0.5 * ia + 0.5 * _SQ3 * ib
        da = _leg(ua + cm, ia, dv, half)
        db = _leg(ub + cm, i_b, dv, half)
        dc = _leg(uc + cm, -ia - i_b, dv, half)
        return (2.0 / 3.0) * (da - 0.5 * db - 0.5 * dc), (db - dc) / _SQ3, (da, db, dc), limited

    def limit(self, ia0: float, ib0: float, omega: float, h: float, ia: float, ib: float,
              torque: float, energy_in: float, copper: float):
        """The current limiter on one `Motor.step` of h s at speed ω (rad/s) from currents
        (ia0, ib0) (A), given its result (end currents A, mean torque N m, energy in and
        copper loss J). Beyond ±`torque_limit` the step's current path is scaled by
        s = limit / |torque|, so that it delivers the limit: with W = T ω h the work of the
        unscaled step, the inverter gives s² (E_in − W) + s W, the windings lose s² times the
        copper loss plus the magnetic energy (1 − s²) E_mag(i0) the limiter takes out of the
        start currents, and the energy balance stays exact. Returns the five values and
        whether it acted."""
        lim = self.torque_limit
        if torque > lim or torque < -lim:
            s = lim / abs(torque)
            ss = s * s
            w = torque * omega * h
            e = ss * (energy_in - w) + s * w
            c = ss * copper + self.motor.magnetic_energy(ia0, ib0) * (1.0 - ss)
            return ia * s, ib * s, (lim if torque > 0.0 else -lim), e, c, True
        return ia, ib, torque, energy_in, copper, False

    def hold_integration(self) -> None:
        """Take back what the last `voltages` call integrated: no integration over a PWM
        period in which the current limiter acted."""
        self.za -= self._dz[0]
        self.zb -= self._dz[1]
        self._dz = (0.0, 0.0)

    def averaged_period(self, i_cmd: float, th0: float, w0: float, acc: float, ia: float, ib: float,
                        t_pwm: float, n_pwm: int, k: int):
        """One control period of the averaged inverter and the motor: `n_pwm` PWM periods
        (t_pwm s each) of `reference` (at the encoder angle), `voltages`, `k` `Motor.step`
        calls each followed by `limit`, and `hold_integration` after a period in which the
        limiter acted; the rotor follows θ0 + ω0 t + acc t²/2 over the period.

        The same arithmetic as those methods, inlined with their constants hoisted: this is
        the full plant's hot loop. Returns (torques of the n_pwm k steps (N m), their sum,
        electrical energy in (J), copper loss (J), whether the bus limited, whether the
        current limiter acted, i_α, i_β (A)).
        """
        key = (t_pwm, n_pwm, k)
        const = self._const.get(key) or self._const.setdefault(key, self._averaged_constants(*key))
        (times, native, N, k5, K, R, e, m, q, kt, eh, ch, m2, kp, kit, vdc, dv, half, nhalf,
         hs3, h, ml) = const
        za, zb = self.za, self.zb
        dza, dzb = self._dz
        lim, nlim = self.torque_limit, -self.torque_limit
        clipped_any = False
        kref = -2.0 / 3.0 * (i_cmd * (1.0 + self.asym if i_cmd >= 0.0 else 1.0 - self.asym))
        nkref = -kref
        ha = 0.5 * acc
        sin, cos, floor = math.sin, math.cos, math.floor
        torques = []
        append = torques.append
        total = e_in = cu = 0.0
        limited_any = False
        # a rotor at rest (w0 = acc = 0) keeps its angle: the angle's sines once, as the
        # loop would form them
        moving = w0 != 0.0 or acc != 0.0
        if not moving:
            t0, (tm, *_) = times[0]
            x = N * (floor((th0 + t0 * (w0 + ha * t0)) / native + 0.5) * native)
            sr, cr = sin(x), cos(x)
            x = N * (th0 + tm * (w0 + ha * tm))
            x5 = 5.0 * x
            fa = sin(x) + k5 * sin(x5)
            fb = k5 * cos(x5) - cos(x)
        for t0, mids in times:
            # `reference` at the encoder angle sampled at the PWM period's start
            if moving:
                x = N * (floor((th0 + t0 * (w0 + ha * t0)) / native + 0.5) * native)
                sr, cr = sin(x), cos(x)
            ea, eb = kref * sr - ia, nkref * cr - ib
            # `voltages`: PI, min-max common mode, bus limit with conditional integration
            kea, keb = kit * ea, kit * eb
            va = kp * ea + za + kea
            vb = kp * eb + zb + keb
            hva, hvb = -0.5 * va, hs3 * vb
            ua, ub, uc = va, hva + hvb, hva - hvb
            hi = lo = ua  # max() and min() of the three, inlined
            if ub > hi:
                hi = ub
            if uc > hi:
                hi = uc
            if ub < lo:
                lo = ub
            if uc < lo:
                lo = uc
            span = hi - lo
            if span > vdc:
                limited_any = True
                s = vdc / span
                ua, ub, uc, hi, lo = ua * s, ub * s, uc * s, hi * s, lo * s
                dza = dzb = 0.0
            else:
                dza, dzb = kea, keb
                za += kea
                zb += keb
            cm = -0.5 * (hi + lo)
            # the dead time of `_leg`, inlined for the three legs (phase currents ia, i_b, i_c)
            i_b = -0.5 * ia + hs3 * ib
            i_c = -ia - i_b
            u = ua + cm
            if nhalf < u < half:
                u = u - dv if ia > 0.0 else (u + dv if ia < 0.0 else u)
                da = half if u > half else (nhalf if u < nhalf else u)
            else:
                da = half if u > 0.0 else nhalf
            u = ub + cm
            if nhalf < u < half:
                u = u - dv if i_b > 0.0 else (u + dv if i_b < 0.0 else u)
                db = half if u > half else (nhalf if u < nhalf else u)
            else:
                db = half if u > 0.0 else nhalf
            u = uc + cm
            if nhalf < u < half:
                u = u - dv if i_c > 0.0 else (u + dv if i_c < 0.0 else u)
                dc = half if u > half else (nhalf if u < nhalf else u)
            else:
                dc = half if u > 0.0 else nhalf
            va, vb = (2.0 / 3.0) * (da - 0.5 * db - 0.5 * dc), (db - dc) / _SQ3
            clipped = False
            for tm in mids:  # `Motor.step` with the voltages held, at the steps' midpoints
                if moving:
                    x = N * (th0 + tm * (w0 + ha * tm))
                    x5 = 5.0 * x
                    fa = sin(x) + k5 * sin(x5)
                    fb = k5 * cos(x5) - cos(x)
                w = w0 + acc * tm
                wk = w * K
                ca, cb = (va + wk * fa) / R, (vb + wk * fb) / R
                da, db = ia - ca, ib - cb
                mean_a, mean_b = ca + da * m, cb + db * m
                tq = kt * (mean_a * fa + mean_b * fb)
                de = eh * (va * mean_a + vb * mean_b)
                dcu = ch * (ca * ca + cb * cb + m2 * (ca * da + cb * db) + q * (da * da + db * db))
                if tq > lim or tq < nlim:  # `limit`
                    s = lim / abs(tq)
                    ss = s * s
                    wt = tq * w * h
                    de = ss * (de - wt) + s * wt
                    dcu = ss * dcu + ml * (ia * ia + ib * ib) * (1.0 - ss)
                    ia, ib = (ca + da * e) * s, (cb + db * e) * s
                    tq = lim if tq > 0.0 else nlim
                    clipped = True
                else:
                    ia, ib = ca + da * e, cb + db * e
                append(tq)
                total += tq
                e_in += de
                cu += dcu
            if clipped:  # `hold_integration`
                clipped_any = True
                za -= dza
                zb -= dzb
                dza = dzb = 0.0
        self.za, self.zb = za, zb
        self._dz = (dza, dzb)
        return torques, total, e_in, cu, limited_any, clipped_any, ia, ib

    def _averaged_constants(self, t_pwm: float, n_pwm: int, k: int) -> tuple:
        """The constants of `averaged_period` (the PWM and step times, motor and drive
        factors), formed as the inlined methods form them."""
        motor = self.motor
        h = t_pwm / k
        times = tuple((p * t_pwm, tuple(p * t_pwm + (s + 0.5) * h for s in range(k))) for p in range(n_pwm))
        e, m, q = motor._coefficients(h)
        half = 0.5 * self.vdc
        # float(N): N x is then the same product, as a float operation
        return (times, self.encoder.native_step, float(motor.N), motor.k5, motor.K, motor.R, e, m, q,
                -1.5 * motor.K, 1.5 * h, 1.5 * motor.R * h, 2.0 * m, self.kp, self.ki * self.t_pwm,
                self.vdc, self.v_dead, half, -half, 0.5 * _SQ3, h, 0.75 * motor.L)

    def switching_intervals(self, legs) -> list[tuple[float, float, float]]:
        """Centre-aligned PWM of one period for mean leg voltages `legs` (V, ±V_dc/2):
        the sub-intervals (duration s, v_α V, v_β V) with each leg at +V_dc/2 or −V_dc/2."""
        half = 0.5 * self.vdc
        t = self.t_pwm
        on = [min(max(0.5 + u / self.vdc, 0.0), 1.0) * t for u in legs]  # high time per leg
        edges = sorted({0.5 * (t - d) for d in on} | {0.5 * (t + d) for d in on} | {0.0, t})
        out = []
        for t0, t1 in zip(edges[:-1], edges[1:]):
            if t1 - t0 <= 0.0:
                continue
            mid = 0.5 * (t0 + t1)
            u = [half if abs(mid - 0.5 * t) < 0.5 * d else -half for d in on]
            out.append((t1 - t0, (2.0 / 3.0) * (u[0] - 0.5 * u[1] - 0.5 * u[2]), (u[1] - u[2]) / _SQ3))
        return out


def _leg(u: float, i: float, dv: float, half: float) -> float:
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


def check_timing(driver: DriverConfig, period: float) -> int:
    """PWM periods per control period; raises ConfigError unless it is a whole number."""
    n = period * driver.pwm_frequency
    if abs(n - round(n)) > 1e-9 * max(n, 1.0) or round(n) < 1:
        raise ConfigError(f"driver.pwm_frequency: expected a whole number of PWM periods per "
                          f"control period {period} s, got {driver.pwm_frequency!r} Hz")
    return int(round(n))
