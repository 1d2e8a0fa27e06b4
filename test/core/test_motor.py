"""Motor electrics (paper eq. 17-18): the αβ model against the per-phase equations, SI
consistency of back EMF and torque, and the stall torque through the driver's current loop."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from toc_ros.core.config import load_config
from toc_ros.core.plant.driver import CurrentDrive
from toc_ros.core.plant.encoder import Encoder
from toc_ros.core.plant.motor import Motor

PHI = np.array([0.0, -2 * np.pi / 3, 2 * np.pi / 3])
K, R, L, N, K5 = 5.0, 3.0, 3e-3, 100, 0.04


def phase_shape(theta):
    """f_j of eq. 17-18 in phase coordinates, with the fifth harmonic."""
    x = N * theta + PHI
    return np.sin(x) + K5 * np.sin(5 * x)


def phase_torque(i3, theta):
    return -K * np.dot(i3, phase_shape(theta))  # eq. 18


def to_phases(ia, ib):
    return np.array([ia, -0.5 * ia + 0.5 * math.sqrt(3) * ib, -0.5 * ia - 0.5 * math.sqrt(3) * ib])


def test_alpha_beta_model_matches_the_three_phase_equations():
    motor = Motor(K, R, L, N, K5)
    theta0, omega = 0.123, 2.0  # rad, rad/s (electrical 200 rad/s)
    amp = 30.0
    x0 = N * theta0

    def volts(t):  # a balanced set of phase voltages (sum zero), rotating with the rotor
        return amp * np.sin(x0 + N * omega * t + PHI + 0.4)

    def rhs(t, i3):  # eq. 17 per phase
        theta = theta0 + omega * t
        return (-R * i3 + volts(t) + omega * K * phase_shape(theta)) / L

    T = 2e-3
    ref = solve_ivp(rhs, (0.0, T), [0.0, 0.0, 0.0], rtol=1e-11, atol=1e-13, dense_output=True)
    h = 2e-6
    ia = ib = 0.0
    for k in range(int(round(T / h))):
        tm = (k + 0.5) * h
        v3 = volts(tm)
        va, vb = v3[0], (v3[1] - v3[2]) / math.sqrt(3)
        ia, ib, *_ = motor.step(ia, ib, va, vb, theta0 + omega * tm, omega, h)
    i_ref = ref.y[:, -1]
    assert abs(i_ref.sum()) < 1e-9  # Y connection: the phase currents stay balanced
    assert np.allclose(to_phases(ia, ib), i_ref, atol=2e-6 * np.abs(i_ref).max())
    theta_end = theta0 + omega * T
    assert motor.torque(ia, ib, theta_end) == pytest.approx(phase_torque(i_ref, theta_end),
                                                            abs=1e-5 * abs(phase_torque(i_ref, theta_end)))


def test_stall_step_is_exact():
    motor = Motor(K, R, L, N, K5)
    h = 0.7e-3  # about the electrical time constant: no sub-stepping needed when exact
    ia, ib, _, _, _ = motor.step(0.3, -0.2, 12.0, -5.0, 0.4, 0.0, h)
    e = math.exp(-h * R / L)
    assert ia == pytest.approx(12.0 / R + (0.3 - 12.0 / R) * e, abs=1e-14)
    assert ib == pytest.approx(-5.0 / R + (-0.2 + 5.0 / R) * e, abs=1e-14)


@pytest.mark.parametrize("omega", [0.0, 1.7, -9.0])
def test_one_step_energy_balance_back_emf_equals_torque_constant(omega):
    """Electrical energy in = copper + change of magnetic energy + mechanical work, to
    rounding: with consistent SI the back-EMF and torque constants are one quantity."""
    motor = Motor(K, R, L, N, K5)
    ia0, ib0, theta, h = 1.1, -0.4, 0.37, 1e-4
    ia, ib, torque, e_in, copper = motor.step(ia0, ib0, 25.0, -40.0, theta, omega, h)
    d_mag = motor.magnetic_energy(ia, ib) - motor.magnetic_energy(ia0, ib0)
    work = torque * omega * h
    assert e_in == pytest.approx(copper + d_mag + work, rel=1e-11, abs=1e-15)


def test_torque_is_eq_18_in_phase_coordinates():
    motor = Motor(K, R, L, N, K5)
    rng = np.random.default_rng(3)
    for _ in range(20):
        ia, ib, theta = rng.normal(size=3)
        assert motor.torque(ia, ib, theta) == pytest.approx(phase_torque(to_phases(ia, ib), theta), abs=1e-12)


def test_stall_torque_through_current_loop_is_kt_i_within_the_ripple_bound():
    """At stall the PI loop makes the phase currents equal the commutated reference, so
    T = K_t g(i) [1 - k5 cos(6 N theta)] with g(i) = (1 + a) i: the ripple bound is
    |T - K_t g(i)| <= |k5| K_t |g(i)|, reached at some angles."""
    cfg = load_config()
    mc = cfg.motor
    motor = Motor(mc.torque_constant[0], mc.resistance[0], mc.inductance[0], mc.rotor_teeth[0],
                  mc.flux_harmonic[0])
    a = cfg.driver.current_gain_asymmetry[0]
    drive = CurrentDrive(cfg.driver, motor, a, Encoder(cfg.encoder), mc.peak_torque[0])
    t_pwm = 1.0 / cfg.driver.pwm_frequency
    worst = 0.0
    for i_cmd in (2.0, -1.3):
        g = i_cmd * (1 + a if i_cmd > 0 else 1 - a)
        for theta in np.linspace(0.0, 2 * np.pi / (6 * motor.N), 7):
            drive.reset()
            ia = ib = 0.0
            for _ in range(400):  # 40 ms at stall
                ra, rb = drive.reference(i_cmd, theta)
                va, vb, _, limited = drive.voltages(ra, rb, ia, ib)
                ia, ib, torque, _, _ = motor.step(ia, ib, va, vb, theta, 0.0, t_pwm)
                assert not limited
            expected = motor.K * g * (1 - motor.k5 * math.cos(6 * motor.N * theta))
            assert torque == pytest.approx(expected, abs=1e-6)
            dev = abs(torque - motor.K * g) / (abs(motor.k5) * motor.K * abs(g))
            assert dev <= 1 + 1e-6
            worst = max(worst, dev)
    assert worst > 0.99  # the bound is tight
