"""What a closed-loop run reports: its time series as named columns (CSV) and its summary.

One definition for `toc-ros simulate` (`--csv`, `--json`) and the evaluator node (run.csv,
summary.json). Both have the nominal trajectory, the `RunResult` and the torque T_d the
loop asked the motors for (the preshaped reference's; the evaluator reads it as the
reference message's effort); what else a run knows comes in as labels.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from ..columns import write_columns
from .metrics import error_series, evaluate, nominal_at, torque_series


def _reference(target_torque):
    """The metrics read a reference's T_d only; None: the nominal torque is the target."""
    return None if target_torque is None else SimpleNamespace(T_d=np.asarray(target_torque, float))


def run_columns(model, trajectory, run, target_torque=None, encoder: bool = True) -> dict:
    """Time series of a run, one row per control period (interval quantities over [t, t + T)).

    Parameters
    ----------
    model : Model
    trajectory : the nominal Trajectory
    run : RunResult
    target_torque : (m, 2) N m, the torque T_d asked of the motors per reference sample
        (None: the nominal torque)
    encoder : include the encoder readings (False when the run's record has none, so that
        `run.position` only repeats the true state)

    Returns {column name: (n,) array}, angles in rad, torques in N m, errors in mm.
    """
    err = error_series(model, trajectory, run)
    tq = torque_series(model, trajectory, run, _reference(target_torque))
    n = len(run.command)
    theta_d = nominal_at(trajectory, run.t[:n])
    cols = {"t_s": run.t[:n]}
    for j in range(2):
        cols[f"reference{j + 1}_rad"] = run.reference[:n, j]
        cols[f"nominal{j + 1}_rad"] = theta_d[:, j]
        cols[f"theta{j + 1}_rad"] = run.theta[:n, j]
        if encoder:
            cols[f"encoder{j + 1}_rad"] = run.position[:n, j]
        cols[f"command{j + 1}"] = run.command[:, j]
        cols[f"nominal_torque{j + 1}_nm"] = tq["nominal"][:, j]
        cols[f"target_torque{j + 1}_nm"] = tq["target"][:, j]
        cols[f"motor_torque{j + 1}_nm"] = tq["motor"][:, j]
        cols[f"torque_difference{j + 1}_nm"] = tq["motor"][:, j] - tq["target"][:, j]
        cols[f"applied_torque{j + 1}_nm"] = tq["applied"][:, j]
        cols[f"saturated{j + 1}"] = run.saturated[:, j].astype(int)
    cols["tracking_error_mm"] = 1e3 * err["tracking_error"][:n]
    cols["geometric_error_mm"] = 1e3 * err["geometric_error"][:n]
    return cols


def write_run_csv(path, model, trajectory, run, target_torque=None, encoder: bool = True) -> None:
    """`run_columns` written as CSV to `path`."""
    write_columns(path, run_columns(model, trajectory, run, target_torque, encoder))


def summary(model, trajectory, run, target_torque=None, *, mode: str | None, plant: str,
            torque_limit: float, drive: str, quantisation: bool, loop_wall_time: float,
            **labels) -> dict:
    """The run's summary (JSON-ready): `metrics.evaluate`, then mode, plant, torque_limit_nm,
    drive, quantisation, the further `labels` in their order, and loop_wall_time_s (s of
    wall time the loop took)."""
    out = evaluate(model, trajectory, run, _reference(target_torque))
    out.update({"mode": mode, "plant": plant, "torque_limit_nm": float(torque_limit), "drive": drive,
                "quantisation": bool(quantisation)})
    out.update(labels)
    out["loop_wall_time_s"] = loop_wall_time
    return out


def serial_summary(model, trajectory, run, *, mode: str | None, plant: str, loop_wall_time: float,
                   **labels) -> dict:
    """A serial arm's run summary (JSON-ready): robot and joints, mode, plant, drive (torque), the
    joint-space errors of `metrics.joint_metrics` (rad), the largest |torque| per joint (N m), the
    fraction of periods with a limit active, the further `labels` in their order, and
    loop_wall_time_s; with a tool frame, the tool's tracking and geometric errors (mm) of
    `metrics.tool_metrics`."""
    from .metrics import joint_metrics, tool_metrics

    out = {"robot": model.config.arm.urdf, "joints": list(model.arm.joint_names), "mode": mode,
           "plant": plant, "drive": "torque", **joint_metrics(trajectory, run),
           **tool_metrics(model.arm, model.path, trajectory, run),
           "max_abs_torque_nm": np.abs(run.torque).max(axis=0).tolist(),
           "saturated_fraction": float(np.asarray(run.saturated).any(axis=1).mean())}
    out.update(labels)
    out["loop_wall_time_s"] = loop_wall_time
    return out
