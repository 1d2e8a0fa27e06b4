"""`--seed` (plant.seed of a run: the friction drift) on the commands that run the full plant,
and `toc-ros simulate --budget` (the error budget; the runs faked here, the arithmetic is
test/core/test_budget.py's)."""

import json
from types import SimpleNamespace

import pytest

from toc_ros.cli.main import main, seeded
from toc_ros.core.config import PLANT_EFFECTS
from toc_ros.core.plant import as_built
from toc_ros.core.plant.plant import Plant
from toc_ros.core.studies import budget
from toc_ros.core.studies.budget import METRICS, budget_cases
from toc_ros.experiments.budget_table import budget_markdown


def simulate_json(capsys, *argv):
    assert main(["simulate", "--mode", "pd", *argv, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    out.pop("loop_wall_time_s")  # the machine's, not the run's
    return out


def test_same_seed_same_numbers_another_seed_another_run(capsys):
    first, again = simulate_json(capsys, "--seed", "3"), simulate_json(capsys, "--seed", "3")
    assert first == again
    other = simulate_json(capsys, "--seed", "4")
    assert other["mean_tracking_error_mm"] != first["mean_tracking_error_mm"]


def test_another_seed_draws_another_true_friction(model):
    a, b = seeded(model, 3), seeded(model, 4)
    assert (a.config.plant.seed, b.config.plant.seed) == (3, 4) and seeded(model, None) is model
    structure = model.config.plant.friction_structure
    drift_a, drift_b = as_built.friction_drift(structure, 3), as_built.friction_drift(structure, 4)
    assert drift_a != drift_b
    fa, fb = Plant(a, level="full").friction, Plant(b, level="full").friction
    # the true friction is the config's scaled by each joint's drift factor
    base = Plant(model, model.config, level="full").friction
    for j in range(2):
        ratio_a = fa.coulomb_pos[j] / (base.coulomb_pos[j] / as_built.friction_drift(structure, 0)[j])
        assert ratio_a == pytest.approx(drift_a[j], rel=1e-12)
    assert fa.coulomb_pos != fb.coulomb_pos and fa.viscous_neg != fb.viscous_neg


@pytest.mark.parametrize("command", [["simulate"], ["experiments", "--only", "plan10"], ["identify-friction"],
                                     ["tune-gains", "--omegas", "100"]])
def test_a_bad_seed_is_refused_naming_the_option(capsys, tmp_path, command):
    extra = ["--out", str(tmp_path)] if command[0] == "experiments" else []
    assert main([*command, *extra, "--seed", "-1"]) == 2
    err = capsys.readouterr().err
    assert "--seed" in err and err.count("\n") == 1 and "Traceback" not in err


def test_experiments_report_their_seed(capsys, tmp_path):
    assert main(["experiments", "--only", "plan10", "--out", str(tmp_path), "--seed", "5", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["seed"] == 5 and rep["budget"] is None
    assert "--seed 5" in (tmp_path / "results.md").read_text()


@pytest.fixture
def fake_runs(monkeypatch):
    """Budget runs whose errors count the effects switched on; the plan records its limit."""
    limits = []

    def plan(model, **kw):
        limits.append(kw["torque_limit"])
        return SimpleNamespace(trajectory=None)

    def run(model, trajectory, mode, enabled):
        n = sum(enabled.values()) + (mode == "pd")
        return {k: 0.5 * n + (k == METRICS[1]) for k in METRICS}

    monkeypatch.setattr(budget, "nominal_plan", plan)
    monkeypatch.setattr(budget, "budget_run", run)
    return limits


def test_simulate_budget_prints_the_budget_at_the_torque_limit(capsys, fake_runs):
    assert main(["simulate", "--budget", "--json"]) == 0
    captured = capsys.readouterr()
    out = json.loads(captured.out)
    assert fake_runs == [10.0]  # the default config's limits
    assert list(out) == ["pd", "preshape-friction"]
    assert set(out["pd"]["runs"]) == {name for name, _ in budget_cases()}
    assert set(out["pd"]["effects"]) == set(PLANT_EFFECTS)
    assert out["pd"]["runs"]["all on"][METRICS[0]] == 0.5 * (len(PLANT_EFFECTS) + 1)
    progress = captured.err.splitlines()
    assert len(progress) == 2 * len(budget_cases()) and progress[0] == "budget pd: all on"
    assert main(["simulate", "--budget", "--torque-limit", "12"]) == 0
    assert fake_runs == [10.0, 12.0]
    assert capsys.readouterr().out == budget_markdown(out, 12.0)  # the fake's errors ignore the limit


def test_simulate_budget_refuses_the_options_of_one_run(capsys):
    assert main(["simulate", "--budget", "--plot", "x.png", "--plant", "ideal"]) == 2
    err = capsys.readouterr().err
    assert "--budget" in err and "--plant" in err and "--plot" in err and err.count("\n") == 1
