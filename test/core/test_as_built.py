"""The arm as built: model error, the driver's computation delay, the base frame's mode and
the friction beyond the lines, each checked against its own physics."""

import math

import numpy as np
import pytest

from toc_ros.core.config import PLANT_EFFECTS, config_from_dict, to_dict, with_effects
from toc_ros.core.errors import ConfigError
from toc_ros.core.plant.as_built import BaseMode, CommandDelay, friction_drift, true_arm, true_friction
from toc_ros.core.plant.plant import Plant

T = 1e-3


def _config(model, **plant):
    d = to_dict(model.config)
    for key, value in plant.items():
        d["plant"][key].update(value)
    return config_from_dict(d)


def test_the_arm_as_built_is_the_nominal_one_times_one_plus_each_error(model):
    arm, err = model.config.arm, model.config.plant.model_error
    built = true_arm(arm, err)
    for nominal, real, em, ec, ei in zip(arm.links, built.links, err.link_mass, err.link_com,
                                         err.link_inertia):
        assert real.mass == pytest.approx(nominal.mass * (1 + em), rel=1e-15)
        assert real.com == pytest.approx(nominal.com * (1 + ec), rel=1e-15)
        assert real.inertia == pytest.approx(nominal.inertia * (1 + ei), rel=1e-15)
        assert real.length == nominal.length  # the geometry is measured, not identified
    assert built.payload_mass == pytest.approx(arm.payload_mass * (1 + err.payload_mass), rel=1e-15)
    assert true_arm(arm, with_effects(model.config, {"model_error": False}).plant.model_error) is arm
    # the plant integrates it: its kinetic energy at a given state is the built arm's
    p = Plant(model, level="full")
    th, w = model.path.joint([0.3])[0], np.array([1.0, -0.5])
    assert p.arm.kinetic_energy(th, w) != pytest.approx(model.arm.kinetic_energy(th, w), rel=1e-3)
    assert Plant(model, level="friction").arm is model.arm  # the other levels: the nominal arm


def test_the_driver_and_motors_as_built_carry_their_gain_errors(model):
    """The plant's driver multiplies by K_va (1 + e) and K_fv (1 + e); its motors' K_t is
    K_t (1 + e); the driver still converts torque commands with the nominal K_t it is set to."""
    errors = {"velocity_loop_gain": [0.05, -0.04], "velocity_feedback_gain": [0.1, -0.08],
              "torque_constant": [0.03, -0.02]}
    p = Plant(model, _config(model, model_error=errors), level="full", mode="velocity")
    drv, mot = model.config.driver, model.config.motor
    for got, nominal, key in ((p.driver.kva, drv.velocity_loop_gain, "velocity_loop_gain"),
                              (p.driver.kfv, drv.velocity_feedback_gain, "velocity_feedback_gain"),
                              ([m.K for m in p.motors], mot.torque_constant, "torque_constant")):
        assert list(got) == pytest.approx([v * (1 + e) for v, e in zip(nominal, errors[key])], rel=1e-15)
    assert tuple(p.driver.kt) == mot.torque_constant


def test_a_model_error_beyond_thirty_percent_is_refused_naming_the_field(model):
    d = to_dict(model.config)
    d["plant"]["model_error"]["link_mass"] = [3.0, 0.0, 0.0, 0.0]  # 300 %: a percentage
    with pytest.raises(ConfigError, match=r"plant\.model_error\.link_mass\[0\]: expected a number <= 0.3"):
        config_from_dict(d)


def test_the_computation_delay_shifts_the_torque_response_by_whole_periods(model):
    """From rest, a torque step: with a delay of k periods the motor torque is the undelayed
    series shifted by k periods (the arm is held by stiction meanwhile), exactly."""
    theta0 = model.path.joint([0.5 * model.path.length])[0]
    series = {}
    for k in (0, 3):
        c = _config(model, drive_dynamics={"computation_delay": k}, base={"enabled": False})
        p = Plant(model, c, level="full", mode="torque")
        p.reset(theta0)
        series[k] = np.array([p.step((6.0, -5.0)).torque for _ in range(60)])
    assert np.all(series[3][:3] == 0.0)
    np.testing.assert_allclose(series[3][3:], series[0][:-3], rtol=1e-12, atol=1e-12)
    d = CommandDelay(2)
    assert [d([float(i), 0.0])[0] for i in range(1, 5)] == [0.0, 0.0, 1.0, 2.0]


def test_the_base_mode_rings_at_its_frequency_and_damping_and_deflects_by_torque_over_stiffness():
    J, f, zeta = 10.0, 30.0, 0.02
    base = BaseMode(J, f, zeta, T)
    k = J * (2 * math.pi * f) ** 2
    for _ in range(20000):  # 20 s under a constant 12 N m: settles at -12/k
        base.step(12.0)
    assert base.angle == pytest.approx(-12.0 / k, rel=1e-6)
    angles = []
    for _ in range(2000):  # released: free decay
        base.step(0.0)
        angles.append(base.angle)
    a = np.array(angles)
    peaks = [i for i in range(1, len(a) - 1) if a[i - 1] < a[i] >= a[i + 1]]
    wd = 2 * math.pi * f * math.sqrt(1 - zeta**2)  # damped frequency, rad/s
    period = np.diff(peaks).mean() * T
    assert period == pytest.approx(2 * math.pi / wd, rel=2e-3)  # peaks on a 1 ms grid of a 33 ms period
    decrement = math.log(a[peaks[0]] / a[peaks[10]]) / 10
    assert decrement == pytest.approx(2 * math.pi * zeta / math.sqrt(1 - zeta**2), rel=0.02)


def test_the_encoders_measure_the_rotors_against_the_flexing_base(model):
    """Torque commands below break-away: the rotors stay exactly where they are, the base
    deflects by -(tau1 + tau2)/k, and the driver's count-difference velocity sees the base's
    rate with the opposite sign."""
    theta0 = model.path.joint([0.5 * model.path.length])[0]
    c = _config(model, drive_dynamics={"enabled": False}, base={"inertia": 1.0, "frequency": 5.0,
                                                                           "damping_ratio": 0.2})
    p = Plant(model, c, level="full", mode="torque")
    p.reset(theta0)
    rates = []
    for _ in range(3000):
        m = p.step((1.0, 0.8))
        rates.append((m.velocity.copy(), p.base.rate))
    assert np.array_equal(m.theta, theta0) and np.all(m.theta_dot == 0.0)
    k = p.base.stiffness
    tau = m.torque.sum()
    assert m.base == pytest.approx(-tau / k, rel=1e-3)  # settled (5 Hz, ζ = 0.2: 3 s is 19 time constants)
    assert m.base < -10 * p.encoder.native_step  # many native counts
    v, rate = np.array([r[0] for r in rates[:300]]), np.array([r[1] for r in rates[:300]])
    # count differences over 1 ms of a ~50 µrad swing: within two counts per ms of -rate
    assert np.abs(v[:, 0] + rate).max() < 2 * p.encoder.native_step / T


def test_the_drift_is_seeded_and_spreads_as_configured(model):
    s = model.config.plant.friction_structure
    assert friction_drift(s, 7) == friction_drift(s, 7) != friction_drift(s, 8)
    draws = np.array([friction_drift(s, seed) for seed in range(2000)])
    # 4000 draws: the sample mean within 4 standard errors, the spread within 5 %
    assert abs(draws.mean() - 1.0) < 4 * s.drift / math.sqrt(draws.size)
    assert draws.std() == pytest.approx(s.drift, rel=0.05)
    off = with_effects(model.config, {"friction_structure": False}).plant
    assert friction_drift(off.friction_structure, 7) == (1.0, 1.0)


def test_the_true_friction_scales_by_the_drift_and_loses_its_dip_without_the_structure(model):
    pc = model.config.plant
    drift = friction_drift(pc.friction_structure, 3)
    real = true_friction(pc.friction, pc.friction_structure, 3)
    for nominal, joint, f in zip(pc.friction, real, drift):
        for side in ("positive", "negative"):
            a, b = getattr(nominal, side), getattr(joint, side)
            assert (b.breakaway, b.coulomb, b.viscous) == pytest.approx((a.breakaway * f, a.coulomb * f,
                                                                          a.viscous * f), rel=1e-15)
    plain = true_friction(pc.friction, with_effects(model.config, {"friction_structure": False})
                          .plant.friction_structure, 3)
    for nominal, joint in zip(pc.friction, plain):
        assert joint.positive.breakaway == joint.positive.coulomb == nominal.positive.coulomb


def test_the_ripple_is_friction_work_in_the_energy_balance(model):
    """Both joints driven back and forth at constant torque amplitude: the electrical input
    equals copper + magnetic + friction work (the ripple's included) + kinetic energy; the
    ripple's share is checked to matter at the bound."""
    theta0 = model.path.joint([0.5 * model.path.length])[0]
    c = _config(model, friction_structure={"ripple": [0.6, 0.5]})
    p = Plant(model, c, level="full", mode="torque")
    p.reset(theta0)
    for k in range(800):
        m = p.step((5.0 if (k // 250) % 2 == 0 else -5.0, -4.0 if (k // 150) % 2 == 0 else 4.0))
    e = p.energy()
    d_ke = p.arm.kinetic_energy(m.theta, m.theta_dot) - p.arm.kinetic_energy(theta0, [0, 0])
    balance = e["electrical_in"] - (e["copper"] + e["magnetic"] + e["friction_work"] + d_ke)
    assert abs(balance) < 1e-3 * e["electrical_in"]
    assert abs(p.ripple_work) > 10 * abs(balance)


@pytest.mark.parametrize("effect", PLANT_EFFECTS)
def test_each_effect_switched_off_alone_changes_the_full_plant_and_not_the_others(model, effect):
    """A torque square wave on the full plant: switching one effect off changes the run;
    the ideal and friction levels ignore the effects."""
    theta0 = model.path.joint([0.5 * model.path.length])[0]

    def run(config, level="full"):
        p = Plant(model, config, level=level, mode="torque")
        p.reset(theta0)
        return np.array([p.step((8.0 if (k // 60) % 2 == 0 else -8.0, 6.0)).position for k in range(240)])

    off = with_effects(model.config, {effect: False})
    assert not np.array_equal(run(model.config), run(off))
    for level in ("ideal", "friction"):
        assert np.array_equal(run(model.config, level), run(off, level))
