"""`toc-ros simulate` and `toc-ros tune-gains`: JSON keys, files, errors as one-line reasons."""

import csv
import json
import math

import pytest

from toc_ros.cli.main import main
from toc_ros.core.planner import plan

KEYS = ["mean_tracking_error_mm", "max_tracking_error_mm", "mean_geometric_error_mm",
        "max_geometric_error_mm", "motion_time_s", "max_abs_motor_torque_nm", "saturated_fraction",
        "mode", "plant", "torque_limit_nm"]


def run_json(capsys, *argv):
    assert main(["simulate", *argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def finite(obj):
    if isinstance(obj, dict):
        return all(finite(v) for v in obj.values())
    if isinstance(obj, list):
        return all(finite(v) for v in obj)
    return not isinstance(obj, float) or math.isfinite(obj)


def test_json_has_the_documented_keys(capsys):
    out = run_json(capsys, "--mode", "pd", "--plant", "ideal")
    for key in KEYS:
        assert key in out, key
    assert out["mode"] == "pd" and out["plant"] == "ideal" and out["torque_limit_nm"] == 10.0
    assert len(out["max_abs_motor_torque_nm"]) == 2
    assert 1.1 < out["motion_time_s"] < 1.25  # the paper's 1.17 s plan
    assert 0.0 <= out["saturated_fraction"] <= 1.0
    assert finite(out)


def test_preshaping_with_friction_beats_the_plain_pd_on_the_full_plant(capsys, tmp_path):
    pd = run_json(capsys, "--mode", "pd")
    png, table = tmp_path / "run.png", tmp_path / "run.csv"
    ps = run_json(capsys, "--mode", "preshape-friction", "--plot", str(png), "--csv", str(table))
    # the paper: 2.16 -> 0.30 mm (7.2x); held to at least 5x, a margin below the paper's factor
    assert ps["mean_tracking_error_mm"] < pd["mean_tracking_error_mm"] / 5
    # across the path: the PD's error is mostly a lag along it (the joints lag about equally),
    # the preshaped run's is what the drivers' gain errors leave, with opposite signs per joint
    assert ps["mean_geometric_error_mm"] < pd["mean_geometric_error_mm"]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with open(table) as fh:
        rows = list(csv.DictReader(fh))
    assert {"t_s", "motor_torque1_nm", "applied_torque2_nm", "tracking_error_mm"} <= set(rows[0])
    assert len(rows) == round(ps["simulated_time_s"] / 1e-3)
    assert max(float(r["tracking_error_mm"]) for r in rows if float(r["t_s"]) <= ps["motion_time_s"]) \
        == pytest.approx(ps["max_tracking_error_mm"], rel=1e-6)


def test_trapezoid_takes_a_motion_time(capsys):
    out = run_json(capsys, "--mode", "trapezoid", "--motion-time", "2.0", "--plant", "ideal")
    assert out["motion_time_s"] == pytest.approx(2.0, abs=2e-3)
    assert out["optimal_motion_time_s"] < 1.25


@pytest.mark.parametrize("argv, message", [
    (["--mode", "pd", "--motion-time", "2"], "only the trapezoid mode takes a motion time"),
    (["--torque-limit", "-3"], "torque_limit: expected a positive torque"),
    (["--friction", "/nonexistent/fit.json"], "No such file"),
])
def test_bad_input_is_a_one_line_reason(capsys, argv, message):
    assert main(["simulate", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_friction_file_must_be_the_identification_json(capsys, tmp_path):
    bad = tmp_path / "fit.json"
    bad.write_text(json.dumps({"motor1": {}}))
    assert main(["simulate", "--friction", str(bad)]) == 2
    assert "expected the identify-friction JSON" in capsys.readouterr().err
    bad.write_text(json.dumps({f"motor{i}": {d: {"offset_nm": "x", "slope_nm_s_per_rad": 1.0}
                                             for d in ("positive", "negative")} for i in (1, 2)}))
    assert main(["simulate", "--friction", str(bad)]) == 2
    assert "expected the identify-friction JSON" in capsys.readouterr().err


def test_tune_gains_reports_one_row_per_frequency(capsys):
    assert main(["tune-gains", "--omegas", "100,150", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [r["omega_rad_s"] for r in out["rows"]] == [100.0, 150.0]
    low, high = out["rows"]
    assert high["pd_mean_tracking_error_mm"] < low["pd_mean_tracking_error_mm"]  # more bandwidth, less lag
    assert max(high["torque_noise_rms_nm"]) > max(low["torque_noise_rms_nm"])  # and more encoder noise
    assert finite(out)


def test_bench_loop_reports_each_plant_level(capsys, model):
    assert main(["bench", "loop", "--repeats", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [r["level"] for r in out["rows"]] == ["ideal", "friction", "full"]
    # the loop runs one tick per sample of the optimal motion (no settling): samples every
    # period from t = 0 to the first at or after the motion time T, the end point
    period = model.config.controller.period
    ticks = math.ceil(plan(model).motion_time / period) + 1
    for r in out["rows"]:  # figures, not a timing assertion
        assert r["simulated_time_s"] == pytest.approx(ticks * period, abs=1e-12)
        assert r["realtime_factor"] == pytest.approx(r["simulated_time_s"] / r["wall_time_s"])


def test_a_friction_file_feeds_the_compensation(capsys, tmp_path):
    from toc_ros.core.model.friction import LinearFriction

    good = tmp_path / "fit.json"
    good.write_text(json.dumps(LinearFriction.paper().to_dict()))
    zero = tmp_path / "zero.json"
    zero.write_text(json.dumps(LinearFriction.zero().to_dict()))
    fitted = run_json(capsys, "--plant", "friction", "--friction", str(good))
    none = run_json(capsys, "--plant", "friction", "--friction", str(zero))
    # the friction plant's true friction is eq. 19-20: compensating with them removes its error
    assert fitted["mean_tracking_error_mm"] < 0.1 * none["mean_tracking_error_mm"]
