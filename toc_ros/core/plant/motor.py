"""Yokogawa direct-drive motor: three Y-connected phases (paper eq. 17-18).

Per phase j ∈ {A, B, C} with φ = 0, −2π/3, +2π/3 and electrical angle x = N θ:

    L di_j/dt + R i_j = V_j + ω K_b f_j(θ)                                   (17)
    T = −K_t Σ_j i_j f_j(θ)                                                  (18)
    f_j = sin(x + φ_j) + k₅ sin(5 (x + φ_j))        (flux distribution, fifth harmonic k₅)

With consistent SI units K_b (V s/rad) and K_t (N m/A) are one constant: the power the
back EMF takes out of the windings, −ω K_b Σ f_j i_j, is then exactly the mechanical power
T ω. The phases are Y-connected (Σ i_j = 0), so the state is the amplitude-invariant Clarke
pair (i_α, i_β) = (i_A, (i_B − i_C)/√3) and Σ_j a_j b_j = (3/2)(a_α b_α + a_β b_β):
f_αβ = (sin x + k₅ sin 5x, −cos x + k₅ cos 5x), T = −(3/2) K_t (i_α f_α + i_β f_β).

Over a step of length h with the voltage and the back EMF held, each current relaxes
exactly (exponential integration): the electrical time constant L/R is about the control
period, so an explicit step would not do.

The step is the compiled kernel `motor_step` (numba), with `motor_coefficients` for its
step length and `flux_shape`; `Motor` holds one motor's constants and calls them.
"""

from __future__ import annotations

import math

from numba import njit


class Motor:
    """Electrical model of one motor.

    Parameters
    ----------
    torque_constant : float
        K_t = K_b, N m/A.
    resistance, inductance : float
        Per phase, Ω and H.
    teeth : int
        Rotor teeth N.
    harmonic : float
        Fifth-harmonic share k₅ of the flux distribution.

    Examples
    --------
    >>> m = Motor(5.0, 3.0, 3e-3, 100, 0.0)
    >>> ia, ib = -2.0 / 3.0 * 2.0 * math.sin(0.3), 2.0 / 3.0 * 2.0 * math.cos(0.3)
    >>> round(m.torque(ia, ib, 0.3 / 100), 9)      # commutated 2 A -> K_t i = 10 N m
    10.0
    """

    def __init__(self, torque_constant: float, resistance: float, inductance: float, teeth: int,
                 harmonic: float):
        self.K = float(torque_constant)
        self.R = float(resistance)
        self.L = float(inductance)
        self.N = int(teeth)
        self.k5 = float(harmonic)

    def shape(self, theta: float) -> tuple[float, float]:
        """Flux distribution f_αβ at rotor angle θ (rad)."""
        return flux_shape(self.N * theta, self.k5)

    def torque(self, ia: float, ib: float, theta: float) -> float:
        """Torque (N m) of αβ currents (A) at rotor angle θ (rad), eq. 18."""
        fa, fb = self.shape(theta)
        return -1.5 * self.K * (ia * fa + ib * fb)

    def magnetic_energy(self, ia: float, ib: float) -> float:
        """Σ_j ½ L i_j² (J)."""
        return magnetic_energy(self.L, ia, ib)

    def step(self, ia: float, ib: float, va: float, vb: float, theta: float, omega: float,
             h: float) -> tuple[float, ...]:
        """Advance the currents over h seconds, phase voltages (va, vb) V and the back EMF at
        rotor angle θ (rad) and speed ω (rad/s) held; exact for held inputs.

        Returns (i_α, i_β) at the end (A), the mean torque (N m), the electrical energy taken
        from the inverter (J) and the copper loss (J) over the step, as a plain tuple.
        """
        e, m, q = motor_coefficients(self.L, self.R, h)
        return motor_step(self.K, self.R, float(self.N), self.k5, e, m, q, ia, ib, va, vb, theta, omega, h)


@njit(cache=True)
def flux_shape(x, k5):
    """Flux distribution f_αβ = (sin x + k₅ sin 5x, k₅ cos 5x − cos x) at electrical angle x."""
    return math.sin(x) + k5 * math.sin(5.0 * x), k5 * math.cos(5.0 * x) - math.cos(x)


@njit(cache=True)
def magnetic_energy(L, ia, ib):
    """Σ_j ½ L i_j² (J) of αβ currents (A), inductance L (H) per phase."""
    return 0.75 * L * (ia * ia + ib * ib)


@njit(cache=True)
def motor_coefficients(L, R, h):
    """Exact-step factors over h s: e = exp(−h R/L), the mean m of the decaying part and q,
    with ∫ (c + d e^{−t/τ})² dt = c² h + 2 c d m h + d² q h."""
    tau = L / R
    e = math.exp(-h / tau)
    m = (1.0 - e) * tau / h
    q = (1.0 - e * e) * tau / (2.0 * h)
    return e, m, q


@njit(cache=True)
def motor_step(K, R, N, k5, e, m, q, ia, ib, va, vb, theta, omega, h):
    """One exact step of h s of a motor (K_t = K_b = K, R, N teeth, harmonic k₅; e, m, q from
    `motor_coefficients(L, R, h)`) from αβ currents (ia, ib) under held phase voltages
    (va, vb) and the back EMF at rotor angle θ and speed ω: (i_α, i_β) at the end, the mean
    torque, the electrical energy in and the copper loss over the step."""
    fa, fb = flux_shape(N * theta, k5)
    wk = omega * K
    ca, cb = (va + wk * fa) / R, (vb + wk * fb) / R  # steady currents
    da, db = ia - ca, ib - cb
    mean_a, mean_b = ca + da * m, cb + db * m
    torque = -1.5 * K * (mean_a * fa + mean_b * fb)
    energy_in = 1.5 * h * (va * mean_a + vb * mean_b)
    copper = 1.5 * R * h * (ca * ca + cb * cb + 2.0 * m * (ca * da + cb * db) + q * (da * da + db * db))
    return ca + da * e, cb + db * e, torque, energy_in, copper
