"""A serial arm on direct drives (config/ur5_direct.yaml): the five-bar's driver, current drive,
motor and encoder on each joint, composed with the rigid body; against the geared servo's plant,
the energy balance, the encoders' resolution and the config's checks."""

from dataclasses import replace

import numpy as np
import pytest

from toc_ros.core.config import build, read_config_file
from toc_ros.core.errors import ConfigError
from toc_ros.core.model.model import load_model
from toc_ros.core.model.serial_model import with_config
from toc_ros.core.plant.direct_drive import drive_period, encoder_period
from toc_ros.core.plant.serial_plant import SerialPlant
from toc_ros.core.robot_config import SerialPlantConfig, robot_config_path
from toc_ros.core.sim.serial_runner import simulate_serial

T = 1e-3


@pytest.fixture(scope="module")
def arm():
    return load_model(robot="ur5_direct")


def start(model):
    return np.array(model.config.path.waypoints[0], float)


def commands(model, periods=300):
    """Gravity at the start plus a sine on every joint, within every drive's limit."""
    g = np.asarray(model.arm.gravity_torque(start(model)), float).ravel()
    swing = np.array([60.0, -80.0, 40.0, 10.0, -8.0, 5.0])
    return [g + swing * np.sin(2 * np.pi * k / 150) for k in range(periods)]


def test_ideal_direct_drive_moves_the_arm_as_the_geared_servo_without_gear(arm):
    """At the ideal and friction levels the motor torque is K_t (T / K_t) = T: the arm's motion equals
    the geared servo's with gear ratio 1, the same rotor inertia and friction, to rounding."""
    cfg = arm.config.plant
    geared = replace(cfg, drive="geared", direct_drive=None, encoder_counts=65536)
    for level in ("ideal", "friction"):
        a, b = SerialPlant.from_model(arm, level), SerialPlant.from_model(arm, level, config=geared)
        a.reset(start(arm))
        b.reset(start(arm))
        for c in commands(arm, 200):
            ma, mb = a.step(c), b.step(c)
        np.testing.assert_allclose(ma.theta, mb.theta, rtol=0, atol=1e-12)
        np.testing.assert_allclose(ma.theta_dot, mb.theta_dot, rtol=0, atol=1e-11)
        np.testing.assert_allclose(ma.torque, mb.torque, rtol=1e-13, atol=1e-12)
        assert np.abs(ma.theta - start(arm)).max() > 0.05  # it moved


def test_full_level_energy_balance(arm):
    """Electrical energy in = copper loss + the windings' magnetic energy + the motors' work on the
    arm. The drive's work is along the rotor's path predicted over each period (θ + ω t + a t²/2),
    the arm's along its integrated path: 1e-3 of the work bounds their difference; and the
    friction's work (motor work - mechanical energy gained) is a loss."""
    p = SerialPlant.from_model(arm, "full")
    p.reset(start(arm))
    e0 = p.mechanical_energy()
    for c in commands(arm):
        p.step(c)
    d = p.drives
    balance = d.energy_in - d.copper - d.magnetic_energy() - p.motor_work
    assert abs(balance) < 1e-3 * abs(p.motor_work)
    assert d.copper > 0 and abs(p.motor_work) > 1.0
    assert p.motor_work - (p.mechanical_energy() - e0) > 0.1


def test_full_level_torque_follows_the_command_at_rest(arm):
    """Locked at rest, after the current loop has settled (20 ms, five winding time constants),
    each period's mean torque is the command within the amplifier's asymmetry, the flux
    harmonic's share and the motor's torque-constant error as built (config: |a| <= 0.02,
    k5 <= 0.04, 1 %)."""
    p = SerialPlant.from_model(arm, "full")
    d = p.drives
    dd = arm.config.plant.direct_drive
    q = start(arm)
    d.reset(q, np.zeros(6))
    cmd = np.array([120.0, -100.0, 60.0, 25.0, -20.0, 10.0])
    for _ in range(20):
        _, mean, saturated, clipped = d.period(cmd, q, np.zeros(6), np.zeros(6))
    share = np.abs(dd.current_gain_asymmetry) + np.array(dd.flux_harmonic) + \
        np.abs(arm.config.plant.as_built.torque_constant)
    assert np.all(np.abs(mean / cmd - 1.0) <= share)
    assert not saturated.any() and not clipped.any()


def test_the_computation_delay_holds_the_first_command_back_one_period(arm):
    """With computation_delay 1 the driver's current command of period k acts in period k + 1: from
    rest the first period's torque is zero (the delay's ring starts empty), and the torques that
    follow are those of the run without the delay one period later, within 1 % (the arm moves a
    little during the delayed run's first period)."""
    cmd = np.array([100.0, -80.0, 40.0, 10.0, -8.0, 5.0])
    built = arm.config.plant.as_built
    out = {}
    for delay in (1, 0):
        cfg = replace(arm.config.plant, as_built=replace(built, computation_delay=delay))
        p = SerialPlant.from_model(arm, "full", config=cfg)
        p.reset(start(arm))
        out[delay] = [p.step(cmd).torque for _ in range(4)]
    np.testing.assert_array_equal(out[1][0], 0.0)
    np.testing.assert_allclose(out[1][1:], out[0][:3], rtol=1e-2)
    assert np.all(np.abs(out[0][0]) > 0.5 * np.abs(cmd))  # the current loop's rise in the first period


def test_the_arm_as_built_has_the_configured_body_errors(arm):
    """The full level integrates the URDF's bodies times (1 + error) (mass, lever, rotational
    inertia), the nominal model stays as it is; below full the plant is nominal."""
    built = arm.config.plant.as_built
    nominal, plant = arm.arm.model, SerialPlant.from_model(arm, "full").model
    for j in range(1, 7):
        a, b = nominal.inertias[j], plant.inertias[j]
        assert b.mass == pytest.approx(a.mass * (1 + built.link_mass[j - 1]), rel=1e-15)
        np.testing.assert_allclose(b.lever, a.lever * (1 + built.link_com[j - 1]), rtol=1e-15, atol=0)
        np.testing.assert_allclose(b.inertia, a.inertia * (1 + built.link_inertia[j - 1]), rtol=1e-15,
                                   atol=1e-18)
    friction = SerialPlant.from_model(arm, "friction").model
    assert all(friction.inertias[j].mass == nominal.inertias[j].mass for j in range(1, 7))


def test_driver_limits_the_torque_command_at_the_peak(arm):
    """A command beyond the rated peak is clamped by the driver (K_t x current limit) and flagged."""
    p = SerialPlant.from_model(arm, "ideal")
    p.reset(start(arm))
    peak = np.array(arm.config.plant.direct_drive.peak_torque)
    m = p.step(3.0 * peak * np.array([1, -1, 1, -1, 1, -1]))
    np.testing.assert_allclose(np.abs(m.torque), peak, rtol=1e-12)
    assert m.saturated.all()


def test_encoders_read_the_host_counts_and_the_native_velocity(arm):
    """The host reads multiples of 2π / (counts / divider); the velocity is the native count
    difference over the period (resolution 2π / counts / T)."""
    p = SerialPlant.from_model(arm, "friction")
    dd = arm.config.plant.direct_drive
    host, native = 2 * np.pi / (dd.counts_per_rev / dd.divider), 2 * np.pi / dd.counts_per_rev
    p.reset(start(arm))
    for c in commands(arm, 50):
        m = p.step(c)
    np.testing.assert_allclose(m.position / host, np.round(m.position / host), atol=1e-6)
    assert np.all(np.abs(m.position - m.theta) <= 0.5 * host * (1 + 1e-9))
    steps = m.velocity * T / native
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-6)


def test_drive_kernels_compiled_equal_their_python_form(arm):
    """The period's kernels (numba) and the same source run by Python, on the full level's state
    after some periods: equal within 1e-12 relative (numba's mean sums in order, numpy's
    pairwise: the last bit may differ)."""
    p = SerialPlant.from_model(arm, "full")
    p.reset(start(arm))
    for c in commands(arm, 30):
        p.step(c)
    d = p.drives
    cmd = np.array([150.0, -90.0, 30.0, 12.0, -8.0, 4.0])
    assert d.queue.shape == (1, 6)  # the config's computation delay
    a, b = ((cmd, d.driver.params, d.driver.estimate.copy(), True, d.params, d.state.copy(), d.queue.copy(),
             d.head.copy(), p.q, p.v, p.acc, d.t_pwm, d.n_pwm, d.motor_steps, np.zeros_like(d.rows),
             np.zeros((2, 6)), np.zeros(6), np.zeros(6, bool), np.zeros(6, bool)) for _ in range(2))
    np.testing.assert_allclose(drive_period(*a), drive_period.py_func(*b), rtol=1e-12)
    for x, y in zip(a, b):
        np.testing.assert_allclose(x, y, rtol=1e-12, atol=1e-12)
    est_a, est_b = d.driver.estimate.copy(), d.driver.estimate.copy()
    q = p.q + 1e-3
    compiled = encoder_period(q, est_a, 1e-5, 1e-4, T, 1.0)
    python = encoder_period.py_func(q, est_b, 1e-5, 1e-4, T, 1.0)
    for x, y in zip(compiled, python):
        np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(est_a, est_b)


def test_preshaping_beats_pd_on_the_full_direct_drive_plant(arm):
    """The UR5 on direct drives at the full level (motor electrics the preshaper does not model):
    preshape-friction tracks at least 3x closer than the plain PD loop (measured 8.4 vs 30.6 mrad
    mean)."""
    shaped = simulate_serial(arm, "preshape-friction", "full").meta["joint_metrics"]
    pd = simulate_serial(arm, "pd", "full").meta["joint_metrics"]
    assert 3 * shaped["mean_tracking_error_rad"] < pd["mean_tracking_error_rad"]


@pytest.mark.parametrize("change, field", [
    ({"drive": "direct", "direct_drive": None}, "plant.direct_drive"),
    ({"gear_ratio": [2.0, 1, 1, 1, 1, 1]}, "plant.gear_ratio"),
    ({"torque_limit": [200.0] * 6}, "plant.torque_limit"),
    ({"drive": "geared", "direct_drive": None, "level": "full"}, "plant.level"),
    ({"drive": "wheels"}, "plant.drive"),
])
def test_bad_plant_config_names_the_field(change, field):
    plant = read_config_file(robot_config_path("ur5_direct"))["plant"]
    plant.update(change)
    if plant["direct_drive"] is None:
        del plant["direct_drive"]
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        build(SerialPlantConfig, plant, "plant")


@pytest.mark.parametrize("frequency, why", [(12500.0, "a whole number of PWM periods per control period"),
                                             (15000.0, "a whole number per internal step")])
def test_a_pwm_frequency_that_does_not_fit_the_periods_names_it(arm, frequency, why):
    """12.5 PWM periods per 1 ms period, or 15 of them over two RK4 steps: refused at the full level."""
    cfg = arm.config.plant
    plant = replace(cfg, direct_drive=replace(cfg.direct_drive, pwm_frequency=frequency))
    with pytest.raises(ConfigError, match=r"plant\.direct_drive\.pwm_frequency: .*" + why):
        SerialPlant.from_model(arm, "full", config=plant)
    SerialPlant.from_model(arm, "friction", config=plant)  # (below full the PWM is not simulated)


def test_a_per_joint_list_of_the_wrong_length_names_it(arm):
    cfg = arm.config
    dd = replace(cfg.plant.direct_drive, resistance=(2.5, 2.5))
    with pytest.raises(ConfigError, match=r"plant\.direct_drive\.resistance: expected 6 values"):
        with_config(arm, replace(cfg, plant=replace(cfg.plant, direct_drive=dd, torque_limit=None)))
