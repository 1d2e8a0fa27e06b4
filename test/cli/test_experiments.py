"""`toc-ros experiments` on a reduced set: files, table rows, and each number against the core
call it comes from (same inputs, computed here independently of the experiments package)."""

import io
import json
import math
import re
import sys
from dataclasses import replace

import numpy as np
import pytest

from toc_ros.cli.main import main
from toc_ros.core.planner import equivalent_trapezoid, plan
from toc_ros.core.sim.metrics import evaluate
from toc_ros.core.sim.runner import simulate
from toc_ros.core.studies.budget import METRICS, budget_cases
from toc_ros.core.studies.identification import identify_friction
from toc_ros.experiments import select
from toc_ros.experiments.budget_table import budget_markdown
from toc_ros.experiments.tolerance import ABOVE, BELOW, NONE, abs_, factor, rel

ONLY = "plan10,plan30,pd10,trap10,friction,budget"
PNG = b"\x89PNG\r\n\x1a\n"


def no_nan(text: str) -> dict:
    def bad(name):
        raise ValueError(f"{name} in the JSON")
    return json.loads(text, parse_constant=bad)


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("experiments")
    capture = pytest.MonkeyPatch()
    err, stdout = io.StringIO(), io.StringIO()
    capture.setattr(sys, "stderr", err)
    capture.setattr(sys, "stdout", stdout)
    try:
        code = main(["experiments", "--only", ONLY, "--out", str(out), "--json"])
    finally:
        capture.undo()
    assert code == 0, err.getvalue()
    return {"out": out, "json": no_nan(stdout.getvalue()), "stderr": err.getvalue(),
            "file": no_nan((out / "results.json").read_text()), "md": (out / "results.md").read_text()}


def rows(rep) -> dict:
    return {r["key"]: r for r in rep["json"]["rows"]}


@pytest.fixture(scope="module")
def limits10(model):
    return replace(model.config.limits, torque_max=(10.0, 10.0), torque_min=(-10.0, -10.0))


def test_files_rows_and_figures(report):
    rep, out = report["json"], report["out"]
    assert rep == report["file"]  # --json prints what results.json holds
    cases, want_rows, want_figs = select(ONLY.split(","))
    assert {c.key for c in cases} == {"plan10", "plan30", "pd10", "trap10", "friction", "budget"}
    assert [r["key"] for r in rep["rows"]] == [r.key for r in want_rows]
    assert len(rep["rows"]) >= 20
    assert [f["file"] for f in rep["figures"]] == [f.file for f in want_figs]
    assert {"phase_plane.png", "torques_pd10.png", "friction.png", "budget.png"} <= \
        {f["file"] for f in rep["figures"]}
    md = report["md"]
    for f in rep["figures"]:
        assert (out / f["file"]).read_bytes()[:8] == PNG
        assert f"![{f['paper']}]({f['file']})" in md and f["caption"] in md
    # one table line per row, in order, with the paper's figure and the status
    table = [line for line in md.splitlines() if re.match(r"\| \d+ \|", line)]
    assert len(table) == len(rep["rows"])
    for line, r in zip(table, rep["rows"]):
        assert r["quantity"] in line and r["paper_text"] in line
    differs = [r for r in rep["rows"] if r["status"] == "differs"]
    section = md.split("## Rows that differ")[1].split("## Runs")[0]
    assert len(re.findall(r"^- \*\*", section, re.M)) == len(differs)
    for r in differs:
        assert r["why"] and r["why"] in section  # every miss is explained
    assert rep["backend"] == "offline" and rep["wall_time_s"] > 0
    assert len(rep["load_average_before"]) == 3 and rep["machine"]["cpus"] >= 1


def test_progress_lines(report):
    lines = [ln for ln in report["stderr"].splitlines() if ln.startswith("experiments [")]
    n = int(re.search(r"/(\d+)\]", lines[0]).group(1))
    # 5 cases of one step each, the budget's 2 modes x 10 runs, 4 figures
    assert len(lines) == n and n == 5 + 2 * len(budget_cases()) + 4
    assert all(re.search(r"\(elapsed \d+\.\d s, about \d+ s left\)$", ln) for ln in lines)
    assert [int(re.search(r"\[ *(\d+)/", ln).group(1)) for ln in lines] == list(range(1, n + 1))


def test_plan_rows_are_the_planners_numbers(report, model, limits10):
    r = rows(report)
    p10 = plan(model, limits=limits10)
    p30 = plan(model, limits=replace(limits10, torque_max=(30.0, 30.0), torque_min=(-30.0, -30.0)))
    assert r["t_opt_10"]["ours"] == pytest.approx(p10.motion_time, rel=1e-12)
    assert r["t_opt_30"]["ours"] == pytest.approx(p30.motion_time, rel=1e-12)
    assert r["t_ratio"]["ours"] == pytest.approx(p10.motion_time / p30.motion_time, rel=1e-12)
    assert r["mean_tip_speed"]["ours"] == pytest.approx(model.path.length / p10.motion_time, rel=1e-12)
    assert r["peak_tip_speed"]["ours"] == pytest.approx(p10.trajectory.tip_speed.max(), rel=1e-12)
    # status follows the stated tolerance: 1.17 s ± 0.02 s
    assert r["t_opt_10"]["status"] == ("ok" if abs(p10.motion_time - 1.17) <= 0.02 else "differs")
    # physics, independent of the planner's internals: no gravity, torque limits only -> T ∝ 1/√k
    assert r["t_ratio"]["ours"] == pytest.approx(math.sqrt(3), rel=5e-3)


def test_closed_loop_rows_are_the_runners_numbers(report, model):
    r = rows(report)
    sim = simulate(model, "pd", "full", torque_limit=10.0)
    m = evaluate(model, sim.trajectory, sim.run, sim.reference)
    assert r["pd10_track"]["ours"] == pytest.approx(m["mean_tracking_error_mm"], rel=1e-12)
    assert r["pd10_geom"]["ours"] == pytest.approx(m["mean_geometric_error_mm"], rel=1e-12)
    assert r["pd10_peak_torque"]["ours"] == pytest.approx(max(m["max_abs_applied_torque_nm"]), rel=1e-12)
    assert r["pd10_switch_overshoot"]["ours"] == pytest.approx(m["mean_switch_overshoot_nm"], rel=1e-12)
    assert r["pd10_switch_overshoot"]["paper"] == 5.0 and sum(m["switch_count"]) > 0
    # the budget's all-on pd run is this run: the config has every effect on, the plan is plan10's
    on = report["json"]["budget"]["pd"]["runs"]["all on"]
    assert on == {k: pytest.approx(m[k], rel=1e-12) for k in METRICS}
    run = report["json"]["runs"]["pd10"]
    assert run["mean_tracking_error_mm"] == pytest.approx(m["mean_tracking_error_mm"], rel=1e-12)
    assert run["mode"] == "pd" and run["plant"] == "full" and run["torque_limit_nm"] == 10.0


def test_budget_is_in_the_json_the_tables_and_the_figure(report):
    b = report["json"]["budget"]
    assert list(b) == ["pd", "preshape-friction"]
    for mode in b.values():
        assert set(mode["runs"]) == {name for name, _ in budget_cases()}
        for k in METRICS:
            total = mode["runs"]["all on"][k] - mode["runs"]["all off"][k]
            adds = sum(e[k]["adds"] for e in mode["effects"].values())
            assert adds + mode["interaction"][k] == pytest.approx(total, rel=1e-12, abs=1e-15)
    assert budget_markdown(b, 10.0).rstrip("\n") in report["md"]
    assert "## Error budget of the arm as built" in report["md"]
    steps = [s["label"] for s in report["json"]["steps"] if s["label"].startswith("budget ")]
    assert steps[0] == "budget pd: all on" and len(steps) == 2 * len(budget_cases())


def test_trapezoid_rows_are_the_trapezoids_numbers(report, model, limits10):
    r = rows(report)
    t_opt = plan(model, limits=limits10).motion_time
    traj = equivalent_trapezoid(model, t_opt, accel=8.0, limits=limits10)
    info = traj.meta["trapezoid"]
    assert r["trap_peak_torque"]["ours"] == pytest.approx(max(info["peak_abs_torque_nm"]), rel=1e-12)
    assert r["trap_vlc"]["ours"] == info["vlc_crossings"]
    # the torques are the inverse dynamics of the motion: recompute them from the samples
    tau = model.arm.inverse_dynamics(traj.theta, traj.theta_dot, traj.theta_ddot)
    assert r["trap_peak_torque"]["ours"] == pytest.approx(np.abs(tau).max(), rel=1e-6)


def test_friction_rows_are_the_identification(report, model):
    r = rows(report)
    fit = identify_friction(model, level="full").friction
    for j in range(2):
        for d in ("pos", "neg"):
            for part in ("offset", "slope"):
                row = r[f"friction_m{j + 1}_{d}_{part}"]
                assert row["ours"] == pytest.approx(getattr(fit, f"{part}_{d}")[j], rel=1e-12)
                ok = abs(row["ours"] - row["paper"]) <= 0.05 * abs(row["paper"])
                assert row["status"] == ("ok" if ok else "differs")
    assert report["json"]["friction_identification"] == fit.to_dict()  # JSON floats round-trip exactly


def test_tolerances():
    assert abs_(0.02).check(1.18, 1.17) and not abs_(0.02).check(1.20, 1.17)
    assert rel(0.1).check(0.95, 1.0) and not rel(0.1).check(0.85, 1.0)
    assert factor(2).check(1.0, 2.0) and factor(2).check(4.0, 2.0) and not factor(2).check(0.9, 2.0)
    assert ABOVE.check(91.0, 90.0) and not ABOVE.check(24.0, 90.0)
    assert BELOW.check(0.4, 0.5) and not BELOW.check(0.51, 0.5)
    assert NONE.check(3.0, None) is None and abs_(1).check(3.0, None) is None
    assert abs_(0.02).text("s") == "±0.02 s" and rel(0.05).text() == "±5 %"


def test_bad_case_is_a_one_line_error(tmp_path, capsys):
    assert main(["experiments", "--only", "pd10,nonsense", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "unknown case 'nonsense'" in err and "pd10" in err and "Traceback" not in err
