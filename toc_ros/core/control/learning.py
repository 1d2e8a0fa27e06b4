"""Iterative learning control of the preshaped reference (docs/control.md, "Repeating the motion
and learning its reference").

After each repetition j of a motion the correction c (n, 2) added to the preshaped reference y
is updated from the joint errors the encoders measured in that repetition,
e_j,k = θ_d,k − p_j,k (rad, sample k of the reference, motion and settle time):

    c_(j+1) = w Q[ c_j + γ L(Q e_j) ]

- Q: zero-phase low-pass (Butterworth of order `q_order` at `q_cutoff`, run forward and
  backward), so that neither encoder noise nor what the model cannot predict above the loop's
  bandwidth accumulates over the repetitions;
- γ: the learning gain;
- w: a raised-cosine ramp from 0 at the first sample to 1 after `start_ramp`: the first
  errors of a repetition are the arm's initial offset (where the last return left it, a few
  µrad off, held by stiction), which no reference change can reach; without the ramp the
  correction would add them up from repetition to repetition. Where w < 1 the update forgets
  (c ← w (c + ...) stays bounded), so the correction starts at 0 and y_0 is the preshaper's;
- L: the inverse of the closed loop as the preshaper already inverts it, linearised on the
  nominal: the deviation δ = Q e is taken as a shift of the desired motion, which needs the
  extra torque δτ_k = M(θ_d,k) δ̈_k+½ (the interval-mean acceleration, as the preshaper holds
  the torque over each period) and so, through the preshaper's stages 2-3, the reference
  change L(δ) = δ + invert_pd(δτ / (K_va K_t) + K_fv δω̂). L is linear in δ: the friction
  lines' Coulomb steps are not differentiated.

With the closed loop from reference to encoder G (linearised) the error evolves as
e_(j+1) = Q (1 − γ G L Q) e_j plus what changes between repetitions; the learning converges
monotonically where |Q(e^iωT)| |1 − γ G(e^iωT) L(e^iωT) Q(e^iωT)| < 1 at every frequency.
With L = G⁻¹ of the model and Q ≈ 1 below the cut-off, the factor is
|1 − γ| where the model holds and |Q| above the cut-off.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ..errors import InputError
from .preshaper import Preshaper, Reference


class LearningLaw:
    """The update c_(j+1) = w Q[c_j + γ L(Q e_j)] for one preshaper and nominal motion.

    Parameters
    ----------
    config : LearningConfig (gain, q_cutoff, q_order, start_ramp)
    preshaper : Preshaper whose stages L inverts (its period is the sample period)
    mass_matrix : (n, 2, 2) kg m², M(θ_d) along the reference's samples
    """

    def __init__(self, config, preshaper: Preshaper, mass_matrix):
        self.config = config
        self.preshaper = preshaper
        self.period = preshaper.period
        nyquist = 0.5 / self.period
        if not 0.0 < config.q_cutoff < nyquist:
            raise InputError(f"learning.q_cutoff: expected a frequency in (0, {nyquist:g}) Hz (below the "
                             f"controller's Nyquist frequency), got {config.q_cutoff!r}")
        from scipy.signal import butter, filtfilt  # here: the preshaper node reads files only

        self._filtfilt = filtfilt
        self.b, self.a = butter(config.q_order, config.q_cutoff, fs=1.0 / self.period)
        self.mass_matrix = np.asarray(mass_matrix, float)
        k = np.arange(len(self.mass_matrix)) * self.period
        ramp = np.clip(k / config.start_ramp, 0.0, 1.0) if config.start_ramp > 0 else np.ones_like(k)
        self.window = (0.5 - 0.5 * np.cos(np.pi * ramp))[:, None]

    @classmethod
    def for_reference(cls, config, preshaper: Preshaper, arm, reference: Reference) -> LearningLaw:
        """The law for `reference`, with the mass matrix of `arm` along its nominal θ_d."""
        return cls(config, preshaper, arm.mass_matrix(reference.theta_d))

    def q_filter(self, x) -> np.ndarray:
        """Q x: the zero-phase low-pass along the samples (axis 0)."""
        x = np.asarray(x, float)
        return self._filtfilt(self.b, self.a, x, axis=0,
                              padlen=min(3 * max(len(self.a), len(self.b)), len(x) - 1))

    def inverse(self, delta) -> np.ndarray:
        """L δ: the reference change (n, 2), rad, that shifts the motion by δ (n, 2), rad."""
        d = np.asarray(delta, float)
        if d.shape != self.mass_matrix.shape[:2]:
            raise InputError(f"learning: error: expected {self.mass_matrix.shape[0]} samples of 2 joints "
                             f"(the reference), got shape {d.shape}")
        T = self.period
        acc = np.zeros_like(d)
        acc[1:-1] = (d[2:] - 2.0 * d[1:-1] + d[:-2]) / T**2
        acc_interval = 0.5 * (acc + np.concatenate([acc[1:], acc[-1:]]))
        torque = np.einsum("kij,kj->ki", self.mass_matrix, acc_interval)
        rate = np.gradient(d, T, axis=0)
        y, _ = self.preshaper.positions_for(d, rate, torque)
        return y

    def update(self, correction, error) -> np.ndarray:
        """c_(j+1) from the correction c_j and the encoder error e_j (both (n, 2), rad)."""
        c = np.asarray(correction, float)
        e = np.asarray(error, float)
        if not np.all(np.isfinite(e)):
            raise InputError("learning: error: non-finite samples (the repetition did not run to its end)")
        return self.window * self.q_filter(c + self.config.gain * self.inverse(self.q_filter(e)))


# --------------------------------------------------------------------------------------
# a correction as a file


def save_correction(path, t, correction, joint_names) -> None:
    """Write the correction (n, 2), rad, at times t (n,) s, as CSV: t_s, <joint>_correction_rad
    (full float precision)."""
    c = np.asarray(correction, float)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["t_s"] + [f"{name}_correction_rad" for name in joint_names])
        for tk, row in zip(np.asarray(t, float), c):
            w.writerow([repr(float(tk))] + [repr(float(v)) for v in row])


def load_correction(path, joint_names, samples: int | None = None) -> np.ndarray:
    """The correction (n, 2), rad, from a file `save_correction` wrote; InputError naming the
    file and the reason when it does not fit (columns, joint names, sample count, values)."""
    path = Path(path)
    try:
        with open(path, newline="") as fh:
            rows = list(csv.reader(fh))
    except OSError as exc:
        raise InputError(f"learning correction file {path}: cannot read it ({exc.strerror})") from None
    expected = ["t_s"] + [f"{name}_correction_rad" for name in joint_names]
    if not rows or rows[0] != expected:
        raise InputError(f"learning correction file {path}: expected the header {','.join(expected)}, got "
                         f"{','.join(rows[0]) if rows else 'an empty file'}")
    try:
        data = np.array([[float(v) for v in row] for row in rows[1:]], float).reshape(-1, 3)
    except ValueError:
        raise InputError(f"learning correction file {path}: rows of three numbers expected") from None
    if not np.all(np.isfinite(data)):
        raise InputError(f"learning correction file {path}: non-finite values")
    if samples is not None and len(data) != samples:
        raise InputError(f"learning correction file {path}: {len(data)} samples, the reference has {samples} "
                         "(learned on another motion, period or settle time)")
    return data[:, 1:]
