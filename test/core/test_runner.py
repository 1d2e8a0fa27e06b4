"""Offline closed loop: matches the closed-form linear loop and a plain tick loop, is
deterministic, plans through `nominal_plan`, and on the real plant levels the preshaper does
what the physics says it should."""

from dataclasses import replace

import numpy as np
import pytest
from linear_loop_plant import LinearPlant, along_path, bang_bang, closed_form_loop

from toc_ros.core.config import EncoderConfig, PreshaperConfig
from toc_ros.core.control.controller import PDController, PDGains
from toc_ros.core.control.preshaper import DriverGains, Preshaper
from toc_ros.core.errors import ConfigError
from toc_ros.core.model.model import build_model, load_model
from toc_ros.core.plant.plant import Plant
from toc_ros.core.sim.metrics import evaluate
from toc_ros.core.sim.runner import make_controller, make_preshaper, nominal_plan, run_closed_loop, simulate

T = 1e-3


@pytest.fixture(scope="module")
def model():
    return load_model()


@pytest.fixture(scope="module")
def fine_model(model):
    """Encoders fine enough that quantisation is below rounding."""
    return build_model(replace(model.config, encoder=EncoderConfig(counts_per_rev=2**50, divider=1)))


def test_runner_matches_the_closed_form_loop():
    J, kp, kv = (1.2, 1.1), (450.0, 300.0), (3.8, 2.5)
    traj = bang_bang(100)
    gains = PDGains(kp, kv, [np.inf, np.inf])
    off = PreshaperConfig(friction_compensation=False, feedforward=False, invert_controller=False)
    ref = Preshaper(off, DriverGains([2.0, 2.0], [1.0, 1.0], [10.0, 10.0]), gains, T).shape(traj, 0.1)
    run = run_closed_loop(None, traj, ref, LinearPlant(J, T), PDController(gains, T))
    for j in range(2):
        theta, u = closed_form_loop(ref.y[:, j], ref.theta_d[0, j], J[j], kp[j], kv[j], T)
        np.testing.assert_allclose(run.theta[:-1, j], theta[:-1], rtol=0, atol=1e-11)
        np.testing.assert_allclose(run.command[:, j], u, rtol=0, atol=1e-9)
    assert run.t[-1] == pytest.approx(len(ref) * T)


def plain_loop(reference, plant, controller, settle_ticks):
    """The loop written out: reset both, then per tick update on the encoder position and step;
    y held at its last sample while settling."""
    m = plant.reset(reference.theta_d[0])
    controller.reset()
    states, commands, saturated = [m], [], []
    for k in range(len(reference) + settle_ticks):
        u = np.array(controller.update(reference.y[min(k, len(reference) - 1)], m.position))
        m = plant.step(u)
        commands.append(u)
        saturated.append(np.asarray(m.saturated, bool) | controller.saturated)
        states.append(m)
    return states, np.array(commands), np.array(saturated)


@pytest.mark.parametrize("level", ["ideal", "full"])
def test_runner_ticks_exactly_as_a_plain_loop(model, level):
    traj = along_path(model, accel=4.0, fraction=0.1)
    ref = make_preshaper(model, "preshape-friction").shape(traj)
    run = run_closed_loop(model, traj, ref, Plant(model, model.config, level), make_controller(model),
                          settle_time=0.02)
    plant = Plant(model, model.config, level)
    states, commands, saturated = plain_loop(ref, plant, make_controller(model), 20)
    assert len(run.command) == len(ref) + 20
    assert np.array_equal(run.command, commands)
    assert np.array_equal(run.saturated, saturated)
    for name in ("t", "theta", "theta_dot", "position", "velocity"):
        assert np.array_equal(getattr(run, name), np.array([getattr(m, name) for m in states])), name
    assert np.array_equal(run.torque, np.array([m.torque for m in states[1:]]))
    assert np.array_equal(run.reference[len(ref):], np.repeat(ref.y[-1:], 21, axis=0))


def test_two_runs_on_the_full_plant_are_identical(model):
    traj = along_path(model, accel=4.0, fraction=0.3)
    a = simulate(model, "preshape-friction", "full", trajectory=traj, settle_time=0.05).run
    b = simulate(model, "preshape-friction", "full", trajectory=traj, settle_time=0.05).run
    for name in ("t", "theta", "theta_dot", "position", "velocity", "command", "torque", "saturated"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_preshaping_is_exact_on_the_ideal_plant_without_quantisation(fine_model):
    # the arm's own rigid-body model, torque = K_t i held over each period: what remains is the
    # sub-sample position defect at the switch (Δa T²/8 at most, about a micrometre at the tip).
    # The first 30 % of the path, before its tight bend: a constant tip acceleration through
    # the bend would need several times the rated torque, and a saturated driver is not inverted
    traj = along_path(fine_model, accel=4.0, fraction=0.3)
    sim = simulate(fine_model, "preshape", "ideal", trajectory=traj, settle_time=0.05)
    met = evaluate(fine_model, traj, sim.run, sim.reference)
    assert met["max_tracking_error_mm"] < 2e-3
    pd = simulate(fine_model, "pd", "ideal", trajectory=traj, settle_time=0.05)
    assert evaluate(fine_model, traj, pd.run)["mean_tracking_error_mm"] > 1.0  # the PD's lag: mm


def test_friction_compensation_reduces_the_error_on_the_friction_plant(model):
    traj = along_path(model, accel=3.0, fraction=0.3)  # within the ratings (see above)
    err = {}
    for mode in ("preshape", "preshape-friction"):
        sim = simulate(model, mode, "friction", trajectory=traj, settle_time=0.05)
        err[mode] = evaluate(model, traj, sim.run, sim.reference)["mean_tracking_error_mm"]
    # the plant's true friction is the compensated model: only sampling and quantisation remain
    assert err["preshape-friction"] < 0.1 * err["preshape"]


def test_mismatched_periods_are_refused(model):
    traj = bang_bang(50)
    gains = PDGains((450.0, 450.0), (3.8, 3.8), [np.inf, np.inf])
    ref = Preshaper(PreshaperConfig(), DriverGains([2.0, 2.0], [1.0, 1.0], [10.0, 10.0]), gains,
                    T).shape(traj)
    with pytest.raises(ConfigError, match="plant period 0.002 s differs"):
        run_closed_loop(None, traj, ref, LinearPlant(period=2e-3), PDController(gains, T))


def test_nominal_plan_trapezoid_keeps_the_optimal_time_and_refuses_bad_input(model):
    opt = nominal_plan(model)
    trap = nominal_plan(model, "trapezoid", trapezoid_accel=8.0)
    # the equivalent trapezoid ends within a sample of the optimal time
    assert trap.optimal_time == opt.optimal_time
    assert abs(trap.trajectory.duration - opt.trajectory.duration) <= 1e-3
    assert trap.trajectory.meta["trapezoid"]["accel_m_s2"] == 8.0
    slow = nominal_plan(model, "trapezoid", motion_time=2.0)
    assert slow.trajectory.duration == pytest.approx(2.0, abs=1e-3)
    with pytest.raises(ConfigError, match="only the trapezoid mode takes a motion time"):
        nominal_plan(model, motion_time=2.0)
    with pytest.raises(ConfigError, match="profile: expected one of optimal, trapezoid"):
        nominal_plan(model, "bang-bang")
    with pytest.raises(ConfigError, match="torque_limit: expected a positive torque"):
        nominal_plan(model, torque_limit=0.0)


def test_friction_aware_plan_needs_friction_lines(model):
    bare = build_model(replace(model.config, friction=None))
    with pytest.raises(ConfigError, match="friction_aware: no friction model"):
        nominal_plan(bare, friction_aware=True)
    with pytest.raises(ConfigError, match="friction_aware: no friction model"):
        simulate(bare, "preshape", "ideal", plan_friction=True)
    aware = nominal_plan(model, friction_aware=True)
    rigid = nominal_plan(model)
    # friction eats into the limits: the friction-aware motion is slower
    assert aware.friction is not None and rigid.friction is None
    assert aware.optimal_time > rigid.optimal_time
    tau = aware.trajectory.torque  # u_d + T_f: the inverse dynamics of the samples, within 1e-3
    assert np.abs(tau).max() <= 10.0 * (1 + 1e-3)
