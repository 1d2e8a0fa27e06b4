"""Offline closed loop: matches the closed-form linear loop, is deterministic, and on the real
plant levels the preshaper does what the physics says it should."""

from dataclasses import replace

import numpy as np
import pytest
from linear_loop_plant import LinearPlant, along_path, bang_bang, closed_form_loop

from toc_ros.core.config import EncoderConfig, PreshaperConfig
from toc_ros.core.control.controller import PDController, PDGains
from toc_ros.core.control.preshaper import DriverGains, Preshaper
from toc_ros.core.errors import ConfigError
from toc_ros.core.model.model import build_model, load_model
from toc_ros.core.sim.metrics import evaluate
from toc_ros.core.sim.runner import run_closed_loop, simulate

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


def test_two_runs_on_the_full_plant_are_identical(model):
    traj = along_path(model, accel=4.0, fraction=0.3)
    a = simulate(model, "preshape-friction", "full", trajectory=traj, settle_time=0.05).run
    b = simulate(model, "preshape-friction", "full", trajectory=traj, settle_time=0.05).run
    for name in ("t", "theta", "theta_dot", "position", "velocity", "command", "torque", "saturated"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_preshaping_is_exact_on_the_ideal_plant_without_quantisation(fine_model):
    # the arm's own rigid-body model, torque = K_t i held over each period: what remains is the
    # sub-sample position defect at the switch (Δa T²/8 at most, about a micrometre at the tip)
    traj = along_path(fine_model, accel=4.0)
    sim = simulate(fine_model, "preshape", "ideal", trajectory=traj, settle_time=0.05)
    met = evaluate(fine_model, traj, sim.run, sim.reference)
    assert met["max_tracking_error_mm"] < 2e-3
    pd = simulate(fine_model, "pd", "ideal", trajectory=traj, settle_time=0.05)
    assert evaluate(fine_model, traj, pd.run)["mean_tracking_error_mm"] > 1.0  # the PD's lag: mm


def test_friction_compensation_reduces_the_error_on_the_friction_plant(model):
    traj = along_path(model, accel=3.0)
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
