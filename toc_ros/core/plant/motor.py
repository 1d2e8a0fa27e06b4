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
"""

from __future__ import annotations

import math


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
        self._h = None

    def shape(self, theta: float) -> tuple[float, float]:
        """Flux distribution f_αβ at rotor angle θ (rad)."""
        x = self.N * theta
        return (math.sin(x) + self.k5 * math.sin(5.0 * x), -math.cos(x) + self.k5 * math.cos(5.0 * x))

    def torque(self, ia: float, ib: float, theta: float) -> float:
        """Torque (N m) of αβ currents (A) at rotor angle θ (rad), eq. 18."""
        fa, fb = self.shape(theta)
        return -1.5 * self.K * (ia * fa + ib * fb)

    def magnetic_energy(self, ia: float, ib: float) -> float:
        """Σ_j ½ L i_j² (J)."""
        return 0.75 * self.L * (ia * ia + ib * ib)

    def _coefficients(self, h: float):
        if self._h != h:
            tau = self.L / self.R
            e = math.exp(-h / tau)
            m = (1.0 - e) * tau / h  # mean of the decaying part over the step
            # ∫ (c + d e^{-t/τ})² dt = c² h + 2 c d m h + d² q h
            q = (1.0 - e * e) * tau / (2.0 * h)
            self._h, self._c = h, (e, m, q)
        return self._c

    def step(self, ia: float, ib: float, va: float, vb: float, theta: float, omega: float,
             h: float) -> tuple[float, ...]:
        """Advance the currents over h seconds, phase voltages (va, vb) V and the back EMF at
        rotor angle θ (rad) and speed ω (rad/s) held; exact for held inputs.

        Returns (i_α, i_β) at the end (A), the mean torque (N m), the electrical energy taken
        from the inverter (J) and the copper loss (J) over the step, as a plain tuple.
        """
        e, m, q = self._c if h == self._h else self._coefficients(h)
        x = self.N * theta
        k5 = self.k5
        fa = math.sin(x) + k5 * math.sin(5.0 * x)  # = shape(theta), inlined for speed
        fb = k5 * math.cos(5.0 * x) - math.cos(x)
        wk = omega * self.K
        R = self.R
        ca, cb = (va + wk * fa) / R, (vb + wk * fb) / R  # steady currents
        da, db = ia - ca, ib - cb
        mean_a, mean_b = ca + da * m, cb + db * m
        torque = -1.5 * self.K * (mean_a * fa + mean_b * fb)
        energy_in = 1.5 * h * (va * mean_a + vb * mean_b)
        copper = 1.5 * R * h * (ca * ca + cb * cb + 2.0 * m * (ca * da + cb * db)
                                + q * (da * da + db * db))
        return ca + da * e, cb + db * e, torque, energy_in, copper
