"""Discrete PD position controller of one sample period, as run on the host PC (paper Fig 4).

Per joint, at each tick k of period T, from the reference y_k and the encoder position p_k:

    e_k = y_k − p_k
    d_k = a d_{k−1} + (1 − a) (e_k − e_{k−1}) / T      a = τ_d / (τ_d + T)  (τ_d = 0: a = 0)
    u_k = clip(K_p e_k + K_v d_k, −limit, +limit)

so the derivative is formed from sampled positions, as the real controller does, optionally
through a first-order filter (backward Euler, time constant τ_d). In velocity mode u_k is the
velocity command E_dc (rad/s) to the driver's velocity servo; in torque mode it is the torque
command (N m). `invert_pd` solves the same difference equation backwards: the input sequence
that makes the controller output a given sequence exactly (the preshaper's eq. 13-14, done on
the discrete controller as implemented rather than on K_p + K_v s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..config import DRIVE_MODES, check_choice
from ..errors import ConfigError, InputError
from .first_order import lfilter  # scipy.signal.lfilter, bit for bit, without its 0.8 s import


@dataclass(frozen=True)
class PDGains:
    """Gains of the joint PD loops, arrays of shape (n,), one value per joint (n = 2 on the
    five-bar).

    kp : velocity mode 1/s (rad/s of command per rad of error); torque mode N m/rad
    kv : velocity mode - (rad/s per rad/s); torque mode N m s/rad
    limit : symmetric command limit (rad/s or N m); inf for none
    derivative_filter : time constant τ_d of the derivative filter, s (0: plain difference)
    """

    kp: np.ndarray
    kv: np.ndarray
    limit: np.ndarray
    derivative_filter: float = 0.0

    def __post_init__(self):
        n = np.asarray(self.kp).size
        for name in ("kp", "kv", "limit"):
            v = np.asarray(getattr(self, name), float)
            object.__setattr__(self, name, v)
            if v.shape != (n,) or n < 1 or not np.all(v[np.isfinite(v)] >= 0) or np.any(np.isnan(v)):
                raise ConfigError(f"controller gains.{name}: expected {n} non-negative numbers (one "
                                  f"per joint, as kp), got {v.tolist()}")
        if not np.all(self.kp > 0):
            raise ConfigError(f"controller gains.kp: expected positive gains, got {self.kp.tolist()}")
        if not np.all(self.limit > 0):
            raise ConfigError(f"controller gains.limit: expected positive limits, got {self.limit.tolist()}")
        if not (np.isfinite(self.derivative_filter) and self.derivative_filter >= 0):
            raise ConfigError("controller gains.derivative_filter: expected a time constant >= 0 s, "
                              f"got {self.derivative_filter!r}")

    @property
    def joints(self) -> int:
        """n, the number of joints."""
        return self.kp.size

    @classmethod
    def from_config(cls, cfg, mode: str | None = None) -> PDGains:
        """Gains for `mode` (default `cfg.mode`) from a `ControllerConfig`."""
        mode = check_choice("controller.mode", mode or cfg.mode, DRIVE_MODES)
        if mode == "velocity":
            return cls(np.array(cfg.kp), np.array(cfg.kv), np.array(cfg.command_limit),
                       cfg.derivative_filter)
        return cls(np.array(cfg.torque_kp), np.array(cfg.torque_kv), np.array(cfg.torque_limit),
                   cfg.derivative_filter)

    def filter_coefficient(self, period: float) -> float:
        """a = τ_d / (τ_d + T): the derivative filter's pole."""
        return self.derivative_filter / (self.derivative_filter + period)


class PDController:
    """Stateful discrete PD of the joints (as many as the gains have); call `update` once per tick.

    Parameters
    ----------
    gains : PDGains
    period : float
        Sample period T, s (the real loop's 1 ms).
    mode : {"velocity", "torque"}
        What the output means: velocity command E_dc (rad/s) or torque command (N m).

    Examples
    --------
    >>> c = PDController(PDGains([100.0, 100.0], [1.0, 1.0], [np.inf, np.inf]), 1e-3)
    >>> c.reset()
    >>> c.update([0.01, 0.0], [0.0, 0.0]).round(6).tolist()  # error step: P plus derivative kick
    [11.0, 0.0]
    """

    def __init__(self, gains: PDGains, period: float, mode: str = "velocity"):
        if not (np.isfinite(period) and period > 0):
            raise ConfigError(f"controller.period: expected a positive time in s, got {period!r}")
        self.gains = gains
        self.period = float(period)
        self.mode = check_choice("controller.mode", mode, DRIVE_MODES)
        self._a = gains.filter_coefficient(self.period)
        self._gains = (gains.kp.tolist(), gains.kv.tolist(), gains.limit.tolist())
        self.reset()

    @classmethod
    def from_config(cls, cfg, mode: str | None = None) -> PDController:
        mode = mode or cfg.mode
        return cls(PDGains.from_config(cfg, mode), cfg.period, mode)

    def reset(self, previous_error=0.0) -> None:
        """Forget the past: the error before the first tick is `previous_error` (rad), the
        filtered derivative zero. The default suits an arm held at rest on its reference; pass
        None to take the first error itself (no derivative kick on the first tick)."""
        n = self.gains.joints
        self._prev = None if previous_error is None else \
            np.broadcast_to(np.asarray(previous_error, float), (n,)).tolist()
        self._deriv = [0.0] * n
        self.saturated = np.zeros(n, bool)

    def update(self, reference_position, measured_position) -> np.ndarray:
        """One tick: the command (n,) from the reference y_k and the encoder position p_k (rad)."""
        y, p = _floats(reference_position), _floats(measured_position)
        n = len(self._deriv)
        if len(y) != n or len(p) != n:
            raise InputError(f"controller.update: expected {n} positions each (one per joint), got "
                             f"{len(y)} and {len(p)} values")
        if not all(map(math.isfinite, y + p)):
            raise InputError("controller.update: non-finite reference or measured position")
        # joint by joint in Python floats: the same operations in the same order as the vector
        # form (so the same bits), several times faster for a few joints at 1 kHz
        a, T, g = self._a, self.period, self._gains
        u, sat = [0.0] * n, [False] * n
        for j in range(n):
            e = y[j] - p[j]
            prev = e if self._prev is None else self._prev[j]
            d = a * self._deriv[j] + (1.0 - a) * (e - prev) / T
            self._deriv[j] = d
            uj = g[0][j] * e + g[1][j] * d
            lim = g[2][j]
            sat[j] = abs(uj) > lim
            u[j] = min(max(uj, -lim), lim)
            y[j] = e  # (y is our copy) the errors become the previous ones
        self._prev = y
        self.saturated = np.array(sat)
        return np.array(u)


def _floats(values) -> list:
    """A fresh list of floats from a 1-D array or a sequence of numbers ([] for other shapes)."""
    if isinstance(values, np.ndarray):
        return values.tolist() if values.ndim == 1 else []
    return [float(v) for v in values]


def invert_pd(gains: PDGains, period: float, output) -> np.ndarray:
    """Input sequence z (m, n) that makes the PD, started by `reset()`, output `output` (m, n):
    m samples of the n joints.

    Solves the controller's own difference equation (module docstring) for e_k = z_k with
    e_{−1} = 0 and d_{−1} = 0, as an IIR filter per joint:

        Z(q) / U(q) = (1 − a q⁻¹) / ((K_p + c) − (a K_p + c) q⁻¹),   c = K_v (1 − a) / T

    Its pole (a K_p + c)/(K_p + c) lies in [0, 1), so the inverse is stable (the PD has no
    non-minimum-phase zero). Output beyond the command limit cannot be reproduced; the
    caller checks that.
    """
    u = np.asarray(output, float)
    a = gains.filter_coefficient(period)
    z = np.empty_like(u)
    for j in range(u.shape[1]):
        c = gains.kv[j] * (1.0 - a) / period
        z[:, j] = lfilter([1.0, -a], [gains.kp[j] + c, -(a * gains.kp[j] + c)], u[:, j])
    return z
