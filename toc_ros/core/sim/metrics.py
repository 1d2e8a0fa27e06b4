"""Tracking metrics of a run (paper §6): tip tracking and geometric errors, torques, saturation.

- tracking error: |x_tip(t) − x_tip,d(t)|, the actual tip against the nominal tip at the same
  time, over the motion 0 <= t <= t_f;
- geometric error: distance from the actual tip to the nominal path curve (the closest point
  of the curve, not the same-time point), over the same samples;
- joint errors |θ_i(t) − θ_d,i(t)| per joint (the paper's "tracking error 1, 2");
- torques per joint, two comparisons:
  * the motor torque (what the plant's motors produced) against the torque the loop was asked
    for, T_d (the nominal u_d, plus the friction model when the preshaper compensated it):
    RMS and largest difference;
  * the applied torque, i.e. the rigid-body inverse dynamics of the actual motion (what the
    paper plots as "actual torque", Figs 14, 18, 20: motor torque minus what friction took),
    against the nominal u_d: the largest values, the overshoot beyond the nominal's peak and
    the delay that best aligns the two (the paper's "trailing"). The applied torque is taken
    as a centred 5 ms mean (`SMOOTH_SAMPLES`): the host encoder's counts put a torque noise of
    a few N m at the sample rate on the motor torque, which would otherwise set the peaks;
- saturation: the fraction of control periods, and the time, with a limit active;
- overshoot after each switch of the nominal torque (paper Figs 14, 20: the PD's actual torque
  overshoots to about ±15 N m after each switch of the ±10 N m bang-bang plan; preshaping
  leaves small ones): `torque_switches` finds the switches, `switch_overshoots` the largest
  excursion of the applied torque beyond the new nominal after each.

Everything is computed from arrays (`tip_errors`, `applied_torque`, `torque_metrics`), so a
streaming evaluator can use the same functions; `evaluate` applies them to a `RunResult`.
"""

from __future__ import annotations

import numpy as np

from ..trajectory import Trajectory

MAX_LAG_S = 0.05  # delays searched when aligning actual and target torques
SMOOTH_SAMPLES = 5  # centred moving mean of the applied torque (samples)
SWITCH_RAMP_SAMPLES = 5  # a switch: the nominal jumps by more than SWITCH_JUMP_SHARE of its range
SWITCH_JUMP_SHARE = 0.25  # within this many samples
SWITCH_WINDOW_S = 0.03  # overshoot searched this long after a switch (or up to the next switch)


def in_motion(trajectory: Trajectory, run) -> np.ndarray:
    """The samples of `run` (bool, (n+1,)) within the motion, 0 <= t <= t_f (to rounding)."""
    t_f = trajectory.duration
    return run.t <= t_f + 1e-9 * max(1.0, t_f)


def nominal_at(trajectory: Trajectory, t) -> np.ndarray:
    """Nominal joint positions (m, n) at times t (m,) s, linear between samples, held at the ends."""
    t = np.asarray(t, float)
    theta = trajectory.theta
    return np.stack([np.interp(t, trajectory.t, theta[:, j]) for j in range(theta.shape[1])], axis=-1)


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


def applied_torque(model, theta, theta_dot, period: float) -> np.ndarray:
    """Rigid-body torque (n, 2) that produced the motion over each interval of the samples
    theta, theta_dot (n+1, 2): inverse dynamics at the interval's midpoint with the mean
    acceleration (θ̇_k+1 − θ̇_k)/T, i.e. the torque whose impulse changed the momentum."""
    theta, theta_dot = np.asarray(theta, float), np.asarray(theta_dot, float)
    mid, vmid = 0.5 * (theta[1:] + theta[:-1]), 0.5 * (theta_dot[1:] + theta_dot[:-1])
    return model.arm.inverse_dynamics(mid, vmid, np.diff(theta_dot, axis=0) / period)


def smooth(x, width: int = SMOOTH_SAMPLES) -> np.ndarray:
    """Centred moving mean (n, 2) over `width` samples, shrinking at the ends."""
    x = np.asarray(x, float)
    kernel = np.ones(width)
    num = np.stack([np.convolve(x[:, j], kernel, mode="same") for j in range(x.shape[1])], axis=1)
    den = np.convolve(np.ones(len(x)), kernel, mode="same")[:, None]
    return num / den


def torque_metrics(motor, target, applied, nominal, saturated, period: float) -> dict:
    """Per-joint torque comparisons and saturation over interval arrays (n, 2), N m.

    motor vs target (T_d): what the motors gave against what the loop asked for;
    applied (rigid-body torque of the actual motion, smoothed) vs nominal (u_d): the paper's
    comparison.
    """
    motor, target, applied, nominal = (np.asarray(a, float) for a in (motor, target, applied, nominal))
    saturated = np.asarray(saturated, bool)
    diff = motor - target
    return {
        "max_abs_motor_torque_nm": np.abs(motor).max(axis=0).tolist(),
        "max_abs_target_torque_nm": np.abs(target).max(axis=0).tolist(),
        "rms_torque_difference_nm": np.sqrt(np.mean(diff**2, axis=0)).tolist(),
        "max_abs_torque_difference_nm": np.abs(diff).max(axis=0).tolist(),
        "max_abs_nominal_torque_nm": np.abs(nominal).max(axis=0).tolist(),
        "max_abs_applied_torque_nm": np.abs(applied).max(axis=0).tolist(),
        "applied_torque_overshoot_nm": (np.abs(applied).max(axis=0) - np.abs(nominal).max(axis=0)).tolist(),
        "rms_applied_torque_difference_nm": np.sqrt(np.mean((applied - nominal) ** 2, axis=0)).tolist(),
        "torque_lag_ms": (1e3 * torque_lag(applied, nominal, period)).tolist(),
        "saturated_fraction": float(np.mean(np.any(saturated, axis=1))) if len(saturated) else 0.0,
        "saturated_time_s": (saturated.sum(axis=0) * period).tolist(),
    }


def torque_switches(nominal, ramp: int = SWITCH_RAMP_SAMPLES,
                    share: float = SWITCH_JUMP_SHARE) -> list[list[tuple[int, float]]]:
    """Switches of the nominal torque (n, 2), per joint: (index, jump in N m) of each.

    Rule: the nominal u of a joint changes by more than `share` of its range over the samples
    (max u − min u) between samples k and k + ramp. A time-optimal plan holds one joint at a
    limit at a time: at a switch a joint jumps between a limit and the torque the other
    joint's limit leaves it (about half the limit range), or between the two limits; with
    the default share a plan at ±10 N m that reaches both limits switches at jumps of more
    than 5 N m in 5 ms, and the smooth parts (under 2 N m in 5 ms) do not count. Each run of
    such k is one switch; its index is the sample after the largest one-sample change of the
    run (where the new level starts), its jump u(end of the run + ramp) − u(start of the
    run), i.e. new level − old level.
    """
    nominal = np.asarray(nominal, float)
    n = len(nominal)
    out = []
    for j in range(nominal.shape[1]):
        u = nominal[:, j]
        switches = []
        width = min(ramp, n - 1)
        if width >= 1:
            big = np.abs(u[width:] - u[:-width]) > share * (u.max() - u.min())
            edges = np.flatnonzero(np.diff(np.concatenate(([0], big.astype(np.int8), [0]))))
            for a, b in zip(edges[::2], edges[1::2] - 1):  # run of k: a..b
                end = b + width
                step = a + int(np.argmax(np.abs(np.diff(u[a:end + 1]))))
                switches.append((step + 1, float(u[end] - u[a])))
        out.append(switches)
    return out


def switch_overshoots(actual, nominal, period: float, window: float = SWITCH_WINDOW_S,
                      ramp: int = SWITCH_RAMP_SAMPLES, share: float = SWITCH_JUMP_SHARE) -> list[list[dict]]:
    """Per joint, per switch of `nominal` (`torque_switches`), the overshoot of `actual`.

    actual, nominal : (n, 2) N m on the same samples, `period` s apart. After a switch at
    index k with jump J (new − old level), the overshoot is the largest excursion of the
    actual beyond the nominal in the direction of the jump, max sign(J) (actual − nominal),
    over the samples k .. k + window / period (stopping before the joint's next switch), and
    0 when the actual stays short of the nominal. Each switch gives time_s (of index k),
    jump_nm, overshoot_nm, fraction (overshoot / |J|), peak_time_s and peak_nm (the actual
    torque at the peak).
    """
    actual, nominal = np.asarray(actual, float), np.asarray(nominal, float)
    span = max(1, int(round(window / period)))
    out = []
    for j, switches in enumerate(torque_switches(nominal, ramp, share)):
        rows = []
        for i, (k, jump) in enumerate(switches):
            following = switches[i + 1][0] if i + 1 < len(switches) else len(actual)
            stop = min(k + span + 1, following, len(actual))
            excess = np.sign(jump) * (actual[k:stop, j] - nominal[k:stop, j])
            p = k + int(np.argmax(excess))
            over = max(float(excess.max()), 0.0)
            rows.append({"time_s": k * period, "jump_nm": jump, "overshoot_nm": over,
                         "fraction": over / abs(jump), "peak_time_s": p * period,
                         "peak_nm": float(actual[p, j])})
        out.append(rows)
    return out


def switch_metrics(overshoots: list[list[dict]]) -> dict:
    """Summary of `switch_overshoots`: switches per joint, mean and largest overshoot (N m)
    and mean fraction of the jump over the switches of both joints (0 without switches)."""
    flat = [r for joint in overshoots for r in joint]
    over = [r["overshoot_nm"] for r in flat]
    return {"switch_count": [len(joint) for joint in overshoots],
            "mean_switch_overshoot_nm": float(np.mean(over)) if flat else 0.0,
            "max_switch_overshoot_nm": float(max(over)) if flat else 0.0,
            "mean_switch_overshoot_fraction": float(np.mean([r["fraction"] for r in flat])) if flat else 0.0}


def _per_interval(samples, n: int) -> np.ndarray:
    """Sample array padded with zeros (rest, zero torque) or cut to n rows."""
    out = np.zeros((n,) + samples.shape[1:])
    m = min(n, len(samples))
    out[:m] = samples[:m]
    return out


def torque_series(model, trajectory: Trajectory, run, reference=None) -> dict:
    """Per-interval torques (n, 2), N m: nominal u_d, target T_d (the reference's, else the
    nominal), motor (the plant's), applied (rigid-body torque of the motion, smoothed)."""
    n = len(run.torque)
    period = float(run.t[1] - run.t[0])
    nominal = _per_interval(np.asarray(trajectory.meta.get("rigid_torque", trajectory.torque), float), n)
    target = _per_interval(reference.T_d if reference is not None else trajectory.torque, n)
    applied = smooth(applied_torque(model, run.theta, run.theta_dot, period))
    return {"nominal": nominal, "target": target, "motor": np.asarray(run.torque), "applied": applied}


def evaluate(model, trajectory: Trajectory, run, reference=None) -> dict:
    """Metrics of a `RunResult` against its nominal `trajectory`.

    Errors are taken over the motion, 0 <= t <= t_f (the paper's "along the path"); the final
    error is the one at the end of the run (after settling). The torque target is the
    reference's T_d when given (what the preshaper asked the motors for), else the nominal.
    The overshoot after each switch compares the applied torque (the paper's "actual") with
    the nominal u_d over the motion.

    Returns a dict of plain floats and lists (JSON-ready), lengths in mm, torques in N m.
    """
    t_f = trajectory.duration
    period = float(run.t[1] - run.t[0])
    k = in_motion(trajectory, run)
    theta_d = nominal_at(trajectory, run.t)
    track, geom = tip_errors(model, run.theta[k], theta_d[k])
    joint = np.abs(run.theta[k] - theta_d[k])
    ki = run.t[:-1] < t_f - 1e-9 * max(1.0, t_f)  # intervals [t_k, t_k+1) within the motion
    tq = torque_series(model, trajectory, run, reference)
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
    out.update(torque_metrics(tq["motor"][ki], tq["target"][ki], tq["applied"][ki], tq["nominal"][ki],
                              run.saturated[ki], period))
    out.update(switch_metrics(switch_overshoots(tq["applied"][ki], tq["nominal"][ki], period)))
    return out


def joint_metrics(trajectory: Trajectory, run) -> dict:
    """Joint-space tracking errors of a run of any number of joints against its nominal, over the
    motion 0 <= t <= t_f (rad): per joint the mean and largest |θ_j(t) − θ_d,j(t)|, and overall
    the mean and largest joint-space distance ‖θ(t) − θ_d(t)‖ (2-norm over the joints); the
    final distance at the end of the run (after settling). JSON-ready plain floats and lists."""
    k = in_motion(trajectory, run)
    error = run.theta - nominal_at(trajectory, run.t)
    joint = np.abs(error[k])
    distance = np.linalg.norm(error, axis=1)
    return {
        "mean_joint_error_rad": joint.mean(axis=0).tolist(),
        "max_joint_error_rad": joint.max(axis=0).tolist(),
        "mean_tracking_error_rad": float(distance[k].mean()),
        "max_tracking_error_rad": float(distance[k].max()),
        "final_tracking_error_rad": float(distance[-1]),
        "motion_time_s": float(trajectory.duration),
        "simulated_time_s": float(run.t[-1] - run.t[0]),
    }


TOOL_CURVE_SAMPLES = 20001  # tool path polyline: points along s (chords of about 0.1 mm here)
NEAREST_VERTICES = 4  # a point's distance is searched on the segments at its nearest vertices


def distance_to_polyline(points, vertices) -> np.ndarray:
    """Distance (m,) from each of the points (m, 3) to the polyline through `vertices` (k, 3):
    the closest of the segments that meet at the point's `NEAREST_VERTICES` nearest vertices
    (exact where the polyline does not pass closer elsewhere between its vertices, as for a
    polyline dense against the distances)."""
    from scipy.spatial import cKDTree

    points, vertices = np.asarray(points, float), np.asarray(vertices, float)
    _, idx = cKDTree(vertices).query(points, k=min(NEAREST_VERTICES, len(vertices)))
    idx = np.asarray(idx).reshape(len(points), -1)
    best = np.full(len(points), np.inf)
    for starts in (idx - 1, idx):  # the segment ending at each near vertex and the one starting there
        first = np.clip(starts, 0, len(vertices) - 2)
        a, b = vertices[first], vertices[first + 1]
        ab = b - a
        u = np.clip(np.einsum("mkj,mkj->mk", points[:, None] - a, ab) /
                    np.maximum(np.einsum("mkj,mkj->mk", ab, ab), 1e-300), 0.0, 1.0)
        d = np.linalg.norm(points[:, None] - (a + u[..., None] * ab), axis=-1)
        best = np.minimum(best, d.min(axis=1))
    return best


def tool_metrics(arm, path, trajectory: Trajectory, run) -> dict:
    """The tool point's errors over the motion 0 <= t <= t_f (mm), for a serial arm with a tool
    frame: tracking |p(θ(t)) − p(θ_d(t))| and geometric, the distance from p(θ(t)) to the
    nominal tool path p(q(s)), 0 <= s <= L (a polyline of `TOOL_CURVE_SAMPLES` points); the final
    tracking error at the end of the run. Empty when the arm has no tool frame."""
    if arm.tool_frame is None:
        return {}
    k = in_motion(trajectory, run)
    tool = arm.tool_positions(run.theta)
    track = np.linalg.norm(tool - arm.tool_positions(nominal_at(trajectory, run.t)), axis=1)
    curve = arm.tool_positions(path.joint(np.linspace(0.0, path.length, TOOL_CURVE_SAMPLES)))
    geom = distance_to_polyline(tool[k], curve)
    return {"tool_frame": arm.tool_frame,
            "mean_tool_tracking_error_mm": 1e3 * float(track[k].mean()),
            "max_tool_tracking_error_mm": 1e3 * float(track[k].max()),
            "mean_tool_geometric_error_mm": 1e3 * float(geom.mean()),
            "max_tool_geometric_error_mm": 1e3 * float(geom.max()),
            "final_tool_tracking_error_mm": 1e3 * float(track[-1])}


def error_series(model, trajectory: Trajectory, run) -> dict:
    """Per-sample tracking and geometric errors (m) over the whole run, for plots and CSV."""
    track, geom = tip_errors(model, run.theta, nominal_at(trajectory, run.t))
    return {"tracking_error": track, "geometric_error": geom}
