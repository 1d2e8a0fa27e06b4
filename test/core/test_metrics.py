"""Metrics: tracking vs geometric error on constructed motions with known answers; torque delay
and saturation bookkeeping."""

import json

import numpy as np
import pytest

from toc_ros.core.model.model import load_model
from toc_ros.core.sim.metrics import (
    applied_torque,
    evaluate,
    nominal_at,
    switch_metrics,
    switch_overshoots,
    tip_errors,
    torque_lag,
    torque_switches,
)
from toc_ros.core.sim.result import RunResult
from toc_ros.core.trajectory import Trajectory

T = 1e-3


@pytest.fixture(scope="module")
def model():
    return load_model()


def smooth_s(model, t, duration=1.0):
    tau = np.clip(t / duration, 0.0, 1.0)
    return model.path.length * (3 * tau**2 - 2 * tau**3)


def nominal(model, duration=1.0):
    t = np.arange(int(round(duration / T)) + 1) * T
    s = smooth_s(model, t, duration)
    theta = model.path.joint(s)
    z = np.zeros_like(theta)
    return Trajectory(t, theta, z, z, z, s=s)


def run_of(t, theta, torque=None, saturated=None, motion_time=1.0):
    n = len(t) - 1
    torque = np.zeros((n, 2)) if torque is None else torque
    saturated = np.zeros((n, 2), bool) if saturated is None else saturated
    return RunResult(t, theta, np.zeros_like(theta), theta, np.zeros_like(theta), theta, None,
                     np.zeros((n, 2)), torque, saturated, motion_time)


def test_lag_along_the_path_is_tracking_error_but_not_geometric_error(model):
    traj = nominal(model)
    lag = 0.004  # s
    s_late = smooth_s(model, traj.t - lag)
    track, geom = tip_errors(model, model.path.joint(s_late), traj.theta)
    # the tip is on the path, behind by the arc length Δs = s(t) - s(t - lag); the error is the
    # chord, shorter than the arc by at most κ² Δs³ / 24
    arc = traj.s - s_late
    kappa = np.abs(model.path.curvature(np.linspace(0, model.path.length, 2001))).max()
    assert np.all(track <= arc + 1e-12)
    assert np.all(arc - track <= 1.05 * kappa**2 * arc**3 / 24 + 1e-12)
    assert track.max() > 5e-3
    assert geom.max() < 1e-8


def test_offset_normal_to_the_path_is_both_errors(model):
    traj = nominal(model)
    d = 0.4e-3  # m, to the left of the motion
    _, dp, _ = model.path.tip_derivatives(traj.s)
    normal = np.stack([-dp[:, 1], dp[:, 0]], axis=1)
    theta = model.arm.inverse_kinematics(model.path.tip(traj.s) + d * normal)
    track, geom = tip_errors(model, theta, traj.theta)
    np.testing.assert_allclose(track, d, rtol=1e-9)
    # the closest point of a curve of radius R >> d is the foot of the normal: distance d
    np.testing.assert_allclose(geom, d, rtol=1e-6)


def test_torque_lag_recovers_a_known_delay():
    rng = np.random.default_rng(3)
    target = np.repeat(rng.choice([-10.0, 10.0], size=(40, 2)), 25, axis=0)  # switching torques
    actual = np.vstack([np.zeros((7, 2)), target[:-7]]) + 0.3 * rng.normal(size=target.shape)
    np.testing.assert_allclose(torque_lag(actual, target, T), [7e-3, 7e-3])


def test_evaluate_uses_the_motion_window_and_counts_saturation(model):
    traj = nominal(model)
    n_run = len(traj) + 300  # 0.3 s of settling after the motion
    t = np.arange(n_run + 1) * T
    theta_d = nominal_at(traj, t)
    theta = theta_d.copy()
    theta[:, 0] += 1e-3  # 1 mrad on joint 1 throughout
    theta[len(traj):, 0] += 0.1  # a large error after the motion must not count in the means
    torque = np.zeros((n_run, 2))
    torque[:, 1] = 15.0
    saturated = np.zeros((n_run, 2), bool)
    saturated[100:350, 0] = True  # 250 of the 1000 intervals of the motion
    saturated[len(traj) + 10:, 1] = True  # after the motion: not counted
    out = evaluate(model, traj, run_of(t, theta, torque, saturated))
    expected, _ = tip_errors(model, theta[: len(traj)], traj.theta)
    assert out["mean_tracking_error_mm"] == pytest.approx(1e3 * expected.mean(), rel=1e-12)
    assert out["mean_joint_error_mrad"] == pytest.approx([1.0, 0.0], abs=1e-9)
    assert out["motion_time_s"] == pytest.approx(1.0)
    assert out["saturated_fraction"] == pytest.approx(250 / 1000)
    assert out["saturated_time_s"] == pytest.approx([0.25, 0.0])
    assert out["max_abs_motor_torque_nm"] == pytest.approx([0.0, 15.0])
    assert out["rms_torque_difference_nm"] == pytest.approx([0.0, 15.0])
    assert out["final_tracking_error_mm"] > 10.0
    assert out["switch_count"] == [0, 0] and out["mean_switch_overshoot_nm"] == 0.0  # nominal torque 0
    json.dumps(out, allow_nan=False)  # plain, finite data


def applied_vs_inverse_dynamics(model, period):
    """The smooth profile sampled at `period`: (applied torque, mean of the end samples' exact
    inverse dynamics, per interval; mask of intervals within 0.01 m of a knot; ṡ at the samples)."""
    t = np.arange(int(round(1.0 / period)) + 1) * period
    s = smooth_s(model, t)
    ps = model.path.sample(s)
    tau_sd = 6 * model.path.length * (t - t**2)  # exact ṡ of the smooth profile
    theta_dot = ps.dtheta * tau_sd[:, None]
    applied = applied_torque(model, ps.theta, theta_dot, period)
    sdd = 6 * model.path.length * (1 - 2 * t)
    exact = model.arm.inverse_dynamics(ps.theta, theta_dot,
                                       ps.dtheta * sdd[:, None] + ps.ddtheta * tau_sd[:, None] ** 2)
    mean = 0.5 * (exact[1:] + exact[:-1])
    near_knot = np.any(np.abs(s[:-1, None] - model.path.knots_s[None, :]) < 0.01, axis=1)
    return applied, mean, near_knot, s, tau_sd


def test_applied_torque_is_the_inverse_dynamics_of_the_motion(model):
    # On a smooth motion the interval's momentum-change torque is the mean of the end samples'
    # inverse dynamics to O(T²) of the motion's derivatives: the mismatch away from the knots
    # must fall by 4 when T halves.
    applied, mean, near_knot, s, sd = applied_vs_inverse_dynamics(model, T)
    applied2, mean2, near_knot2, _, _ = applied_vs_inverse_dynamics(model, T / 2)
    assert np.abs(mean).max() > 5.0
    smooth_err = np.abs(applied - mean)[~near_knot].max()
    smooth_err2 = np.abs(applied2 - mean2)[~near_knot2].max()
    assert 3.6 < smooth_err / smooth_err2 < 4.4
    # At a knot f‴ jumps by J (the path is C2), so θ̈ has a kink of slope jump J ṡ³ and τ̇ jumps
    # by Δ = M(θ) J ṡ³. The applied torque uses the interval mean of θ̈, the end mean the
    # average of its end values: for a kink at b - x in [a, b] they differ by
    # Δ x (T - x) / (2T) <= Δ T / 8, on top of the smooth O(T²) part.
    path, inner = model.path, model.path.knots_s[1:-1]
    d = 1e-6
    ddf = [path.sample(inner + k * d).ddtheta for k in (-2, -1, 1, 2)]
    jump = (ddf[3] - ddf[2]) / d - (ddf[1] - ddf[0]) / d
    theta, zero = path.sample(inner).theta, np.zeros((len(inner), 2))
    sd_knot = np.interp(inner, s, sd)[:, None]
    delta = (model.arm.inverse_dynamics(theta, zero, jump * sd_knot**3)
             - model.arm.inverse_dynamics(theta, zero, zero))
    knot_err = np.abs(applied - mean)[near_knot].max()
    assert knot_err <= T / 8 * np.abs(delta).max() + smooth_err
    assert np.abs(np.gradient(s, T) - sd)[1:-1].max() < 1e-4  # (the profile is what it claims)


def step_nominal():
    """Joint 1: +10 N m, −10 from sample 100, +10 from sample 120; joint 2: constant 3 N m."""
    u = np.full((200, 2), 3.0)
    u[:, 0] = 10.0
    u[100:120, 0] = -10.0
    return u


def test_switch_overshoot_of_a_known_excursion():
    nominal = step_nominal()
    actual = nominal.copy()
    actual[105, 0] = -15.0  # 5 N m beyond the new level −10
    actual[125, 0] = 14.0  # 4 N m beyond +10, after the second switch (the first's window ends at 120)
    actual[160, 0] = 18.0  # 40 ms after the second switch: outside its 30 ms window
    actual[110, 1] = 9.0  # joint 2 never switches
    (first, second), none = switch_overshoots(actual, nominal, T)
    assert none == []
    assert first == {"time_s": 0.1, "jump_nm": -20.0, "overshoot_nm": 5.0, "fraction": 0.25,
                     "peak_time_s": 0.105, "peak_nm": -15.0}
    assert second == {"time_s": 0.12, "jump_nm": 20.0, "overshoot_nm": 4.0, "fraction": 0.2,
                      "peak_time_s": 0.125, "peak_nm": 14.0}
    assert switch_metrics([[first, second], none]) == {
        "switch_count": [2, 0], "mean_switch_overshoot_nm": 4.5, "max_switch_overshoot_nm": 5.0,
        "mean_switch_overshoot_fraction": 0.225}


def test_no_overshoot_when_the_actual_lags_without_passing_the_nominal():
    nominal = step_nominal()
    actual = nominal.copy()
    for k in range(1, len(actual)):  # first-order lag, 4 ms: approaches each level from behind
        actual[k] = actual[k - 1] + (nominal[k] - actual[k - 1]) * (1 - np.exp(-T / 4e-3))
    rows, _ = switch_overshoots(actual, nominal, T)
    assert [r["overshoot_nm"] for r in rows] == [0.0, 0.0] and [r["fraction"] for r in rows] == [0.0, 0.0]
    # a smooth nominal (±10 N m at 1 Hz) has no switches
    smooth_u = 10.0 * np.sin(2 * np.pi * np.arange(1000)[:, None] * T + np.array([0.0, 1.0]))
    assert torque_switches(smooth_u) == [[], []]
    assert switch_metrics(switch_overshoots(smooth_u, smooth_u, T))["mean_switch_overshoot_nm"] == 0.0


def test_a_ramped_switch_is_one_switch_at_its_steepest_sample():
    u = np.zeros((100, 2))
    u[:, 0] = 10.0
    u[50:, 0] = -10.0
    u[48, 0], u[49, 0] = 8.0, 0.0  # 2 → 8 → 10 N m drops over three samples, the largest 0 → −10
    (((k, jump),), ()) = torque_switches(u)
    assert k == 50 and jump == -20.0
