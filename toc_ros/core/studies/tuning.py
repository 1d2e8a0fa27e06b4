"""Choosing the PD gains as the paper did: the highest bandwidth that stays well damped.

Per joint the loop of Fig 4 is, for a joint inertia J and torque gain K = K_va K_t,

    J θ̈ = K (K_p e + K_v ė − K_fv θ̇)     ->   J s² + K (K_v + K_fv) s + K K_p

so a target natural frequency ω and damping ζ give K_p = J ω² / K and
K_v = 2 ζ ω J / K − K_fv (the driver's velocity loop already supplies K K_fv of the damping;
the paper: "the derivative gain ... was added to modify the damping ratio determined by the
velocity loop"). At 1 kHz the sampled loop (zero-order hold, the driver's count-difference
velocity, the PD's sampled derivative and its filter) damps less than the continuous design;
`loop_damping` gives the damping of its poles, and `step_test` measures the step response and
any limit cycle at rest on the simulated plant (the poles are reported, not used to choose:
with the derivative filter the least-damped pair is a fast one whose share of the position
response is small, so the measured step says more).

What bounds the bandwidth is, as on the DDA, not the loop's poles but what the loop excites.
The paper's limit was the base frame's structural modes; on the `full` plant with its base
mode (`plant.base`) the step overshoots and, higher up, the loop rings in a limit cycle at
rest. The host's 16-bit encoder bounds it too: the sampled derivative turns each count
(96 µrad) into a velocity command step K_v q / T, i.e. a torque spike K_va K_t K_v q / T,
which grows with ω. `sweep` therefore measures the step, the rest behaviour and the
high-frequency torque noise of a PD run along a trajectory, and `select` keeps the highest ω
that passes all the thresholds below.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..control.preshaper import DriverGains
from ..model.model import build_model
from ..sim.metrics import evaluate
from ..sim.runner import simulate
from ..trajectory import Trajectory

MAX_OVERSHOOT = 0.05  # step overshoot allowed for "well damped"
MAX_REST_TORQUE_RMS = 0.5  # N m: torque oscillation at rest above this is a limit cycle
MAX_NOISE_SHARE = 0.1  # torque noise during the motion, as a share of the rated peak torque


def joint_inertia(model, samples: int = 201) -> np.ndarray:
    """Mean diagonal of the mass matrix along the path, (2,) kg m^2."""
    th = model.path.joint(np.linspace(0.0, model.path.length, samples))
    return np.diagonal(model.arm.mass_matrix(th), axis1=-2, axis2=-1).mean(axis=0)


def design_gains(inertia, torque_gain, kfv, omega: float, zeta: float):
    """(K_p, K_v) per joint for natural frequency ω (rad/s) and damping ζ of the continuous loop."""
    inertia, torque_gain, kfv = (np.asarray(x, float) for x in (inertia, torque_gain, kfv))
    kp = inertia * omega**2 / torque_gain
    kv = np.maximum(2.0 * zeta * omega * inertia / torque_gain - kfv, 0.0)
    return kp, kv


def loop_matrix(inertia, torque_gain, kfv, kp, kv, period, derivative_filter=0.0) -> np.ndarray:
    """State matrix of one sampled joint loop at rest reference (y = 0).

    State (θ, θ̇, θ_{k−1}, e_{k−1}, d_{k−1}); torque held over the period; the driver's
    velocity is (θ_k − θ_{k−1})/T; the PD as in `controller`.
    """
    T, J, K = period, inertia, torque_gain
    a = derivative_filter / (derivative_filter + T)
    # e_k = −θ_k; d_k = a d_{k−1} + (1−a)(e_k − e_{k−1})/T; τ = K (kp e + kv d − kfv (θ_k − θ_{k−1})/T)
    d_row = np.array([-(1 - a) / T, 0.0, 0.0, -(1 - a) / T, a])
    tau = K * (kp * np.array([-1.0, 0, 0, 0, 0]) + kv * d_row
               - kfv * np.array([1.0 / T, 0, -1.0 / T, 0, 0]))
    A = np.zeros((5, 5))
    A[0] = np.array([1.0, T, 0, 0, 0]) + T * T / (2 * J) * tau
    A[1] = np.array([0.0, 1.0, 0, 0, 0]) + T / J * tau
    A[2, 0] = 1.0
    A[3, 0] = -1.0
    A[4] = d_row
    return A


def loop_damping(inertia, torque_gain, kfv, kp, kv, period, derivative_filter=0.0) -> tuple[float, float]:
    """(ζ, ω) of the least-damped pole of the sampled loop (ζ < 0: unstable)."""
    z = np.linalg.eigvals(loop_matrix(inertia, torque_gain, kfv, kp, kv, period, derivative_filter))
    z = z[np.abs(z) > 1e-9]
    s = np.log(z.astype(complex)) / period
    zeta = -s.real / np.abs(s)
    i = int(np.argmin(zeta))
    return float(zeta[i]), float(np.abs(s[i]))


def step_test(model, level: str = "full", amplitude: float = 0.002, duration: float = 0.5) -> dict:
    """Reference step of `amplitude` rad on both joints at mid-path, on the plant at `level`.

    Returns the overshoot per joint (fraction of the settled step), the 2% settling time and
    the torque rms over the last 40% of the run (a limit cycle at rest shows there).
    """
    period = model.config.controller.period
    n = int(round(duration / period)) + 1
    th0 = model.path.joint([0.5 * model.path.length])[0]
    theta = np.tile(th0, (n, 1))
    theta[1:] += amplitude
    z = np.zeros_like(theta)
    sim = simulate(model, "pd", level, trajectory=Trajectory(np.arange(n) * period, theta, z, z, z),
                   settle_time=0.0)
    return step_response(sim.run.t, sim.run.theta - th0, sim.run.torque)


def step_response(t, move, torque) -> dict:
    """Overshoot per joint (a fraction of where the move settles), 2 % settling time and the
    torque rms about its mean over the last 40 % of the intervals, of a step response: times t
    (n,) s from the step, the joints' move (n, joints) rad from where they were at the step, the
    torque (n - 1, joints) N m."""
    final = move[-1]
    over = (move.max(axis=0) - final) / np.abs(final)
    outside = np.abs(move - final) > 0.02 * np.abs(final)
    last = np.where(outside.any(axis=1))[0]
    settle = float(t[last[-1] + 1]) if len(last) else 0.0
    tail = torque[int(0.6 * len(torque)):]
    return {"overshoot": over.tolist(), "settling_time_s": settle,
            "rest_torque_rms_nm": np.sqrt(np.mean((tail - tail.mean(axis=0)) ** 2, axis=0)).tolist()}


def torque_noise(torque, width: int = 9) -> np.ndarray:
    """RMS (2,) of the torque (n, 2) about its moving average over `width` samples, N m."""
    kernel = np.ones(width) / width
    smooth = np.stack([np.convolve(torque[:, j], kernel, mode="same") for j in range(torque.shape[1])],
                      axis=1)
    inner = slice(width, len(torque) - width)
    return np.sqrt(np.mean((torque - smooth)[inner] ** 2, axis=0))


def with_gains(model, kp, kv, derivative_filter: float | None = None):
    """The model with the controller's velocity-mode gains replaced."""
    c = model.config.controller
    c = replace(c, kp=tuple(map(float, kp)), kv=tuple(map(float, kv)),
                derivative_filter=c.derivative_filter if derivative_filter is None else derivative_filter)
    return build_model(replace(model.config, controller=c))


def sweep(model, omegas, zeta: float = 0.8, derivative_filter: float | None = None, level: str = "full",
          trajectory: Trajectory | None = None, progress=None) -> list[dict]:
    """One row per ω: gains, the sampled loop's pole damping, the step test, and (when a
    trajectory is given) the mean tip tracking error of the plain PD on it."""
    drv = DriverGains.from_config(model.config)
    J = joint_inertia(model)
    tau_d = model.config.controller.derivative_filter if derivative_filter is None else derivative_filter
    rows = []
    for omega in omegas:
        kp, kv = design_gains(J, drv.torque_gain, drv.velocity_feedback_gain, omega, zeta)
        damp = [loop_damping(J[j], drv.torque_gain[j], drv.velocity_feedback_gain[j], kp[j], kv[j],
                             model.config.controller.period, tau_d) for j in range(2)]
        m = with_gains(model, kp, kv, tau_d)
        row = {"omega_rad_s": float(omega), "zeta_design": zeta, "derivative_filter_s": tau_d,
               "kp": kp.tolist(), "kv": kv.tolist(),
               "pole_damping": [d[0] for d in damp], "pole_frequency_rad_s": [d[1] for d in damp]}
        row.update(step_test(m, level))
        if trajectory is not None:
            sim = simulate(m, "pd", level, trajectory=trajectory)
            met = evaluate(m, trajectory, sim.run, sim.reference)
            row["pd_mean_tracking_error_mm"] = met["mean_tracking_error_mm"]
            row["pd_saturated_fraction"] = met["saturated_fraction"]
            row["torque_noise_rms_nm"] = torque_noise(sim.run.torque[: len(trajectory)]).tolist()
        noise_limit = MAX_NOISE_SHARE * min(model.config.motor.peak_torque)
        row["well_damped"] = bool(max(row["overshoot"]) <= MAX_OVERSHOOT
                                  and max(row["rest_torque_rms_nm"]) <= MAX_REST_TORQUE_RMS
                                  and max(row.get("torque_noise_rms_nm", [0.0])) <= noise_limit)
        rows.append(row)
        if progress is not None:
            progress(row)
    return rows


def select(rows: list[dict]) -> dict | None:
    """The highest-ω row that is well damped, provided every lower ω is too."""
    best = None
    for row in sorted(rows, key=lambda r: r["omega_rad_s"]):
        if not row["well_damped"]:
            break
        best = row
    return best
