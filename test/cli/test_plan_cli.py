"""`toc-ros plan`, `toc-ros trapezoid` and `toc-ros bench planner`."""

import csv
import json
import math
import subprocess
import sys

import pytest

from toc_ros.cli.main import main

PLAN_KEYS = {"motion_time_s", "path_length_m", "peak_tip_speed_m_s", "mean_tip_speed_m_s",
             "max_abs_torque_nm", "method", "grid_points", "solve_time_s", "switching_points"}


def run_json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_plan_json(capsys, model):
    out = run_json(capsys, ["plan", "--json", "--grid", "500"])
    assert PLAN_KEYS <= set(out)
    assert out["method"] == "ni" and out["grid_points"] == 500
    assert out["motion_time_s"] == pytest.approx(1.17, rel=0.05)
    assert out["mean_tip_speed_m_s"] == pytest.approx(model.path.length / out["motion_time_s"])
    assert max(out["max_abs_torque_nm"]) <= 10.0 * 1.001
    assert all({"s", "kind"} <= set(p) for p in out["switching_points"])
    assert {p["kind"] for p in out["switching_points"]} <= {"tangent", "discontinuity", "singular"}
    names = set(model.arm.joint_names)
    assert {p["joint"] for p in out["switching_points"] if p["joint"] is not None} <= names


def test_plan_csv_has_full_precision(capsys, tmp_path, model):
    """The CSV's positions round-trip to the trajectory's floats (17 significant digits)."""
    from toc_ros.core.planner import plan

    run_json(capsys, ["plan", "--json", "--grid", "500", "--csv", str(tmp_path / "p.csv")])
    with open(tmp_path / "p.csv") as fh:
        rows = list(csv.DictReader(fh))
    name = model.arm.joint_names[0]
    theta = [float(r[f"{name}_theta_rad"]) for r in rows]
    ref = plan(model, grid_points=500).trajectory.theta[:, 0]
    assert theta == ref.tolist()


def test_plan_limits_method_and_csv(capsys, tmp_path):
    t10 = run_json(capsys, ["plan", "--json", "--grid", "500"])["motion_time_s"]
    out = run_json(capsys, ["plan", "--json", "--grid", "500", "--torque-limit", "30",
                            "--method", "toppra", "--csv", str(tmp_path / "p.csv")])
    assert out["method"] == "toppra"
    assert t10 / out["motion_time_s"] == pytest.approx(math.sqrt(3), rel=2e-3)  # toppra's own error
    with open(tmp_path / "p.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == out["samples"]
    assert float(rows[-1]["s_m"]) == pytest.approx(out["path_length_m"])
    assert float(rows[-1]["s_dot_m_s"]) == 0.0
    limits = tmp_path / "lim.yaml"
    limits.write_text("torque_max: [12.0, 8.0]\ntorque_min: [-6.0, -8.0]\n")
    asym = run_json(capsys, ["plan", "--json", "--grid", "500", "--torque-limits", str(limits)])
    assert asym["torque_max_nm"] == [12.0, 8.0] and asym["torque_min_nm"] == [-6.0, -8.0]
    assert asym["max_torque_ratio"] <= 1.001


def test_plan_friction_aware_reports_the_cost(capsys):
    out = run_json(capsys, ["plan", "--json", "--grid", "500", "--friction-aware"])
    assert out["friction_aware"] is True
    assert out["friction_time_increase"] > 0.05
    assert out["rigid_plan_with_friction_max_torque_ratio"] > 1.5
    assert out["max_torque_ratio"] <= 1.001


def test_plan_plot_with_trapezoid(tmp_path, capsys):
    png = tmp_path / "phase.png"
    assert main(["plan", "--grid", "300", "--plot", str(png), "--trapezoid"]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "motion time" in capsys.readouterr().out


def test_trapezoid_json(capsys):
    out = run_json(capsys, ["trapezoid", "--json"])
    # the README's results table (as the paper's Fig 13): the equivalent trapezoid at the
    # paper's 8 m/s^2 crosses the velocity limit curve twice, going above it and back below
    assert out["accel_m_s2"] == 8.0 and out["vlc_crossings"] == 2
    assert out["motion_time_s"] == pytest.approx(out["optimal_motion_time_s"])
    assert out["max_torque_ratio"] > 2.0
    slow = run_json(capsys, ["trapezoid", "--json", "--max-speed", "0.3", "--accel", "2"])
    assert slow["max_tip_speed_m_s"] == pytest.approx(0.3)
    assert slow["motion_time_s"] == pytest.approx(slow["path_length_m"] / 0.3 + 0.3 / 2.0)
    assert slow["vlc_crossings"] == 0


def test_bench_planner_json(capsys):
    out = run_json(capsys, ["bench", "planner", "--json", "--grids", "250,300", "--repeats", "1"])
    assert len(out["rows"]) == 4
    for row in out["rows"]:
        assert {"method", "grid_points", "solve_time_s", "motion_time_s"} <= set(row)
        assert row["solve_time_s"] > 0
    by = {(r["method"], r["grid_points"]): r["motion_time_s"] for r in out["rows"]}
    assert by[("ni", 300)] == pytest.approx(by[("toppra", 300)], rel=5e-3)


@pytest.mark.parametrize("args, message", [
    (["plan", "--torque-limit", "0"], "limits.torque_max[0]: expected a number > 0 N m, got 0.0"),
    (["plan", "--torque-limit", "nan"], "limits.torque_max[0]: expected a finite number, got nan"),
    (["plan", "--grid", "20"], "grid_points: 20 is too coarse"),
    (["trapezoid", "--motion-time", "0.2"], "motion_time: 0.2 s is too short"),
])
def test_bad_input_is_one_line_and_exit_2(capsys, args, message):
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.strip().count("\n") == 0 and message in err


def test_error_exit_status_in_a_process():
    out = subprocess.run([sys.executable, "-m", "toc_ros.cli.main", "plan", "--torque-limit", "-1"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert "toc-ros plan: error: limits.torque_max[0]: expected a number > 0" in out.stderr
