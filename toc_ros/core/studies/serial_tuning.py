"""The PD gains of a serial arm's torque-mode loop: a sweep of the bandwidth, as for the five-bar.

Per joint the loop is J θ̈ = K_p e + K_v ė (the drive takes the torque command, no velocity loop
of its own), so a natural frequency ω and damping ζ give K_p = J ω², K_v = 2 ζ ω J, with J the
largest M_ii(q) along the path plus the rotor's reflected N² J_r (the joint at its heaviest:
elsewhere the loop is faster and better damped). `tuning.loop_damping` gives the damping of the
sampled loop's poles (1 kHz, torque held over the period, the PD's filtered derivative).

`sweep` measures for each ω on the `SerialPlant`: a reference step (`step_test`: overshoot,
settling, and the torque at rest, where the encoders' counts and the friction could make the
loop ring), and a plain PD run along the optimal plan (joint-space and tool tracking errors,
torque noise, saturation). `select` keeps the highest ω up to which every row is well damped.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..model.serial_model import with_config
from ..sim.serial_runner import simulate_serial
from ..trajectory import Trajectory
from .tuning import design_gains, loop_damping, step_response, torque_noise

MAX_OVERSHOOT = 0.05  # step overshoot allowed for "well damped"
MAX_REST_SHARE = 0.01  # torque oscillation at rest, as a share of the drive's torque limit
MAX_NOISE_SHARE = 0.1  # torque noise during the motion, as a share of the drive's torque limit
STEP = 0.02  # rad: the step test's reference step (above the friction's break-away at 30 rad/s)
HOLD_S, STEP_S = 0.3, 0.4  # s: the arm settles under the PD (gravity sag), then the step


def joint_inertia(model, samples: int = 201) -> np.ndarray:
    """J (n,) kg m²: the largest M_ii(q) along the path plus the reflected rotor N² J_r."""
    q = model.path.joint(np.linspace(0.0, model.path.length, samples))
    p = model.config.plant
    diagonal = np.diagonal(model.arm.mass_matrix(q), axis1=-2, axis2=-1).max(axis=0)
    return diagonal + np.array(p.gear_ratio, float) ** 2 * np.array(p.rotor_inertia, float)


def with_gains(model, kp, kv, derivative_filter: float | None = None):
    """The serial model with the controller's torque-mode gains replaced."""
    c = model.config.controller
    c = replace(c, torque_kp=tuple(map(float, kp)), torque_kv=tuple(map(float, kv)),
                derivative_filter=c.derivative_filter if derivative_filter is None else derivative_filter)
    return with_config(model, replace(model.config, controller=c))


def step_test(model, level: str = "friction", amplitude: float = STEP) -> dict:
    """At mid-path, the PD holds the arm (it settles where the PD's error holds gravity), then the
    reference steps by `amplitude` rad on every joint. Per joint: the overshoot of the step
    (a fraction of where it settles), the 2 % settling time after the step, and the torque rms
    about its mean over the last 40 % of the step (a limit cycle at rest shows there)."""
    period = model.config.controller.period
    hold, n = round(HOLD_S / period), round((HOLD_S + STEP_S) / period) + 1
    q0 = model.path.joint([0.5 * model.path.length])[0]
    theta = np.tile(q0, (n, 1))
    theta[hold:] += amplitude
    z = np.zeros_like(theta)
    sim = simulate_serial(model, "pd", level, settle_time=0.0,
                          trajectory=Trajectory(np.arange(n) * period, theta, z, z, z,
                                                     joint_names=model.arm.joint_names))
    run = sim.run
    return step_response(run.t[hold:] - run.t[hold], run.theta[hold:] - run.theta[hold], run.torque[hold:])


def sweep(model, omegas, zeta: float = 1.0, derivative_filter: float | None = None,
          level: str = "friction", trajectory: Trajectory | None = None, progress=None) -> list[dict]:
    """One row per ω: the gains, the sampled loop's pole damping, the step test, and (with a
    trajectory) the plain PD's run along it: joint-space and tool tracking errors, the torque
    noise per joint and the saturated share."""
    J = joint_inertia(model)
    cfg = model.config.controller
    tau_d = cfg.derivative_filter if derivative_filter is None else derivative_filter
    limit = np.array(model.config.plant.torque_limit, float)
    rows = []
    for omega in omegas:
        kp, kv = design_gains(J, np.ones_like(J), np.zeros_like(J), omega, zeta)
        damp = [loop_damping(J[j], 1.0, 0.0, kp[j], kv[j], cfg.period, tau_d) for j in range(len(J))]
        m = with_gains(model, kp, kv, tau_d)
        row = {"omega_rad_s": float(omega), "zeta_design": zeta, "derivative_filter_s": tau_d,
               "inertia_kg_m2": J.tolist(), "kp": kp.tolist(), "kv": kv.tolist(),
               "pole_damping": [d[0] for d in damp], "pole_frequency_rad_s": [d[1] for d in damp]}
        row.update(step_test(m, level))
        if trajectory is not None:
            sim = simulate_serial(m, "pd", level, trajectory=trajectory)
            joint, tool = sim.meta["joint_metrics"], sim.meta["tool_metrics"]
            row["pd_mean_tracking_error_rad"] = joint["mean_tracking_error_rad"]
            row["pd_mean_tool_tracking_error_mm"] = tool.get("mean_tool_tracking_error_mm")
            row["pd_saturated_fraction"] = float(sim.run.saturated.any(axis=1).mean())
            row["torque_noise_rms_nm"] = torque_noise(sim.run.torque[: len(trajectory)]).tolist()
        noise = np.array(row.get("torque_noise_rms_nm", np.zeros_like(limit)))
        row["well_damped"] = bool(max(row["overshoot"]) <= MAX_OVERSHOOT
                                  and np.all(np.array(row["rest_torque_rms_nm"]) <= MAX_REST_SHARE * limit)
                                  and np.all(noise <= MAX_NOISE_SHARE * limit))
        rows.append(row)
        if progress is not None:
            progress(row)
    return rows
