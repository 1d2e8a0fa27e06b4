"""Joint friction as the paper's empirical lines (eq. 19-20): offset plus slope, per direction.

    T_f(θ̇) = offset⁺ + slope⁺ θ̇   for θ̇ > 0
    T_f(θ̇) = offset⁻ + slope⁻ θ̇   for θ̇ < 0      (offset⁻ is negative)
    T_f(0) = 0

This is the friction the *controller side* knows (planning with friction, compensation in
the preshaper, the `friction` plant level). The plant's own true friction with stiction lives
with the plant.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config import FrictionConfig


@dataclass(frozen=True)
class LinearFriction:
    """Per-joint friction lines; each array has shape (2,) (motor 1, motor 2).

    Examples
    --------
    >>> f = LinearFriction.paper()
    >>> f.torque(np.array([1.0, -1.0])).round(3).tolist()
    [3.808, -4.718]
    """

    offset_pos: np.ndarray
    slope_pos: np.ndarray
    offset_neg: np.ndarray
    slope_neg: np.ndarray

    @classmethod
    def from_config(cls, cfg: FrictionConfig) -> LinearFriction:
        m = cfg.motors
        return cls(np.array([x.positive.offset for x in m]), np.array([x.positive.slope for x in m]),
                   np.array([x.negative.offset for x in m]), np.array([x.negative.slope for x in m]))

    @classmethod
    def paper(cls) -> LinearFriction:
        """The paper's eq. 19 (motor 1) and eq. 20 (motor 2)."""
        return cls(np.array([1.6, 1.4]), np.array([2.208, 3.0]),
                   np.array([-1.3, -2.0]), np.array([1.94, 2.718]))

    @classmethod
    def zero(cls) -> LinearFriction:
        z = np.zeros(2)
        return cls(z, z, z, z)

    def torque(self, velocity) -> np.ndarray:
        """Friction torque (..., 2) in N m at joint velocities (..., 2) in rad/s."""
        v = np.asarray(velocity, float)
        pos = self.offset_pos + self.slope_pos * v
        neg = self.offset_neg + self.slope_neg * v
        return np.where(v > 0.0, pos, np.where(v < 0.0, neg, 0.0))

    def to_dict(self) -> dict:
        """JSON form used by `toc-ros identify-friction --json` (motor1/motor2, per direction)."""
        return {f"motor{i + 1}": {
            "positive": {"offset_nm": float(self.offset_pos[i]),
                         "slope_nm_s_per_rad": float(self.slope_pos[i])},
            "negative": {"offset_nm": float(self.offset_neg[i]),
                         "slope_nm_s_per_rad": float(self.slope_neg[i])}} for i in range(2)}

    @classmethod
    def from_dict(cls, d: dict) -> LinearFriction:
        """Inverse of `to_dict` (loads an identification result)."""
        get = [(d[f"motor{i + 1}"]) for i in range(2)]
        return cls(np.array([g["positive"]["offset_nm"] for g in get]),
                   np.array([g["positive"]["slope_nm_s_per_rad"] for g in get]),
                   np.array([g["negative"]["offset_nm"] for g in get]),
                   np.array([g["negative"]["slope_nm_s_per_rad"] for g in get]))
