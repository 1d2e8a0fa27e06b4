"""Tracking metrics of a run (paper §6): tip tracking and geometric errors, torques, saturation.

- tracking error: |x_tip(t) − x_tip,d(t)|, the actual tip against the nominal tip at the same
  time, over the motion 0 <= t <= t_f;
- geometric error: distance from the actual tip to the nominal path curve (the closest point
  of the curve, not the same-time point), over the same samples;
- joint errors |θ_i(t) − θ_d,i(t)| per joint (the paper's "tracking error 1, 2");
- torques per joint: the target (nominal, friction-compensated when the preshaper added it),
  the actual motor torque, their difference (RMS, overshoot beyond the target's peak, and the
  delay that best aligns the two);
- saturation: the fraction of control periods, and the time, with a limit active.

Everything is computed from arrays (`tip_errors`, `torque_metrics`), so a streaming evaluator
can use the same functions; `evaluate` applies them to a `RunResult`.
"""

from __future__ import annotations

import numpy as np

from .trajectory import Trajectory

MAX_LAG_S = 0.05  # delays searched when aligning actual and target torques


def nominal_at(trajectory: Trajectory, t) -> np.ndarray:
    """Nominal joint positions (n, 2) at times t (n,) s, linear between samples, held at the ends."""
    t = np.asarray(t, float)
    return np.stack([np.interp(t, trajectory.t, trajectory.theta[:, j]) for j in range(2)], axis=-1)


def tip_errors(model, theta, theta_d) -> tuple[np.ndarray, np.ndarray]:
    """Tracking and geometric errors (n,) in m of actual joint positions theta (n, 2) against
    nominal theta_d (n, 2)."""
    tip = model.arm.forward_kinematics(np.asarray(theta, float))
    tip_d = model.arm.forward_kinematics(np.asarray(theta_d, float))
    return np.linalg.norm(tip - tip_d, axis=-1), model.path.distance_to_path(tip)


def torque_lag(actual, target, period: float, max_lag: float = MAX_LAG_S) -> np.ndarray:
    """Delay (2,) in s by which `actual` (n, 2) best matches `target` (n, 2) in the RMS sense
    (0 .. max_lag in whole periods)."""
    n = len(actual)
    lags = np.arange(0, max(1, min(int(round(max_lag / period)), n // 2)) + 1)
    out = np.zeros(actual.shape[1])
    for j in range(actual.shape[1]):
        rms = [np.mean((actual[lag:, j] - target[: n - lag, j]) ** 2) for lag in lags]
        out[j] = lags[int(np.argmin(rms))] * period
    return out


def torque_metrics(actual, target, saturated, period: float) -> dict:
    """Per-joint torque comparison and saturation over the interval arrays (n, 2)."""
    actual, target = np.asarray(actual, float), np.asarray(target, float)
    saturated = np.asarray(saturated, bool)
    diff = actual - target
    return {
        "max_abs_motor_torque_nm": np.abs(actual).max(axis=0).tolist(),
        "max_abs_nominal_torque_nm": np.abs(target).max(axis=0).tolist(),
        "rms_torque_difference_nm": np.sqrt(np.mean(diff**2, axis=0)).tolist(),
        "max_abs_torque_difference_nm": np.abs(diff).max(axis=0).tolist(),
        "torque_overshoot_nm": (np.abs(actual).max(axis=0) - np.abs(target).max(axis=0)).tolist(),
        "torque_lag_ms": (1e3 * torque_lag(actual, target, period)).tolist(),
        "saturated_fraction": float(np.mean(np.any(saturated, axis=1))) if len(saturated) else 0.0,
        "saturated_time_s": (saturated.sum(axis=0) * period).tolist(),
    }


def evaluate(model, trajectory: Trajectory, run, reference=None) -> dict:
    """Metrics of a `RunResult` against its nominal `trajectory`.

    Errors are taken over the motion, 0 <= t <= t_f (the paper's "along the path"); the final
    error is the one at the end of the run (after settling). The torque target is the
    reference's T_d when given (what the preshaper asked the motors for), else the nominal u_d.

    Returns a dict of plain floats and lists (JSON-ready), lengths in mm, torques in N m.
    """
    t_f = trajectory.duration
    period = float(run.t[1] - run.t[0])
    k = run.t <= t_f + 1e-9 * max(1.0, t_f)
    theta_d = nominal_at(trajectory, run.t)
    track, geom = tip_errors(model, run.theta[k], theta_d[k])
    joint = np.abs(run.theta[k] - theta_d[k])
    ki = run.t[:-1] < t_f - 1e-9 * max(1.0, t_f)  # intervals [t_k, t_k+1) within the motion
    if reference is not None:
        n_ref = len(reference.T_d)
        idx = np.minimum(np.arange(len(run.torque)), n_ref - 1)
        target = np.where((np.arange(len(run.torque)) < n_ref)[:, None], reference.T_d[idx], 0.0)
    else:
        idx = np.minimum(np.arange(len(run.torque)), len(trajectory.t) - 1)
        target = np.where((np.arange(len(run.torque)) < len(trajectory.t))[:, None],
                          trajectory.torque[idx], 0.0)
    final_track, _ = tip_errors(model, run.theta[-1:], theta_d[-1:])
    out = {
        "mean_tracking_error_mm": 1e3 * float(track.mean()),
        "max_tracking_error_mm": 1e3 * float(track.max()),
        "mean_geometric_error_mm": 1e3 * float(geom.mean()),
        "max_geometric_error_mm": 1e3 * float(geom.max()),
        "final_tracking_error_mm": 1e3 * float(final_track[0]),
        "mean_joint_error_mrad": (1e3 * joint.mean(axis=0)).tolist(),
        "max_joint_error_mrad": (1e3 * joint.max(axis=0)).tolist(),
        "motion_time_s": float(t_f),
        "simulated_time_s": float(run.t[-1] - run.t[0]),
    }
    out.update(torque_metrics(run.torque[ki], target[ki], run.saturated[ki], period))
    return out


def error_series(model, trajectory: Trajectory, run) -> dict:
    """Per-sample tracking and geometric errors (m) over the whole run, for plots and CSV."""
    track, geom = tip_errors(model, run.theta, nominal_at(trajectory, run.t))
    return {"tracking_error": track, "geometric_error": geom}
