"""`toc-ros learn`: one line per repetition, the JSON of the issue's form, the correction saved
and loaded, bad options refused with the option named; the experiments' learning case."""

import json

import numpy as np
import pytest

from toc_ros.cli.main import main
from toc_ros.core.control.learning import load_correction, save_correction
from toc_ros.core.sim.repeat import repeat
from toc_ros.experiments import Settings, run_experiments, write_report


def test_learn_json_has_one_row_per_repetition_and_saves_the_correction(tmp_path, capsys, model):
    out = tmp_path / "c.csv"
    assert main(["learn", "--repetitions", "2", "--json", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    info = json.loads(captured.out)
    assert [r["repetition"] for r in info["repetitions"]] == [1, 2]
    for r in info["repetitions"]:
        assert {"mean_tracking_error_mm", "mean_geometric_error_mm", "max_abs_torque_nm"} <= set(r)
        assert len(r["max_abs_torque_nm"]) == 2
    assert captured.err.count("repetition") == 2  # the progress lines go to stderr with --json
    # the same two repetitions through the core: the CLI adds nothing of its own
    core = repeat(model, 2)
    for r, rep in zip(info["repetitions"], core.repetitions):
        assert r["mean_tracking_error_mm"] == pytest.approx(rep.metrics["mean_tracking_error_mm"], rel=1e-12)
    saved = load_correction(out, model.config.arm.joint_names)
    np.testing.assert_array_equal(saved, core.correction)


def test_learn_starts_from_a_saved_correction(tmp_path, capsys, model):
    """Starting from the correction learned over 2 repetitions, the first repetition's error is
    the one the third of a continued run has (the same correction; another friction draw
    and start state, so within 15 %), far below the unlearned first."""
    out = tmp_path / "c.csv"
    core = repeat(model, 3)
    save_correction(out, core.reference.t, core.repetitions[2].correction, model.config.arm.joint_names)
    assert main(["learn", "--repetitions", "1", "--json", "--correction", str(out)]) == 0
    first = json.loads(capsys.readouterr().out)["repetitions"][0]["mean_tracking_error_mm"]
    third = core.repetitions[2].metrics["mean_tracking_error_mm"]
    assert first == pytest.approx(third, rel=0.15)
    assert first < 0.5 * core.repetitions[0].metrics["mean_tracking_error_mm"]


@pytest.mark.parametrize("argv, message", [
    (["--payload-change", "ten"], "--payload-change"),
    (["--gain", "-1"], "--gain"),
    (["--repetitions", "0"], "--repetitions"),
    (["--q-cutoff", "0"], "--q-cutoff"),
])
def test_bad_options_are_refused_naming_the_option(argv, message, capsys):
    assert main(["learn", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_a_correction_file_of_another_motion_is_refused(tmp_path, capsys):
    bad = tmp_path / "short.csv"
    bad.write_text("t_s,joint1_correction_rad,joint2_correction_rad\n0.0,0.0,0.0\n")
    assert main(["learn", "--repetitions", "1", "--correction", str(bad)]) == 2
    assert "short.csv" in capsys.readouterr().err


def test_the_experiments_learning_case_reports_rows_table_and_figure(tmp_path, model):
    settings = Settings(learning_repetitions=5, payload_repetitions=12)
    outcome = run_experiments(model, tmp_path, settings, only=["learning"], stream=open("/dev/null", "w"))
    rep = write_report(outcome)
    rows = {r["key"]: r for r in rep["rows"]}
    learning = rep["learning"]
    # the rows read the runs: the 5th repetition's error, the growth over the repetitions
    track = [r["mean_tracking_error_mm"] for r in learning["learning"]["rows"]]
    assert rows["learn_track5"]["ours"] == track[4]
    assert rows["learn_growth"]["ours"] == pytest.approx(max(b / a for a, b in zip(track, track[1:])))
    assert len(learning["pd"]["rows"]) == 5 and len(learning["learning, payload +20 %"]["rows"]) == 12
    # learning beats the fixed preshaper, which beats pd, from the second repetition on
    for i in range(1, 5):
        assert (learning["learning"]["rows"][i]["mean_tracking_error_mm"]
                < learning["preshape-friction"]["rows"][i]["mean_tracking_error_mm"]
                < learning["pd"]["rows"][i]["mean_tracking_error_mm"])
    assert (tmp_path / "learning.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "## Repetitions and learning" in (tmp_path / "results.md").read_text()
