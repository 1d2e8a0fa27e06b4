"""Preshaper: the discrete PD inversion is exact on a linear plant whose closed loop is computed
in closed form; the feedforward formulas; torque steps reproduced within one sample."""

import numpy as np
import pytest
from linear_loop_plant import LinearPlant, bang_bang, closed_form_loop

from toc_ros.core.config import PreshaperConfig
from toc_ros.core.control.controller import PDController, PDGains
from toc_ros.core.control.preshaper import DriverGains, Preshaper
from toc_ros.core.errors import ConfigError, InputError
from toc_ros.core.model.friction import LinearFriction
from toc_ros.core.sim.runner import run_closed_loop

T = 1e-3
J = (1.2, 1.1)
KP, KV = (450.0, 300.0), (3.8, 2.5)
KVA, KFV, KT = 2.0, 1.0, 10.0
TORQUE_KP, TORQUE_KV = (20000.0, 15000.0), (250.0, 200.0)
OFF = dict(friction_compensation=False, feedforward=False, invert_controller=False)


def preshaper(mode="velocity", friction=None, **stages):
    if mode == "velocity":
        gains = PDGains(KP, KV, [np.inf, np.inf])
    else:
        gains = PDGains(TORQUE_KP, TORQUE_KV, [np.inf, np.inf])
    driver = DriverGains([KVA, KVA], [KFV, KFV], [KT, KT])
    return Preshaper(PreshaperConfig(**stages), driver, gains, T, friction, mode), gains


def closed_form(ref, gains, mode="velocity"):
    """θ (n+1, 2) and controller outputs (n, 2) of the closed loop, joint by joint."""
    out = [closed_form_loop(ref.y[:, j], ref.theta_d[0, j], J[j], gains.kp[j], gains.kv[j], T, mode,
                            KVA, KFV, KT) for j in range(2)]
    return np.stack([o[0] for o in out], axis=1), np.stack([o[1] for o in out], axis=1)


@pytest.mark.parametrize("mode", ["velocity", "torque"])
def test_inversion_is_exact_when_the_plant_is_the_model(mode):
    traj = bang_bang(100)  # torque switches on samples: the zero-order hold is exact
    shaper, gains = preshaper(mode)
    ref = shaper.shape(traj, settle_time=0.2)
    theta, u = closed_form(ref, gains, mode)
    scale = np.abs(traj.theta - traj.theta[0]).max()
    assert scale > 0.05  # a real motion (rad)
    np.testing.assert_allclose(theta[:-1], ref.theta_d, rtol=0, atol=1e-11)
    np.testing.assert_allclose(u, ref.v, rtol=0, atol=1e-9 * np.abs(ref.v).max())
    # without preshaping the same loop lags by orders of magnitude more
    plain = preshaper(mode, **OFF)[0].shape(traj, settle_time=0.2)
    theta_pd, _ = closed_form(plain, gains, mode)
    assert np.abs(theta_pd[:-1] - ref.theta_d).max() > 1e-4


def test_switches_between_samples_interval_hold_leaves_only_the_sub_sample_defect():
    offset = 0.37  # each switch 0.37 T after a sample
    traj = bang_bang(100 + offset)
    da = 2 * np.array([8.0, 6.0])  # acceleration jump at a switch, rad/s^2
    # holding the interval mean gives the right impulse; the position over the interval
    # still differs by Δa T² f (1 − f) / 2 (f = fraction before the switch)
    defect = da * T**2 * offset * (1 - offset) / 2
    err = {}
    for hold in ("interval", "sample"):
        shaper, gains = preshaper(torque_hold=hold)
        ref = shaper.shape(traj, settle_time=0.1)
        theta, _ = closed_form(ref, gains)
        err[hold] = np.abs(theta[:-1] - ref.theta_d).max(axis=0)
    assert np.all(err["interval"] <= 1.05 * defect)
    assert np.all(err["interval"] >= 0.5 * defect)  # the defect is what remains
    # holding the sample value misses a whole velocity step Δa T (1 − f) per switch
    assert np.all(err["sample"] > 30 * err["interval"])


@pytest.mark.parametrize("mode", ["velocity", "torque"])
@pytest.mark.parametrize("offset", [0.0, 0.6])
def test_torque_step_reproduced_one_sample_later_at_most(mode, offset):
    traj = bang_bang(100 + offset)
    shaper, gains = preshaper(mode)
    ref = shaper.shape(traj, settle_time=0.05)
    plant = LinearPlant(J, T, mode, (KVA,) * 2, (KFV,) * 2, (KT,) * 2)
    run = run_closed_loop(None, traj, ref, plant, PDController(gains, T, mode))
    step_time = (100 + offset) * T  # first switch: torque +J a -> -J a
    new = -np.array(J) * np.array([8.0, -6.0])
    k = int(np.ceil(step_time / T - 1e-9))  # first tick at or after the step
    step = np.abs(2 * new)
    if offset == 0.0:
        np.testing.assert_allclose(run.torque[k:k + 5], np.tile(new, (5, 1)), rtol=1e-9)
    else:
        # the sub-sample position defect δ (test above) meets the loop's gain at that tick,
        # K (K_p + (K_v + K_fv)/T) δ in velocity mode, (K_p + K_v/T) δ in torque mode; then it fades
        delta = 2 * np.array([8.0, 6.0]) * T**2 * offset * (1 - offset) / 2
        gain = (KVA * KT * (np.array(KP) + (np.array(KV) + KFV) / T) if mode == "velocity"
                else np.array(TORQUE_KP) + np.array(TORQUE_KV) / T)
        np.testing.assert_allclose(np.abs(run.torque[k] - new), gain * delta, rtol=0.01)
        assert np.all(gain * delta < 0.03 * step)
        assert np.all(np.abs(run.torque[k + 1:k + 5] - new) < 0.005 * step)
    if mode == "torque":  # the controller output itself is the torque command
        np.testing.assert_allclose(run.command[k:k + 5], run.torque[k:k + 5], rtol=1e-12)
    # the unshaped PD only gets there after many samples
    plain = preshaper(mode, **OFF)[0].shape(traj, settle_time=0.05)
    run_pd = run_closed_loop(None, traj, plain, LinearPlant(J, T, mode, (KVA,) * 2, (KFV,) * 2, (KT,) * 2),
                             PDController(gains, T, mode))
    assert np.all(np.abs(run_pd.torque[k + 3] - new) > 0.1 * np.abs(2 * new))


def test_feedforward_and_friction_formulas():
    traj = bang_bang(50.5)
    fr = LinearFriction.paper()
    shaper, _ = preshaper(friction=fr, torque_hold="sample", velocity_estimate="nominal")
    ref = shaper.shape(traj)
    T_d = traj.torque + fr.torque(traj.theta_dot)  # eq. 21
    np.testing.assert_allclose(ref.T_d, T_d, rtol=1e-14)
    np.testing.assert_allclose(ref.v, KFV * traj.theta_dot + T_d / (KVA * KT), rtol=1e-13)  # eq. 15
    # the driver's estimate: count difference over one period
    ref2 = preshaper(friction=fr, torque_hold="sample")[0].shape(traj)
    diff = np.diff(traj.theta, axis=0, prepend=traj.theta[:1]) / T
    np.testing.assert_allclose(ref2.v, KFV * diff + T_d / (KVA * KT), rtol=1e-12, atol=1e-12)
    # feedforward off: only the current-loop gain is compensated
    ref3 = preshaper(friction=fr, torque_hold="sample", feedforward=False)[0].shape(traj)
    np.testing.assert_allclose(ref3.v, T_d / (KVA * KT), rtol=1e-14)
    # friction stage off: no friction in T_d
    ref4 = preshaper(friction=fr, torque_hold="sample", friction_compensation=False)[0].shape(traj)
    np.testing.assert_allclose(ref4.T_d, traj.torque, rtol=1e-14)


def test_friction_compensation_cancels_friction_on_a_plant_with_that_friction():
    traj = bang_bang(100)
    fr = LinearFriction.paper()
    errs = {}
    for comp in (False, True):
        shaper, gains = preshaper(friction=fr, friction_compensation=comp)
        ref = shaper.shape(traj, settle_time=0.1)
        plant = LinearPlant(J, T, "velocity", (KVA,) * 2, (KFV,) * 2, (KT,) * 2, friction=fr, substeps=50)
        run = run_closed_loop(None, traj, ref, plant, PDController(gains, T))
        errs[comp] = np.abs(run.theta[: len(ref)] - ref.theta_d).mean()
    # what is left is the friction's variation within each period (held compensation)
    assert errs[True] < 0.1 * errs[False]


def test_settling_extension_brings_the_reference_back_to_the_end_point():
    traj = bang_bang(80)
    ref = preshaper()[0].shape(traj, settle_time=0.2)
    assert len(ref) == len(traj) + 200
    assert ref.motion_time == pytest.approx(traj.duration)
    np.testing.assert_allclose(ref.y[-1], traj.theta[-1], atol=1e-12)
    assert np.all(ref.theta_dot_d[len(traj):] == 0.0)


def test_bad_inputs():
    traj = bang_bang(20, period=2e-3)
    with pytest.raises(InputError, match="sampled every 0.002 s"):
        preshaper()[0].shape(traj)
    with pytest.raises(ConfigError, match="needs the driver gains"):
        Preshaper(PreshaperConfig(), None, PDGains(KP, KV, [1, 1]), T)
    with pytest.raises(ConfigError, match="K_va K_t > 0"):
        DriverGains([0.0, 1.0], [1.0, 1.0], [1.0, 1.0])
