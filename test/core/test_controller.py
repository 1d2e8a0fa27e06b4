"""Discrete PD controller: difference equation, its exact inverse, limits, validation."""

import numpy as np
import pytest

from toc_ros.core.config import ControllerConfig
from toc_ros.core.control.controller import PDController, PDGains, invert_pd
from toc_ros.core.errors import ConfigError, InputError

T = 1e-3


def gains(tau_d=0.0, limit=np.inf):
    return PDGains([450.0, 300.0], [3.8, 2.0], [limit, limit], tau_d)


def test_output_is_the_difference_equation_written_out():
    rng = np.random.default_rng(1)
    y = rng.normal(size=(50, 2)) * 1e-3
    p = rng.normal(size=(50, 2)) * 1e-3
    c = PDController(gains(), T)
    c.reset()
    out = np.array([c.update(y[k], p[k]) for k in range(50)])
    e = y - p
    e_prev = np.vstack([np.zeros((1, 2)), e[:-1]])
    expected = np.array([450.0, 300.0]) * e + np.array([3.8, 2.0]) * (e - e_prev) / T
    np.testing.assert_allclose(out, expected, rtol=1e-13, atol=1e-15)


def test_filtered_derivative_follows_backward_euler_low_pass():
    tau_d = 2e-3
    c = PDController(gains(tau_d), T)
    c.reset()
    e = np.zeros((30, 2))
    e[5:] = [1e-3, -2e-3]  # error step at k = 5
    out = np.array([c.update(e[k], [0.0, 0.0]) for k in range(30)])
    a = tau_d / (tau_d + T)
    k = np.arange(30) - 5
    # after the step the filtered derivative decays geometrically: d_k = (1 - a) a^(k-5) Δe / T
    d = np.where(k >= 0, (1 - a) * a ** np.maximum(k, 0), 0.0)[:, None] * np.array([1e-3, -2e-3]) / T
    np.testing.assert_allclose(out, np.array([450.0, 300.0]) * e + np.array([3.8, 2.0]) * d,
                               rtol=1e-12, atol=1e-13)


@pytest.mark.parametrize("tau_d", [0.0, 1.5e-3])
def test_inverse_reproduces_any_output_to_rounding(tau_d):
    rng = np.random.default_rng(7)
    v = rng.normal(size=(400, 2)) * 3.0
    v[100:200] = [2.0, -1.0]  # steps and plateaus as well as noise
    g = gains(tau_d)
    z = invert_pd(g, T, v)
    c = PDController(g, T)
    c.reset()
    out = np.array([c.update(z[k], [0.0, 0.0]) for k in range(len(v))])
    np.testing.assert_allclose(out, v, rtol=0, atol=1e-12 * np.abs(v).max())


def test_inverse_of_a_constant_output_settles_to_output_over_kp():
    # in steady state the derivative vanishes, so z -> v / K_p with time constant K_v / K_p
    v = np.tile([4.5, 3.0], (2000, 1))
    z = invert_pd(gains(), T, v)
    np.testing.assert_allclose(z[-1], [4.5 / 450.0, 3.0 / 300.0], rtol=1e-12)
    # the first sample carries the derivative kick: z_0 = v / (K_p + K_v / T)
    np.testing.assert_allclose(z[0], [4.5 / (450 + 3.8 / T), 3.0 / (300 + 2.0 / T)], rtol=1e-12)


def test_limit_clips_and_flags_saturation():
    c = PDController(gains(limit=5.0), T)
    c.reset()
    u = c.update([0.1, 0.001], [0.0, 0.0])
    assert u[0] == 5.0
    assert c.saturated.tolist() == [True, False]
    assert abs(u[1] - (300 * 0.001 + 2.0 * 0.001 / T)) < 1e-12


def test_reset_without_previous_error_gives_no_derivative_kick():
    c = PDController(gains(), T)
    c.reset(previous_error=None)
    np.testing.assert_allclose(c.update([0.01, 0.02], [0.0, 0.0]), [4.5, 6.0], rtol=1e-13)


def test_from_config_picks_the_mode_gains():
    cfg = ControllerConfig()
    vel = PDController.from_config(cfg, "velocity")
    tor = PDController.from_config(cfg, "torque")
    assert vel.gains.kp.tolist() == list(cfg.kp) and vel.gains.limit.tolist() == list(cfg.command_limit)
    assert tor.gains.kp.tolist() == list(cfg.torque_kp) and tor.gains.limit.tolist() == list(cfg.torque_limit)
    assert tor.mode == "torque" and vel.period == cfg.period


def test_bad_inputs_name_the_field():
    with pytest.raises(ConfigError, match="gains.kp"):
        PDGains([0.0, 1.0], [0.0, 0.0], [1.0, 1.0])
    with pytest.raises(ConfigError, match="gains.kv"):
        PDGains([1.0, 1.0], [-1.0, 0.0], [1.0, 1.0])
    with pytest.raises(ConfigError, match="controller.period"):
        PDController(gains(), 0.0)
    with pytest.raises(ConfigError, match="controller.mode"):
        PDController(gains(), T, "current")
    c = PDController(gains(), T)
    with pytest.raises(InputError, match="non-finite"):
        c.update([np.nan, 0.0], [0.0, 0.0])
    with pytest.raises(InputError, match="expected 2 positions each"):
        c.update([0.0], [0.0, 0.0])
