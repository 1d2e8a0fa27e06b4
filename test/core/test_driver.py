"""Driver: velocity servo loop and limits, current loop and inverter, PWM models."""

import dataclasses
import math

import numpy as np
import pytest

from toc_ros.core.config import config_from_dict, load_config, to_dict
from toc_ros.core.errors import ConfigError
from toc_ros.core.plant.driver import CurrentDrive, Driver, check_timing
from toc_ros.core.plant.encoder import Encoder
from toc_ros.core.plant.motor import Motor
from toc_ros.core.plant.plant import Plant


@pytest.fixture(scope="module")
def cfg():
    return load_config()


def make_driver(cfg, mode):
    drv = Driver(cfg.driver, cfg.motor, Encoder(cfg.encoder), mode)
    drv.reset((0.3, 0.5), (0.0, 0.0))
    return drv


def test_velocity_loop_forms_kva_times_velocity_error(cfg):
    drv = make_driver(cfg, "velocity")
    drv.reset((0.3, 0.5), (0.2, -0.1))
    w_est = drv.velocity
    assert w_est[0] == pytest.approx(0.2, abs=Encoder(cfg.encoder).native_step / 1e-3)
    i, sat = drv.current_command((0.25, -0.12))
    kva, kfv = cfg.driver.velocity_loop_gain, cfg.driver.velocity_feedback_gain
    for j, e in enumerate((0.25, -0.12)):
        assert i[j] == pytest.approx(kva[j] * (e - kfv[j] * w_est[j]), abs=1e-12)
    assert sat == [False, False]


def test_limits_saturate_and_report(cfg):
    drv = make_driver(cfg, "velocity")
    # velocity command beyond 2.4 rev/s is clamped; the current beyond the limit too
    i, sat = drv.current_command((100.0, 0.0))
    assert i[0] == pytest.approx(cfg.driver.current_limit[0]) and sat == [True, False]
    drv = make_driver(cfg, "torque")
    i, sat = drv.current_command((45.0, -12.0))
    assert i[0] == pytest.approx(cfg.motor.peak_torque[0] / cfg.motor.torque_constant[0])
    assert i[1] == pytest.approx(-12.0 / cfg.motor.torque_constant[1])
    assert sat == [True, False]


def test_overspeed_protection_cuts_current_that_would_speed_up(cfg):
    drv = make_driver(cfg, "torque")
    w = cfg.motor.peak_speed[0] * 1.05
    drv.reset((0.3, 0.5), (w, -w))
    i, sat = drv.current_command((5.0, 5.0))
    assert i[0] == 0.0 and sat[0]  # would accelerate further: cut
    assert i[1] > 0.0 and not sat[1]  # brakes the over-speed: allowed


def test_inverter_keeps_legs_within_the_bus_and_switching_mean_equals_average(cfg):
    mc = cfg.motor
    motor = Motor(mc.torque_constant[0], mc.resistance[0], mc.inductance[0], mc.rotor_teeth[0], 0.0)
    drive = CurrentDrive(cfg.driver, motor, 0.0, Encoder(cfg.encoder), mc.peak_torque[0])
    vdc = cfg.driver.bus_voltage
    rng = np.random.default_rng(5)
    for _ in range(50):
        ra, rb, ia, ib = rng.normal(0.0, 3.0, 4)
        drive.reset()
        va, vb, legs, limited = drive.voltages(ra, rb, ia, ib)
        assert max(legs) <= vdc / 2 + 1e-9 and min(legs) >= -vdc / 2 - 1e-9
        # the switch-by-switch pattern has exactly the averaged voltage as its mean
        iv = drive.switching_intervals(legs)
        assert sum(dt for dt, _, _ in iv) == pytest.approx(drive.t_pwm, rel=1e-12)
        ma = sum(dt * u for dt, u, _ in iv) / drive.t_pwm
        mb = sum(dt * u for dt, _, u in iv) / drive.t_pwm
        assert (ma, mb) == pytest.approx((va, vb), abs=1e-9 * vdc)
    # a large error saturates the bus: the vector is scaled, the flag set
    va, vb, legs, limited = drive.voltages(50.0, 0.0, 0.0, 0.0)
    assert limited and max(legs) - min(legs) <= vdc + 1e-9


def test_averaged_pwm_agrees_with_switch_by_switch_at_1ms(model, cfg):
    """The claim in docs/plant.md: averaging the inverter over each PWM period changes the
    torque averaged over a control period by < 0.05 N m (measured about 0.015 N m)."""
    d = to_dict(cfg)
    d["driver"]["pwm"] = "switching"
    theta0 = model.path.joint([0.6 * model.path.length])[0]
    runs = []
    for c in (cfg, config_from_dict(d)):
        p = Plant(model, c, level="full", mode="torque")
        p.reset(theta0)
        tq = []
        for k in range(300):
            m = p.step((5.0 if (k // 100) % 2 == 0 else -5.0, 10.0 if (k // 60) % 2 == 0 else -10.0))
            tq.append(m.torque)
        runs.append((np.array(tq), m.theta))
    diff = np.abs(runs[0][0] - runs[1][0])
    assert diff.max() < 0.05
    assert np.abs(runs[0][1] - runs[1][1]).max() < 1e-4  # rad after 0.3 s open loop


def test_timing_must_divide_the_control_period(cfg):
    assert check_timing(cfg.driver, 1e-3) == 10
    bad = dataclasses.replace(cfg.driver, pwm_frequency=15500.0)
    with pytest.raises(ConfigError, match="driver.pwm_frequency"):
        check_timing(bad, 1e-3)


def test_current_loop_gains_from_bandwidth(cfg):
    mc = cfg.motor
    motor = Motor(mc.torque_constant[0], mc.resistance[0], mc.inductance[0], mc.rotor_teeth[0], 0.0)
    drive = CurrentDrive(cfg.driver, motor, 0.0, Encoder(cfg.encoder), mc.peak_torque[0])
    assert drive.kp == pytest.approx(2 * math.pi * cfg.driver.current_loop_bandwidth * mc.inductance[0])
    assert drive.ki / drive.kp == pytest.approx(mc.resistance[0] / mc.inductance[0])  # zero on the pole


def _period_by_methods(drive, i_cmd, th0, w0, acc, ia, ib, t_pwm, n_pwm, k):
    """One control period through the public per-PWM methods (`reference`, `voltages`,
    `Motor.step`, `limit`, `hold_integration`): the definition `averaged_period` inlines."""
    native, h = drive.encoder.native_step, t_pwm / k
    torques, total, e_tot, cu_tot, limited_any, clipped_any = [], 0.0, 0.0, 0.0, False, False
    for p in range(n_pwm):
        t0 = p * t_pwm
        th_s = th0 + t0 * (w0 + 0.5 * acc * t0)
        ra, rb = drive.reference(i_cmd, math.floor(th_s / native + 0.5) * native)
        va, vb, _, limited = drive.voltages(ra, rb, ia, ib)
        limited_any = limited_any or limited
        clipped_pwm = False
        for s in range(k):
            tm = t0 + (s + 0.5) * h
            w = w0 + acc * tm
            step = drive.motor.step(ia, ib, va, vb, th0 + tm * (w0 + 0.5 * acc * tm), w, h)
            ia, ib, tq, e_in, cu, clipped = drive.limit(ia, ib, w, h, *step)
            clipped_pwm = clipped_pwm or clipped
            torques.append(tq)
            total, e_tot, cu_tot = total + tq, e_tot + e_in, cu_tot + cu
        if clipped_pwm:
            drive.hold_integration()
            clipped_any = True
    return torques, total, e_tot, cu_tot, limited_any, clipped_any, ia, ib


@pytest.mark.parametrize("bus, k, torque_limit", [(200.0, 1, 30.0), (200.0, 3, 30.0), (12.0, 1, 30.0),
                                                  (200.0, 1, 6.0), (200.0, 3, 6.0), (12.0, 1, 6.0)])
def test_averaged_period_is_the_per_pwm_methods_bit_for_bit(cfg, bus, k, torque_limit):
    """Moving, at rest, both current directions, asymmetric gain, (12 V bus) the bus limit
    and (6 N m) the current limiter: torques, currents, PI state, flags and energies
    identical to the method loop."""
    mc = cfg.motor
    motor = Motor(mc.torque_constant[1], mc.resistance[1], mc.inductance[1], mc.rotor_teeth[1],
                  mc.flux_harmonic[1])
    drv = dataclasses.replace(cfg.driver, bus_voltage=bus)
    fast, slow = (CurrentDrive(drv, motor, -0.015, Encoder(cfg.encoder), torque_limit) for _ in range(2))
    rng = np.random.default_rng(11)
    ia = ib = 0.0
    limited_seen = clipped_seen = 0
    for n in range(60):
        i_cmd = float(rng.normal(0.0, 2.0))
        th0 = float(rng.uniform(-1.0, 1.0))
        w0, acc = (0.0, 0.0) if n % 5 == 0 else (float(rng.normal(0.0, 2.0)), float(rng.normal(0.0, 30.0)))
        a = fast.averaged_period(i_cmd, th0, w0, acc, ia, ib, 1e-4, 10, k)
        b = _period_by_methods(slow, i_cmd, th0, w0, acc, ia, ib, 1e-4, 10, k)
        assert a == b
        assert (fast.za, fast.zb) == (slow.za, slow.zb)
        assert max(map(abs, a[0])) <= torque_limit
        ia, ib = a[6], a[7]
        limited_seen += a[4]
        clipped_seen += a[5]
    assert (limited_seen > 10) == (bus < 100.0)
    # |i_cmd| ~ 2 A gives up to about 20 N m: the 6 N m limiter acts, the 30 N m one never
    assert (clipped_seen > 10) == (torque_limit < 10.0)


def test_limiter_scales_the_currents_to_the_torque_limit(cfg):
    """A step beyond the limit keeps its current direction and delivers exactly the limit;
    within the limit nothing changes. (Its energy booking is checked by the full plant's
    energy balance under the limiter, test_plant.py.)"""
    mc = cfg.motor
    motor = Motor(mc.torque_constant[0], mc.resistance[0], mc.inductance[0], mc.rotor_teeth[0], 0.0)
    drive = CurrentDrive(cfg.driver, motor, 0.0, Encoder(cfg.encoder), 30.0)
    ia, ib, tq, _, _, acted = drive.limit(0.5, 0.5, 2.0, 1e-4, 1.0, -2.0, -40.0, 3.0, 2.0)
    assert (ia, ib, tq, acted) == pytest.approx((0.75, -1.5, -30.0, True))
    assert drive.limit(0.5, 0.5, 2.0, 1e-4, 1.0, -2.0, 29.0, 3.0, 2.0) == (1.0, -2.0, 29.0, 3.0, 2.0, False)
    with pytest.raises(ConfigError, match="motor.peak_torque"):
        CurrentDrive(cfg.driver, motor, 0.0, Encoder(cfg.encoder), 0.0)


@pytest.mark.parametrize("pwm", ["averaged", "switching"])
@pytest.mark.parametrize("mode, amplitude", [("torque", 60.0), ("velocity", 40.0)])
def test_bang_bang_never_exceeds_the_rated_peak_torque(model, cfg, pwm, mode, amplitude):
    """Commands of twice the ratings, reversing every 40 ms, on the full plant: the current
    loop's transients, the amplifier gain (+2 %) and the flux ripple (3-4 %) would reach
    about 31.6 N m; the limiter keeps every internal step's torque, and so each period's
    mean, within the config's peak torque, and counts the periods it acted in."""
    d = to_dict(cfg)
    d["driver"]["pwm"] = pwm
    # the steps the mechanics receive carry the friction ripple too: the motor torque alone here
    d["plant"]["friction_structure"]["ripple"] = [0.0, 0.0]
    c = config_from_dict(d)
    peak = np.array(c.motor.peak_torque)
    p = Plant(model, c, level="full", mode=mode)
    steps = []
    p.reset(model.path.joint([0.5 * model.path.length])[0])
    n_limited = np.zeros(2, int)
    for k in range(400 if pwm == "averaged" else 120):
        s = 1.0 if (k // 40) % 2 == 0 else -1.0
        m = p.step((s * amplitude, -s * amplitude))
        steps.extend(p.step_torques.tolist())  # the internal steps' torques the arm received
        assert np.all(np.abs(m.torque) <= peak)
        n_limited += m.saturated & (m.limited > n_limited)
        assert np.array_equal(m.limited, n_limited)
    assert np.all(np.abs(np.array(steps)) <= peak)
    assert np.all(m.limited > 10)  # the limiter did act
    assert np.abs(np.array(steps)).max() > 0.999 * peak.min()  # and the torque reached the rating
