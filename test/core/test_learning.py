"""Iterative learning: the law's inverse against the closed loop computed in closed form, its
convergence on a linear plant whose inertia the model gets wrong, and on the arm as built; the
repetitions' return and friction drift; the correction as a file."""

import math
from dataclasses import replace

import numpy as np
import pytest
from linear_loop_plant import LinearPlant, bang_bang, closed_form_loop

from toc_ros.core.config import LearningConfig, PreshaperConfig
from toc_ros.core.control.controller import PDController, PDGains
from toc_ros.core.control.learning import LearningLaw, load_correction, save_correction
from toc_ros.core.control.preshaper import DriverGains, Preshaper
from toc_ros.core.control.supervisor import ControllerSettings
from toc_ros.core.errors import InputError
from toc_ros.core.model.model import reversed_model
from toc_ros.core.plant.as_built import friction_drift
from toc_ros.core.sim.repeat import repeat
from toc_ros.core.sim.runner import run_closed_loop

T = 1e-3
J = (1.2, 1.1)
KP, KV = (450.0, 300.0), (3.8, 2.5)
KVA, KFV, KT = 2.0, 1.0, 10.0


def linear_law(gain=1.0, q_cutoff=150.0, start_ramp=0.0, n=None):
    gains = PDGains(KP, KV, [np.inf, np.inf])
    driver = DriverGains([KVA] * 2, [KFV] * 2, [KT] * 2)
    shaper = Preshaper(PreshaperConfig(friction_compensation=False), driver, gains, T)
    mass = np.broadcast_to(np.diag(J), (n, 2, 2))
    return LearningLaw(LearningConfig(gain=gain, q_cutoff=q_cutoff, start_ramp=start_ramp), shaper, mass), \
        shaper, gains


def test_the_inverse_shifts_the_closed_loop_by_the_deviation():
    """Fed y + L(δ), the closed loop (closed form, the plant being the model) moves by δ."""
    traj = bang_bang(100)
    _, shaper, gains = linear_law(n=1)
    ref = shaper.shape(traj, settle_time=0.3)
    law, _, _ = linear_law(n=len(ref))
    t = ref.t
    delta = np.stack([4e-5 * np.exp(-((t - 0.2) / 0.04) ** 2),
                      -3e-5 * np.exp(-((t - 0.3) / 0.05) ** 2)], axis=1)
    y = ref.y + law.inverse(delta)
    for j in range(2):
        theta, _ = closed_form_loop(y[:, j], ref.theta_d[0, j], J[j], gains.kp[j], gains.kv[j], T, "velocity",
                                    KVA, KFV, KT)
        moved = theta[:-1] - ref.theta_d[:, j]
        # central differences of a 40-50 ms bump: truncation ~ (T / width)² / 12, far below 1 %
        assert np.abs(moved - delta[:, j]).max() < 0.01 * np.abs(delta[:, j]).max()


def run_repetitions(law, shaper, gains, traj, inertia, repetitions):
    ref = shaper.shape(traj, settle_time=0.3)
    c = np.zeros_like(ref.y)
    errors = []
    for _ in range(repetitions):
        r = replace(ref, y=ref.y + c)
        plant = LinearPlant(inertia, T, "velocity", (KVA,) * 2, (KFV,) * 2, (KT,) * 2)
        run = run_closed_loop(None, traj, r, plant, PDController(gains, T))
        e = ref.theta_d - run.position[:len(ref)]
        errors.append(np.abs(e).max())
        c = law.update(c, e)
    return np.array(errors)


def test_learning_converges_on_a_plant_heavier_than_the_model():
    """True inertia 1.25 × the model's: the inverse asks for 1/1.25 of the torque a deviation
    needs, so each repetition leaves about 1 − 1/1.25 = 0.2 of the error where the inertia
    dominates; three updates: 0.2³ ≈ 0.008, asserted with margin at 0.05."""
    traj = bang_bang(150.5)  # switches between samples: an error of every frequency
    n = len(traj.t) + 300
    law, shaper, gains = linear_law(gain=1.0, n=n)
    errors = run_repetitions(law, shaper, gains, traj, tuple(1.25 * j for j in J), 4)
    assert errors[0] > 1e-5  # the model error shows (rad)
    assert errors[3] < 0.05 * errors[0]
    # half the gain: slower (each step at most 1 − 0.5 · 0.8 = 0.6 where the inertia dominates), monotone
    half, _, _ = linear_law(gain=0.5, n=n)
    slow = run_repetitions(half, shaper, gains, traj, tuple(1.25 * j for j in J), 5)
    assert np.all(np.diff(slow) < 0)
    assert slow[3] > errors[3]


def test_the_correction_starts_at_zero_and_an_initial_offset_does_not_accumulate():
    law, _, _ = linear_law(start_ramp=0.01, n=400)
    offset = np.full((400, 2), 3e-5)  # the arm started 30 µrad off and stuck there
    offset[15:] = 0.0
    c = np.zeros((400, 2))
    for _ in range(200):
        c = law.update(c, offset)
    assert np.all(c[0] == 0.0)
    # where the ramp holds the update below 1 the correction settles at a bounded value,
    # not 200 times the offset
    assert np.abs(c[:5]).max() < 10 * 3e-5


def test_bad_settings_and_errors_are_refused():
    with pytest.raises(InputError, match="q_cutoff"):
        linear_law(q_cutoff=600.0, n=100)
    law, _, _ = linear_law(n=100)
    with pytest.raises(InputError, match="expected 100 samples"):
        law.update(np.zeros((100, 2)), np.zeros((99, 2)))
    bad = np.zeros((100, 2))
    bad[50, 1] = np.nan
    with pytest.raises(InputError, match="non-finite"):
        law.update(np.zeros((100, 2)), bad)


def test_the_correction_file_round_trips_and_bad_files_are_named(tmp_path):
    t = np.arange(5) * T
    c = np.random.default_rng(1).normal(0, 1e-5, (5, 2))
    path = tmp_path / "c.csv"
    save_correction(path, t, c, ("joint1", "joint2"))
    np.testing.assert_array_equal(load_correction(path, ("joint1", "joint2"), 5), c)
    with pytest.raises(InputError, match="c.csv.*6"):
        load_correction(path, ("joint1", "joint2"), 6)
    with pytest.raises(InputError, match="header"):
        load_correction(path, ("a", "b"))
    with pytest.raises(InputError, match="cannot read"):
        load_correction(tmp_path / "missing.csv", ("joint1", "joint2"))


def test_the_preshaper_adds_the_correction_and_refuses_a_wrong_shape():
    traj = bang_bang(100)
    _, shaper, _ = linear_law(n=10)
    ref = shaper.shape(traj, 0.1)
    c = np.full_like(ref.y, 1e-5)
    np.testing.assert_array_equal(shaper.shape(traj, 0.1, correction=c).y, ref.y + c)
    with pytest.raises(InputError, match="correction"):
        shaper.shape(traj, 0.1, correction=c[:-1])


def test_the_friction_drift_is_an_ar1_process_over_the_trials(model):
    s = model.config.plant.friction_structure
    rho = s.drift_correlation
    draws = np.array([[friction_drift(s, seed, trial) for trial in (0, 5, 6)] for seed in range(2000)])
    z = (draws - 1.0) / s.drift  # (seeds, 3 trials, 2 joints)
    assert friction_drift(s, 7, 0) == friction_drift(s, 7)
    # 4000 pairs: the correlation's standard error is (1 − ρ²)/√n ≈ 0.003
    r = np.corrcoef(z[:, 1].ravel(), z[:, 2].ravel())[0, 1]
    assert abs(r - rho) < 0.02
    assert z[:, 2].std() == pytest.approx(1.0, rel=0.05)  # stationary: the spread of every trial
    r0 = np.corrcoef(z[:, 0].ravel(), z[:, 2].ravel())[0, 1]
    assert abs(r0 - rho**6) < 0.05
    with pytest.raises(InputError, match="trial"):
        friction_drift(s, 7, -1)


def test_the_reversed_model_is_the_same_curve_backwards(model):
    back = reversed_model(model)
    assert back.path.length == pytest.approx(model.path.length, rel=1e-12)
    s = np.linspace(0.0, model.path.length, 41)
    np.testing.assert_allclose(back.path.joint(model.path.length - s), model.path.joint(s), atol=1e-9)


@pytest.fixture(scope="module")
def learned(model):
    return repeat(model, 4)


def test_learning_on_the_arm_as_built_cuts_the_error_within_four_repetitions(learned):
    """With gain 0.5 each repetition halves what the model predicts (the arm as built differs
    by a few per cent), so after three updates at most (0.5 + a few %)³ ≈ 0.15 of the first
    repetition's error remains; asserted at 0.2."""
    track = [r.metrics["mean_tracking_error_mm"] for r in learned.repetitions]
    assert track[0] > 0.1  # the fixed preshaper's error on the arm as built (mm)
    assert track[3] < 0.2 * track[0]
    assert all(b < a for a, b in zip(track, track[1:]))


def test_each_return_brings_the_arm_back_to_the_start(learned):
    """Within the controller's start tolerance (ControllerSettings, 5 mrad) by far: the return
    is preshaped like the motion, whose final error is micrometres."""
    tol = ControllerSettings().start_tolerance
    for rep in learned.repetitions:
        assert np.abs(rep.return_metrics["final_position_error_rad"]).max() < 0.02 * tol


def test_without_learning_the_repetitions_repeat_the_first(model):
    """No learning: the same motion from rest at the start; the friction drift differs by
    drift · sqrt(2 (1 − ρ)) ≈ 0.9 % between repetitions, which moves the error by far less
    than 10 %."""
    reps = repeat(model, 3, learning=False).repetitions
    track = np.array([r.metrics["mean_tracking_error_mm"] for r in reps])
    assert np.abs(track / track[0] - 1).max() < 0.1
    assert math.isfinite(track.sum())


def test_a_new_trial_draws_that_trials_friction_and_scales_the_true_payload(model):
    """new_trial(j) gives the friction a plant built for trial j has; payload × 1.2 adds
    0.2 m_p Jᵀ J to the mass matrix (a point mass at the tip, J the tip Jacobian)."""
    from toc_ros.core.plant.plant import Plant

    plant = Plant(model, level="full")
    plant.reset(model.path.joint([0.0])[0])
    plant.new_trial(3)
    fresh = Plant(model, level="full", trial=3)
    np.testing.assert_array_equal(plant.params, fresh.params)
    theta = model.path.joint([0.4])[0]
    before = plant.arm.mass_matrix(theta[None])[0]
    plant.new_trial(3, payload_factor=1.2)
    after = plant.arm.mass_matrix(theta[None])[0]
    jac = model.arm.tip_jacobian(theta[None])[0]
    m_p = plant.arm.config.payload_mass / 1.2
    np.testing.assert_allclose(after - before, 0.2 * m_p * jac.T @ jac, rtol=1e-9, atol=1e-12)
    with pytest.raises(InputError, match="payload_factor"):
        plant.new_trial(4, payload_factor=0.0)
