"""The planned motion s(t): one piecewise-analytic function of time for s, ṡ and s̈.

The phase-plane profile is a chain of pieces (the grid's cells, split at the splices of
the β- and α-arcs and graded at the rest ends). On a piece of length ℓ the integration
scheme assumes the control linear in the arc length, s̈ = u(σ) = p + q σ with p = u_L and
q = (u_R - u_L)/ℓ (σ = s - s_0), so that x = ṡ² = x_0 + 2pσ + qσ² and the trapezoidal rule
x_1 = x_0 + ℓ (u_L + u_R) is exact. s̈ = p + qσ is a linear ODE with a closed-form
solution (ω² = q, z = qτ², τ = t - t_0):

    σ(τ)  = ṡ_0 τ S(z) + p τ² C(z),       S(z) = sinh √z / √z,  C(z) = (cosh √z - 1)/z
    σ'(τ) = ṡ_0 Ch(z) + p τ S(z),         Ch(z) = cosh √z

(sin and cos for q < 0, and their series at z -> 0). Its first integral is ṡ² = x(σ),
so the motion passes through the profile's nodes at the profile's speeds, and s̈ is the
control whose torque the sweeps kept within the limits at the nodes. The positions, the
velocities and the accelerations of the published trajectory are all samples of this
one function. A piece's duration is the root of σ(τ) = ℓ (Newton from the constant-
acceleration time 2ℓ/(ṡ_0 + ṡ_1), started from the slower end so that the slope at the
root is the faster end's speed).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import PlanningError

_SERIES = 1e-4  # |z| below which S, C, Ch use their Taylor series (error < 1e-17)


def _stumpff(z):
    """Ch(z), S(z), C(z) (see the module docstring), entire in z = q τ²."""
    z = np.asarray(z, float)
    small = np.abs(z) < _SERIES
    zs = np.where(small, z, 0.0)
    ch = 1.0 + zs / 2.0 * (1.0 + zs / 12.0 * (1.0 + zs / 30.0))
    sh = 1.0 + zs / 6.0 * (1.0 + zs / 20.0 * (1.0 + zs / 42.0))
    c = 0.5 + zs / 24.0 * (1.0 + zs / 30.0 * (1.0 + zs / 56.0))
    big = ~small
    if np.any(big):
        zb = z[big]
        w = np.sqrt(np.abs(zb))
        pos = zb > 0.0
        with np.errstate(over="ignore"):
            ch_b = np.where(pos, np.cosh(w), np.cos(w))
            sh_b = np.where(pos, np.sinh(w), np.sin(w)) / w
            half = np.where(pos, np.sinh(0.5 * w), np.sin(0.5 * w))
        ch[big], sh[big], c[big] = ch_b, sh_b, 2.0 * half * half / (w * w)
    return ch, sh, c


def _advance(v0, p, q, tau):
    """σ, σ' after τ on a piece that starts at speed v0 with s̈ = p + qσ."""
    ch, sh, c = _stumpff(q * tau * tau)
    return v0 * tau * sh + p * tau * tau * c, v0 * ch + p * tau * sh


@dataclass(frozen=True)
class PathMotion:
    """s(t) on pieces (arrays (P,)): start s0, length ell, speed² x0 and x1 at the ends,
    s̈ = u_left + (u_right - u_left) σ/ℓ; start times t0 (P + 1,), t0[-1] the motion time."""

    s0: np.ndarray
    ell: np.ndarray
    x0: np.ndarray
    x1: np.ndarray
    u_left: np.ndarray
    u_right: np.ndarray
    t0: np.ndarray
    length: float

    @classmethod
    def from_pieces(cls, cols, length: float, linear: bool = True) -> PathMotion:
        """The motion of the pieces `cols` = (s0, ℓ, x0, x1, u_L, u_R).

        linear: s̈ linear in σ between the pieces' end controls (the trapezoidal scheme), or
        constant (x1 - x0)/(2ℓ) on each piece (a constant-control scheme such as toppra's).
        The control's slope is set from x1 (q = (x1 - x0 - 2 u_L ℓ)/ℓ²) so that ṡ is
        continuous between pieces whatever the rounding of the profile.
        """
        s0, ell, x0, x1, uL, uR = (np.asarray(c, float) for c in cols)
        x0, x1 = np.maximum(x0, 0.0), np.maximum(x1, 0.0)
        if linear:
            q = (x1 - x0 - 2.0 * uL * ell) / (ell * ell)
            uR = uL + q * ell
        else:
            uL = uR = (x1 - x0) / (2.0 * ell)
        dt = _durations(s0, ell, x0, x1, uL, uR)
        return cls(s0, ell, x0, x1, uL, uR, np.concatenate([[0.0], np.cumsum(dt)]), float(length))

    @property
    def duration(self) -> float:
        return float(self.t0[-1])

    def at(self, t):
        """(s, ṡ, s̈) at times t (m,); before 0 at rest at the start, from the motion time on
        at rest at the end (s̈ = 0 there)."""
        t = np.asarray(t, float)
        p = np.clip(np.searchsorted(self.t0, t, side="right") - 1, 0, len(self.s0) - 1)
        tau = np.clip(t - self.t0[p], 0.0, None)
        ell = self.ell[p]
        slope = (self.u_right[p] - self.u_left[p]) / ell
        sig, v = _advance(np.sqrt(self.x0[p]), self.u_left[p], slope, tau)
        sig = np.clip(sig, 0.0, ell)
        s = np.minimum(self.s0[p] + sig, self.length)
        sd = np.maximum(v, 0.0)
        sdd = self.u_left[p] + slope * sig
        done = t >= self.duration
        s[done], sd[done], sdd[done] = self.length, 0.0, 0.0
        return s, sd, sdd

    def state_at(self, s):
        """(x, u) = (ṡ², s̈) of the motion where it passes the arc lengths s (any shape)."""
        s = np.asarray(s, float)
        p = np.clip(np.searchsorted(self.s0, s, side="right") - 1, 0, len(self.s0) - 1)
        sig = np.clip(s - self.s0[p], 0.0, self.ell[p])
        du = (self.u_right - self.u_left)[p]
        w = sig / self.ell[p]
        x = self.x0[p] + 2.0 * self.u_left[p] * sig + du * sig * w
        return np.maximum(x, 0.0), self.u_left[p] + du * w


def _durations(s0, ell, x0, x1, uL, uR):
    """Duration of each piece: the root of σ(τ) = ℓ, from the slower end."""
    v0, v1 = np.sqrt(x0), np.sqrt(x1)
    if np.any(v0 + v1 <= 0.0):
        k = int(np.argmax(v0 + v1 <= 0.0))
        raise PlanningError(f"the profile stops at s={s0[k]:.4f} m (zero speed over a piece)")
    q = (uR - uL) / ell
    rev = v1 < v0  # run the piece backwards from its slower end: s̈ = -u_R + qρ
    v = np.where(rev, v1, v0)
    p = np.where(rev, -uR, uL)
    tau = 2.0 * ell / (v0 + v1)
    for _ in range(30):
        sig, sd = _advance(v, p, q, tau)
        step = (sig - ell) / np.maximum(sd, 1e-300)
        tau_new = np.where(step < tau, tau - step, 0.5 * tau)  # keep τ > 0
        done = np.abs(tau_new - tau) <= 1e-15 * tau
        tau = tau_new
        if np.all(done):
            break
    sig, _ = _advance(v, p, q, tau)
    bad = np.abs(sig - ell) > 1e-9 * ell
    if np.any(bad):
        k = int(np.argmax(bad))
        raise PlanningError(f"the time law of the piece at s={s0[k]:.4f} m does not converge "
                            f"(speeds {v0[k]:.4g} and {v1[k]:.4g} m/s over {ell[k]:.4g} m)")
    return tau
