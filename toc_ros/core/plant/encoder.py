"""Joint encoders: native counts for the driver, divided counts for the host (paper §4).

The encoder has `counts_per_rev` native counts (655,360 on the DDA). The driver forms its
velocity estimate from the native counts; the host reads a position divided by `divider`
(10 on the DDA: 65,536 counts/rev, 0.0055° per count). Quantisation is centred (the index is
placed so that a count covers ±half a step around its nominal angle).

`quantise` and `velocity_update` are the compiled kernels (numba) the plant's step calls.
"""

from __future__ import annotations

import math

from numba import njit

from ..config import EncoderConfig


class Encoder:
    """Quantiser for both joints.

    Examples
    --------
    >>> enc = Encoder(EncoderConfig())
    >>> enc.host_step == 2 * math.pi / 65536
    True
    >>> enc.host_position(1e-5) == 0.0
    True
    """

    def __init__(self, config: EncoderConfig):
        self.config = config
        self.native_step = 2.0 * math.pi / config.counts_per_rev  # rad per native count
        self.host_step = self.native_step * config.divider  # rad per host count

    def native_count(self, theta: float) -> int:
        """Native count at joint angle `theta` (rad)."""
        return math.floor(theta / self.native_step + 0.5)

    def host_position(self, theta: float) -> float:
        """Position the host reads at joint angle `theta` (rad), a multiple of `host_step`."""
        return quantise(theta, self.host_step)


class VelocityEstimator:
    """The driver's velocity estimate: native count difference over the loop period,
    optionally through a first-order low-pass filter (time constant `tau`, 0: none)."""

    def __init__(self, encoder: Encoder, period: float, tau: float = 0.0):
        self.encoder = encoder
        self.period = period
        self.alpha = 1.0 if tau <= 0.0 else 1.0 - math.exp(-period / tau)
        self.count = 0
        self.value = 0.0

    def reset(self, theta: float, theta_dot: float) -> float:
        """Start at `theta` moving at `theta_dot` (the previous count is extrapolated back)."""
        self.count = self.encoder.native_count(theta)
        prev = self.encoder.native_count(theta - theta_dot * self.period)
        self.value = (self.count - prev) * self.encoder.native_step / self.period
        return self.value

    def update(self, theta: float) -> float:
        """New sample at joint angle `theta` (rad); returns the estimate in rad/s."""
        self.count, self.value = velocity_update(float(self.count), self.value, theta,
                                                 self.encoder.native_step, self.period, self.alpha)
        return self.value


@njit(cache=True)
def quantise(theta, step):
    """The angle (rad) a centred quantiser of `step` rad per count reads at `theta`."""
    return math.floor(theta / step + 0.5) * step


@njit(cache=True)
def velocity_update(count, value, theta, step, period, alpha):
    """The velocity estimate's update at a new sample `theta` (rad): the count (a float
    holding an integer) at `step` rad per count, and the estimate value + α (raw − value)
    with raw the count difference over `period`; returns (count, estimate)."""
    new = float(math.floor(theta / step + 0.5))
    raw = (new - count) * step / period
    return new, value + alpha * (raw - value)
