"""The run report shared by `toc-ros simulate` and the evaluator: CSV columns and summary.

The columns are checked against quantities computed here from the run's arrays (forward
kinematics at the interpolated nominal, T_d of the reference); the summary of a run rebuilt
by `RunRecorder` from its records, as the evaluator does, must equal the offline run's.
"""

import csv

import numpy as np
import pytest
from linear_loop_plant import along_path

from toc_ros.core.model.model import load_model
from toc_ros.core.sim import report
from toc_ros.core.sim.metrics import evaluate
from toc_ros.core.sim.recorder import RunRecorder
from toc_ros.core.sim.runner import simulate

LABELS = dict(mode="preshape-friction", plant="ideal", torque_limit=10, drive="velocity", quantisation=True,
              loop_wall_time=0.25)


@pytest.fixture(scope="module")
def model():
    return load_model()


@pytest.fixture(scope="module")
def sim(model):
    traj = along_path(model, accel=4.0, fraction=0.2)
    return simulate(model, "preshape-friction", "full", trajectory=traj, settle_time=0.03)


def test_columns_follow_from_the_run(model, sim):
    run, traj, ref = sim.run, sim.trajectory, sim.reference
    cols = report.run_columns(model, traj, run, ref.T_d)
    n = len(run.command)
    assert all(len(v) == n for v in cols.values())
    theta_d = np.stack([np.interp(run.t[:n], traj.t, traj.theta[:, j]) for j in range(2)], axis=1)
    tip, tip_d = model.arm.forward_kinematics(run.theta[:n]), model.arm.forward_kinematics(theta_d)
    np.testing.assert_allclose(cols["tracking_error_mm"], 1e3 * np.linalg.norm(tip - tip_d, axis=1),
                               rtol=0, atol=1e-9)
    m = len(ref.T_d)  # T_d per reference sample, zero torque after it
    for j in range(2):
        np.testing.assert_array_equal(cols[f"nominal{j + 1}_rad"], theta_d[:, j])
        np.testing.assert_array_equal(cols[f"target_torque{j + 1}_nm"][:m], ref.T_d[:n, j])
        assert np.all(cols[f"target_torque{j + 1}_nm"][m:] == 0.0)
        np.testing.assert_array_equal(cols[f"torque_difference{j + 1}_nm"],
                                      run.torque[:, j] - cols[f"target_torque{j + 1}_nm"])
        np.testing.assert_array_equal(cols[f"encoder{j + 1}_rad"], run.position[:n, j])
    # the largest tracking error within the motion is the summary's
    within = cols["t_s"] <= traj.duration + 1e-9
    got = report.summary(model, traj, run, ref.T_d, **LABELS)
    assert cols["tracking_error_mm"][within].max() == pytest.approx(got["max_tracking_error_mm"], rel=1e-12)


def test_csv_without_encoder_columns(model, sim, tmp_path):
    path = tmp_path / "run.csv"
    report.write_run_csv(path, model, sim.trajectory, sim.run, sim.reference.T_d, encoder=False)
    with open(path) as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == len(sim.run.command)
    assert "encoder1_rad" not in rows[0] and "applied_torque2_nm" in rows[0]
    assert float(rows[-1]["theta2_rad"]) == pytest.approx(sim.run.theta[len(rows) - 1, 1], rel=1e-8)


def test_summary_is_the_metrics_then_the_labels_in_order(model, sim):
    out = report.summary(model, sim.trajectory, sim.run, sim.reference.T_d, **LABELS, timing="lockstep",
                         samples=3)
    metrics = evaluate(model, sim.trajectory, sim.run, sim.reference)
    assert list(out)[:len(metrics)] == list(metrics)
    assert list(out)[len(metrics):] == ["mode", "plant", "torque_limit_nm", "drive", "quantisation", "timing",
                                        "samples", "loop_wall_time_s"]
    assert out["torque_limit_nm"] == 10.0 and isinstance(out["torque_limit_nm"], float)
    assert out["loop_wall_time_s"] == 0.25
    # without T_d the target is the nominal torque
    plain = report.summary(model, sim.trajectory, sim.run, None, **LABELS)
    assert plain["max_abs_target_torque_nm"] == pytest.approx(
        np.abs(sim.trajectory.torque).max(axis=0).tolist(), rel=1e-12)


def test_summary_of_the_recorded_run_equals_the_offline_one(model, sim):
    run, ref = sim.run, sim.reference
    start, step = 2_000_000_000, 1_000_000
    rec = RunRecorder(len(run.command), 1e-3, start)
    for k in range(len(run.t)):
        ns = start + k * step
        rec.add_sample(ns, run.theta[k], run.theta_dot[k], run.torque[k - 1] if k else np.zeros(2),
                       run.saturated[k - 1] if k else np.zeros(2, bool))
        if k < len(run.command):
            rec.add_tick(k, ns, run.reference[k], run.command[k], np.zeros(2, bool), run.position[k],
                         run.velocity[k])
    recorded = rec.result(model, sim.trajectory.duration)
    a = report.summary(model, sim.trajectory, run, ref.T_d, **LABELS)
    b = report.summary(model, sim.trajectory, recorded, ref.T_d, **LABELS)
    # the recorder's times are integer ns, the runner's sums of floats: they differ by ~1e-13 s
    for key, value in a.items():
        if isinstance(value, (str, bool)):
            assert b[key] == value, key
        else:
            assert b[key] == pytest.approx(value, rel=1e-9, abs=1e-12), key
