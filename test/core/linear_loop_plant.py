"""Test doubles for the closed-loop tests: a decoupled linear plant with the paper's driver loop,
and synthetic bang-bang trajectories integrated exactly.

Per joint: J θ̈ = τ + friction, with τ held over each period (zero-order hold, integrated
exactly when there is no friction). Velocity mode: τ = K_t K_va (E_dc − K_fv ω̂), with
ω̂_k = (p_k − p_{k−1})/T the driver's encoder difference; torque mode: τ = command.
"""

from __future__ import annotations

import numpy as np

from toc_ros.core.plant.plant import Measurement
from toc_ros.core.trajectory import Trajectory


class LinearPlant:
    def __init__(self, inertia=(1.2, 1.1), period=1e-3, mode="velocity", kva=(2.0, 2.0), kfv=(1.0, 1.0),
                 kt=(10.0, 10.0), friction=None, substeps=20):
        self.J = np.asarray(inertia, float)
        self.period = period
        self.mode = mode
        self.kva, self.kfv, self.kt = (np.asarray(x, float) for x in (kva, kfv, kt))
        self.friction = friction
        self.substeps = substeps

    def _measure(self, torque):
        p = self.theta.copy()
        vel = (p - self._p_prev) / self.period
        self._p_prev = p
        self._vel = vel
        return Measurement(self.t, p, vel, torque, self.theta.copy(), self.theta_dot.copy(),
                           np.zeros(2, bool), 0)

    def reset(self, theta, theta_dot=(0.0, 0.0)):
        self.t = 0.0
        self.theta = np.array(theta, float)
        self.theta_dot = np.array(theta_dot, float)
        self._p_prev = self.theta.copy()
        return self._measure(np.zeros(2))

    def step(self, command):
        command = np.asarray(command, float)
        if self.mode == "velocity":
            tau = self.kt * self.kva * (command - self.kfv * self._vel)
        else:
            tau = command
        T = self.period
        if self.friction is None:
            acc = tau / self.J
            self.theta = self.theta + T * self.theta_dot + 0.5 * T * T * acc
            self.theta_dot = self.theta_dot + T * acc
        else:
            h = T / self.substeps
            for _ in range(self.substeps):  # semi-implicit Euler with the friction lines
                acc = (tau - self.friction.torque(self.theta_dot)) / self.J
                self.theta_dot = self.theta_dot + h * acc
                self.theta = self.theta + h * self.theta_dot
        self.t += T
        return self._measure(tau)


def piecewise_accel(edges, accels, period=1e-3, inertia=(1.2, 1.1), theta0=(0.3, -0.4)):
    """Trajectory with joint accelerations accels[i] (2,) on [edges[i], edges[i+1]), at rest
    after the last edge; θ, θ̇ integrated analytically at the samples, θ̈ the value on the
    right of each sample, torque J θ̈ (the linear plant's rigid-body torque)."""
    edges, accels = np.asarray(edges, float), np.asarray(accels, float)
    n = int(np.ceil(edges[-1] / period - 1e-9)) + 1
    t = np.arange(n) * period
    dt = np.clip(t[:, None] - edges[None, :-1], 0.0, np.diff(edges)[None, :])  # (n, m)
    v0 = np.concatenate([np.zeros((1, 2)), np.cumsum(accels * np.diff(edges)[:, None], axis=0)[:-1]])
    th0 = np.concatenate([np.zeros((1, 2)), np.cumsum(v0[:-1] * np.diff(edges)[:-1, None]
                                                      + 0.5 * accels[:-1] * np.diff(edges)[:-1, None] ** 2,
                                                      axis=0)])
    seg = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, len(accels) - 1)
    tau = np.take_along_axis(dt, seg[:, None], axis=1)[:, 0]
    tau = tau[:, None]
    theta = np.asarray(theta0, float) + th0[seg] + v0[seg] * tau + 0.5 * accels[seg] * tau**2
    theta_dot = v0[seg] + accels[seg] * tau
    theta_ddot = np.where((t < edges[-1] - 1e-12)[:, None], accels[seg], 0.0)
    return Trajectory(t, theta, theta_dot, theta_ddot, theta_ddot * np.asarray(inertia, float))


def bang_bang(tau=100, accel=(8.0, -6.0), **kw):
    """Rest-to-rest: +a on [0, τ), −a on [τ, 3τ), +a on [3τ, 4τ), τ in periods. With τ a
    whole number the switches fall exactly on samples; otherwise between them."""
    a = np.asarray(accel, float)
    period = kw.get("period", 1e-3)
    return piecewise_accel(np.array([0.0, tau, 3 * tau, 4 * tau]) * period, [a, -a, a], **kw)


def closed_form_loop(y, theta0, inertia, kp, kv, period=1e-3, mode="velocity", kva=2.0, kfv=1.0, kt=10.0):
    """Closed loop of the PD (plain backward difference, reset with zero previous error) and the
    linear plant of one joint, in closed form: x_k = A^k x_0 + Σ_i A^(k−1−i) B y_i with the
    state x = (θ, θ̇, θ_{k−1}, e_{k−1}), the arm at rest at θ0 before the first tick.

    Returns θ (n+1,) at the samples and the controller outputs u (n,).
    """
    T, J = period, inertia
    K = kva * kt if mode == "velocity" else 1.0
    f = kfv if mode == "velocity" else 0.0
    c_th, c_p, c_e, c_y = -K * (kp + kv / T + f / T), K * f / T, -K * kv / T, K * (kp + kv / T)
    h, g = T * T / (2 * J), T / J
    A = np.array([[1 + h * c_th, T, h * c_p, h * c_e],
                  [g * c_th, 1.0, g * c_p, g * c_e],
                  [1.0, 0.0, 0.0, 0.0],
                  [-1.0, 0.0, 0.0, 0.0]])
    B = np.array([h * c_y, g * c_y, 0.0, 1.0])
    x0 = np.array([theta0, 0.0, theta0, 0.0])
    n = len(y)
    powers = [np.eye(4)]
    for _ in range(n):
        powers.append(powers[-1] @ A)
    free = np.array([(P @ x0) for P in powers])  # (n+1, 4)
    impulse = np.array([(P @ B) for P in powers[:-1]])  # (n, 4): A^j B
    x = free.copy()
    for comp in range(4):
        x[1:, comp] += np.convolve(impulse[:, comp], y)[:n]
    e = y - x[:-1, 0]
    u = kp * e + kv * (e - x[:-1, 3]) / T
    return x[:, 0], u


def along_path(model, accel=3.0, period=1e-3, fraction=1.0):
    """Bang-bang tip motion along the model's path over `fraction` of its length: tip
    acceleration +accel then -accel (m/s^2), rest to rest; the switch and the end fall between
    samples in general. θ, θ̇, θ̈ from the path's f, f′, f″; torque by inverse dynamics."""
    length = fraction * model.path.length
    half = np.sqrt(length / accel)
    n = int(np.ceil(2 * half / period)) + 1
    t = np.arange(n) * period
    rest = np.clip(2 * half - t, 0.0, None)
    s = np.where(t < half, 0.5 * accel * t**2, length - 0.5 * accel * rest**2)
    sd = np.where(t < half, accel * t, accel * rest)
    sdd = np.where(t < half, accel, np.where(rest > 0, -accel, 0.0))
    ps = model.path.sample(s)
    thd = ps.dtheta * sd[:, None]
    thdd = ps.dtheta * sdd[:, None] + ps.ddtheta * sd[:, None] ** 2
    return Trajectory(t, ps.theta, thd, thdd, model.arm.inverse_dynamics(ps.theta, thd, thdd),
                      s=s, s_dot=sd, s_ddot=sdd)
