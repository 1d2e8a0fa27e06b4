"""Encoder quantisation and the driver's count-difference velocity estimate."""

import math

import numpy as np
import pytest

from toc_ros.core.config import EncoderConfig, config_from_dict, load_config, to_dict
from toc_ros.core.errors import ConfigError
from toc_ros.core.plant.encoder import Encoder, VelocityEstimator


def test_host_quantisation_step_is_exactly_2pi_over_65536():
    enc = Encoder(EncoderConfig())
    assert enc.host_step == 2 * math.pi / 65536
    theta = np.linspace(-0.01, 0.01, 200001)  # ~10 points per count
    pos = np.array([enc.host_position(t) for t in theta])
    levels = np.unique(pos)
    steps = np.diff(levels)
    assert np.allclose(steps, 2 * math.pi / 65536, rtol=1e-9, atol=0.0)
    counts = levels / (2 * math.pi / 65536)
    assert np.max(np.abs(counts - np.round(counts))) < 1e-6  # every reading is a whole count
    assert np.max(np.abs(pos - theta)) <= 0.5 * enc.host_step * (1 + 1e-9)  # centred


def test_native_counts_and_divider_are_configurable():
    enc = Encoder(EncoderConfig(counts_per_rev=4096, divider=4))
    assert enc.native_step == 2 * math.pi / 4096
    assert enc.host_step == 2 * math.pi / 1024


def test_velocity_estimate_is_count_difference_over_period():
    enc = Encoder(EncoderConfig())
    est = VelocityEstimator(enc, 1e-3)
    w = 0.7318  # rad/s
    est.reset(0.2, w)
    worst = 0.0
    for k in range(1, 500):
        v = est.update(0.2 + w * k * 1e-3)
        worst = max(worst, abs(v - w))
    # one native count of error at most in the difference: 2 pi / 655360 / 1 ms
    assert worst <= enc.native_step / 1e-3 + 1e-12
    assert worst > 0.0  # quantisation is really there


def test_velocity_filter_is_first_order():
    enc = Encoder(EncoderConfig(counts_per_rev=2**40, divider=1))  # no visible quantisation
    tau, T = 5e-3, 1e-3
    est = VelocityEstimator(enc, T, tau)
    est.reset(0.0, 0.0)
    out = [est.update(1.0 * k * T) for k in range(1, 30)]  # step to 1 rad/s
    expected = 1.0 - np.exp(-np.arange(1, 30) * T / tau)  # sampled first-order step response
    assert np.allclose(out, expected, atol=1e-9)


@pytest.mark.parametrize("field,value", [("counts_per_rev", 0), ("divider", 0)])
def test_zero_counts_refused_naming_the_field(field, value):
    d = to_dict(load_config())
    d["encoder"][field] = value
    with pytest.raises(ConfigError, match=f"encoder.{field}"):
        config_from_dict(d)
