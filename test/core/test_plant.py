"""The plant: interface, integration against independent references, friction and stiction,
energy balance, convergence, bad input."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from toc_ros.core.config import config_from_dict, to_dict
from toc_ros.core.errors import ConfigError, InputError
from toc_ros.core.model.arm_scalar import ScalarArm
from toc_ros.core.plant.plant import Measurement, Plant
from toc_ros.core.sim.runner import simulate

T = 1e-3


@pytest.fixture(scope="module")
def theta0(model):
    return model.path.joint([0.5 * model.path.length])[0]


def with_changes(model, **changes):
    """The default config with `section.field` values replaced."""
    d = to_dict(model.config)
    for key, value in changes.items():
        section, name = key.split("__")
        d[section][name] = value
    return config_from_dict(d)


def scalar_rhs(fast, tau_of_t, friction=None, held=None):
    """Reference ODE for θ, θ̇ from the scalar arm terms (tested against FiveBarArm)."""
    def rhs(t, y):
        m11, m12, m22, a1, a2, b1, b2, c1, c2, g1, g2 = fast.terms(y[0], y[1])
        w1, w2 = y[2], y[3]
        tau = tau_of_t(t)
        f = np.zeros(2) if friction is None else friction(y[2:])
        F1 = tau[0] - g1 - (a1 * w1 * w1 + b1 * w1 * w2 + c1 * w2 * w2) - f[0]
        F2 = tau[1] - g2 - (a2 * w1 * w1 + b2 * w1 * w2 + c2 * w2 * w2) - f[1]
        if held == 1:  # joint 2 held at rest
            return [w1, 0.0, F1 / m11, 0.0]
        det = m11 * m22 - m12 * m12
        return [w1, w2, (m22 * F1 - m12 * F2) / det, (m11 * F2 - m12 * F1) / det]
    return rhs


def test_interface_and_measurement(model, theta0):
    p = Plant(model, level="ideal", mode="torque")
    assert p.period == 1e-3
    m0 = p.reset(theta0)
    assert isinstance(m0, Measurement) and m0.t == 0.0 and m0.refused == 0
    m1 = p.step([2.0, -1.0])
    assert m1.t == pytest.approx(1e-3)
    for name in ("position", "velocity", "torque", "theta", "theta_dot", "saturated"):
        assert getattr(m1, name).shape == (2,)
    assert m1.torque.tolist() == [2.0, -1.0]
    assert np.all(np.abs(m1.position - m1.theta) <= math.pi / 65536 * (1 + 1e-9))


def test_ideal_level_matches_an_independent_integration(model, theta0):
    """Zero-order-hold torques through the rigid arm: the plant's midpoint steps with
    interpolated arm terms against an adaptive DOP853 solution, over 0.3 s. The steps are
    second order: halving the period (each command held over two steps) cuts the error by
    about four, and at 1 ms it is below a micro-radian."""
    n = 300
    k = np.arange(n)
    cmds = np.stack([6.0 * np.sign(np.sin(2 * np.pi * k / 120 + 0.3)), 4.0 * np.cos(2 * np.pi * k / 90)], 1)
    fast = ScalarArm(model.arm)
    y = np.r_[theta0, 0.0, 0.0]
    for i in range(n):
        rhs = scalar_rhs(fast, lambda t, i=i: cmds[i])
        y = solve_ivp(rhs, (i * T, (i + 1) * T), y, method="DOP853", rtol=1e-11, atol=1e-12).y[:, -1]
    errors = []
    for split in (1, 2):
        p = Plant(model, with_changes(model, driver__loop_period=T / split), level="ideal", mode="torque")
        p.reset(theta0)
        for c in np.repeat(cmds, split, axis=0):
            m = p.step(c)
        errors.append((np.abs(m.theta - y[:2]).max(), np.abs(m.theta_dot - y[2:]).max()))
    (pos1, vel1), (pos2, vel2) = errors
    assert pos1 < 1e-6 and vel1 < 1e-5  # rad, rad/s (the motion spans ~0.1 rad and ~1 rad/s)
    assert 3.0 < pos1 / pos2 < 5.0 and 3.0 < vel1 / vel2 < 5.0


@pytest.mark.parametrize("level", ["friction", "full"])
def test_torque_free_coast_decays_as_the_friction_law_says(model, level):
    """Joint 1 coasts from 1 rad/s with zero torque command; joint 2 stays stuck (at 30 % of
    the path the coupling reaction is below its break-away; in the path's bend it is not).
    Reference: joint 1's reduced equation with the level's friction law and the plant's
    reported motor torque (zero on the friction level; the full level's electrical drag, held
    over each period), integrated to the stop."""
    theta0 = model.path.joint([0.3 * model.path.length])[0]
    cfg = to_dict(model.config)
    cfg["plant"]["friction_structure"]["ripple"] = [0.0, 0.0]  # a law of the speed alone
    p = Plant(model, config_from_dict(cfg), level=level, mode="torque")
    law = p.friction  # the full level's: the config's with this trial's drift
    p.reset(theta0, (1.0, 0.0))
    vel, pos2, motor = [], [], []
    for _ in range(600):
        m = p.step((0.0, 0.0))
        vel.append(m.theta_dot[0])
        pos2.append(m.theta[1])
        motor.append(m.torque[0])
    vel = np.array(vel)
    fast = ScalarArm(p.arm)  # the full level's arm as built
    rhs = scalar_rhs(fast, lambda t: (motor[min(int(t / T), 599)], 0.0),
                     lambda w: (law.kinetic(0, w[0], 1), 0.0), held=1)
    stop = lambda t, y: y[2]  # noqa: E731
    stop.terminal = True
    ref = solve_ivp(rhs, (0.0, 1.0), [theta0[0], theta0[1], 1.0, 0.0], rtol=1e-10, atol=1e-12,
                    events=stop, dense_output=True)
    t_stop = ref.t_events[0][0]
    t = (np.arange(600) + 1) * T
    moving = t < t_stop - 2 * T
    v_ref = ref.sol(t[moving])[2]
    # the drag's variation within a period is left out of the reference (full level)
    tol = 1e-5 if level == "friction" else 2e-4
    assert np.abs(vel[moving] - v_ref).max() < tol
    if level == "full":
        assert max(np.abs(motor)) > 0.05  # N m: the drag is there
    k_stop = int(np.argmax(vel == 0.0))
    assert abs(t[k_stop] - t_stop) < (1.5e-3 if level == "friction" else 5e-3)
    assert np.all(vel[k_stop:] == 0.0)  # at rest for good: no chattering about zero
    assert np.ptp(pos2) == 0.0  # joint 2 never broke away


@pytest.mark.parametrize("level", ["friction", "full"])
def test_stiction_holds_below_breakaway_and_releases_above(model, theta0, level):
    cfg = model.config
    if level == "friction":
        s_pos = cfg.friction.motors[0].positive.offset
    else:  # the actual torque carries the amplifier gain (1 + a) and flux ripple (1 +- k5)
        a, k5 = cfg.driver.current_gain_asymmetry[0], cfg.motor.flux_harmonic[0]
        s_pos = cfg.plant.friction[0].positive.breakaway / ((1 + a) * (1 + abs(k5)))
    for factor, moves in ((0.95, False), (1.15, True)):
        p = Plant(model, level=level, mode="torque")
        p.reset(theta0)
        w = [p.step((factor * s_pos, 0.0)).theta_dot[0] for _ in range(200)]
        if moves:  # breaks away within a few ms (the current rises) and keeps moving forward
            k = int(np.argmax(np.array(w) > 0.0))
            assert 0 < w[k] and k < 5 and min(w[k:]) > 0.0 and w[-1] > 0.02
        else:
            assert all(x == 0.0 for x in w)  # exactly at rest, every period


@pytest.mark.parametrize("scale", [1.0, 12.0])
def test_energy_balance_of_the_full_plant(model, theta0, scale):
    """Electrical input = copper losses + friction losses + change of magnetic and kinetic
    energy, within the ratings and (×12: ±60 / ±48 N m) with the current limiter acting.
    Measured 7e-6 and 3e-5 relative; the bound 1e-3 still catches a 10% error in K_b, and a
    limiter that scaled the step's energy and copper loss by s and s² alone (4e-2)."""
    p = Plant(model, level="full", mode="torque")
    p.reset(theta0)
    for k in range(800):
        m = p.step((scale * (5.0 if (k // 250) % 2 == 0 else -5.0),
                    scale * (-4.0 if (k // 150) % 2 == 0 else 4.0)))
    assert (m.limited.min() > 100) == (scale > 1.0)
    e = p.energy()
    d_ke = model.arm.kinetic_energy(m.theta, m.theta_dot) - model.arm.kinetic_energy(theta0, [0, 0])
    out = e["copper"] + e["magnetic"] + e["friction_work"] + d_ke
    assert e["friction_work"] > 0.1 * e["electrical_in"]  # the test exercises friction
    assert abs(e["electrical_in"] - out) < 1e-3 * e["electrical_in"]


def _track(model, theta0, config):
    """1 s closed loop in velocity mode: E_dc = dθ_ref + 150 (θ_ref - θ_enc) on a
    minimum-jerk move; returns the tip path and the mean tip tracking error."""
    p = Plant(model, config, level="full", mode="velocity")
    m = p.reset(theta0)
    step = np.array([0.3, -0.2])
    tips, err = [], []
    for k in range(1000):
        s = min(k * T / 0.8, 1.0)
        ds = (30 * s**2 - 60 * s**3 + 30 * s**4) / 0.8
        y = theta0 + step * (10 * s**3 - 15 * s**4 + 6 * s**5)
        m = p.step(step * ds + 150.0 * (y - m.position))
        s1 = min((k + 1) * T / 0.8, 1.0)
        y1 = theta0 + step * (10 * s1**3 - 15 * s1**4 + 6 * s1**5)
        tip = model.arm.forward_kinematics(m.theta)
        tips.append(tip)
        err.append(np.linalg.norm(tip - model.arm.forward_kinematics(y1)))
    return np.array(tips), float(np.mean(err))


def test_halving_the_internal_step_converges(model):
    """Halving the internal step (0.1 ms -> 0.05 ms) changes the 1 s closed-loop tip path by
    < 1% of its mean tracking error. The encoder is made very fine here: with 65,536 counts
    the quantised feedback makes the path sensitive to any perturbation at the level of a
    fraction of a count (about 6 µm at the tip), which no step size removes; with the real
    encoder the mean tracking error itself changes by < 1%."""
    theta0 = model.path.joint([0.3 * model.path.length])[0]
    fine = {"encoder__counts_per_rev": 2**40}
    a, err_a = _track(model, theta0, with_changes(model, plant__substeps=1, **fine))
    b, _ = _track(model, theta0, with_changes(model, plant__substeps=2, **fine))
    assert 5e-5 < err_a < 2e-3  # a real tracking error (m)
    assert np.linalg.norm(a - b, axis=1).max() < 0.01 * err_a
    _, err_1 = _track(model, theta0, with_changes(model, plant__substeps=1))
    _, err_2 = _track(model, theta0, with_changes(model, plant__substeps=2))
    assert abs(err_1 - err_2) < 0.01 * err_1


def test_non_finite_command_is_refused_and_the_last_valid_one_held(model, theta0):
    a = Plant(model, level="full", mode="velocity")
    b = Plant(model, level="full", mode="velocity")
    a.reset(theta0)
    b.reset(theta0)
    for c in ((0.2, -0.1), (0.3, 0.1)):
        ma, mb = a.step(c), b.step(c)
    ma = a.step((float("nan"), 0.0))
    ma = a.step((0.0, float("inf")))
    for _ in range(2):
        mb = b.step((0.3, 0.1))
    assert ma.refused == 2 and mb.refused == 0
    assert np.array_equal(ma.theta, mb.theta)
    with pytest.raises(InputError, match="command: expected two numbers"):
        a.step([1.0, 2.0, 3.0])
    with pytest.raises(InputError, match="theta"):
        a.reset([float("nan"), 0.0])


def test_no_command_is_a_zero_command(model, theta0):
    a, b = Plant(model, level="full", mode="torque"), Plant(model, level="full", mode="torque")
    a.reset(theta0)
    b.reset(theta0)
    b.step((0.5, -0.5))
    b.reset(theta0)
    for _ in range(5):
        ma, mb = a.step(None), b.step((0.0, 0.0))
    assert np.array_equal(ma.theta, mb.theta) and ma.refused == mb.refused == 0


def test_saturation_is_reported(model, theta0):
    p = Plant(model, level="full", mode="torque")
    p.reset(theta0)
    m = p.step((50.0, 3.0))
    assert m.saturated.tolist() == [True, False]
    assert m.torque[0] <= model.config.motor.peak_torque[0]


@pytest.mark.parametrize("mode", ["pd", "preshape-friction"])
def test_saturated_closed_loop_never_exceeds_the_rated_peak_torque(model, mode):
    """A ±30 N m plan through the PD on the full plant: the motors saturate for most of the
    motion, and the torque of each period stays within the rated peak."""
    sim = simulate(model, mode=mode, torque_limit=30.0, settle_time=0.05)
    torque, sat = sim.run.torque, sim.run.saturated
    peak = np.array(model.config.motor.peak_torque)
    assert sat.mean() > 0.3
    assert np.all(np.abs(torque) <= peak)
    assert np.abs(torque).max() > 0.999 * peak.min()


@pytest.mark.parametrize("key,value,field", [
    ("motor__resistance", [-3.0, 3.0], r"motor.resistance\[0\]"),
    ("motor__inductance", [3e-3, 0.0], r"motor.inductance\[1\]"),
    ("encoder__counts_per_rev", 0, "encoder.counts_per_rev"),
    ("driver__pwm_frequency", 12345.0, "driver.pwm_frequency"),
])
def test_invalid_parameters_name_the_field(model, key, value, field):
    with pytest.raises(ConfigError, match=field):
        Plant(model, with_changes(model, **{key: value}), level="full")


def test_invalid_inertia_and_level_name_the_field(model):
    d = to_dict(model.config)
    d["arm"]["links"][2]["inertia"] = -0.1
    with pytest.raises(ConfigError, match=r"arm.links\[2\].inertia"):
        config_from_dict(d)
    with pytest.raises(ConfigError, match="plant.level"):
        Plant(model, level="exact")
