"""Error budget: the arithmetic of the shares on runs whose errors are known functions of the
switched effects (no plant), its markdown tables, and one real budget on the default model."""

from types import SimpleNamespace

import pytest

from toc_ros.core.config import PLANT_EFFECTS
from toc_ros.core.studies import budget
from toc_ros.core.studies.budget import METRICS, budget_cases, error_budget
from toc_ros.experiments.budget_table import budget_markdown

# per metric: error with every effect off, what each effect adds on its own, and an extra term
# when drive_dynamics and base are both on (dyadic numbers: the sums are exact in floats)
BASE = {"mean_tracking_error_mm": 2.0, "mean_geometric_error_mm": 0.5}
WEIGHT = {"mean_tracking_error_mm": dict(zip(PLANT_EFFECTS, (0.5, 0.25, 0.125, 1.0))),
          "mean_geometric_error_mm": dict(zip(PLANT_EFFECTS, (0.0625, 0.03125, 0.25, 0.0)))}
PAIR = ("drive_dynamics", "base")
COUPLING = {"mean_tracking_error_mm": 0.375, "mean_geometric_error_mm": -0.125}
MODE_SCALE = {"pd": 1.0, "preshape-friction": 0.25}


def known_error(mode: str, enabled: dict) -> dict:
    on = {e for e, v in enabled.items() if v}
    return {k: MODE_SCALE[mode] * (BASE[k] + sum(WEIGHT[k][e] for e in on)
                                   + (COUPLING[k] if set(PAIR) <= on else 0.0)) for k in METRICS}


@pytest.fixture
def fake_budget(monkeypatch):
    calls = []
    monkeypatch.setattr(budget, "nominal_plan", lambda model, **kw: SimpleNamespace(trajectory="plan"))

    def run(model, trajectory, mode, enabled):
        assert trajectory == "plan" and set(enabled) == set(PLANT_EFFECTS)
        calls.append((mode, dict(enabled)))
        return known_error(mode, enabled)

    monkeypatch.setattr(budget, "budget_run", run)
    lines = []
    model = SimpleNamespace(config=SimpleNamespace(controller=SimpleNamespace(period=1e-3)))
    return error_budget(model, torque_limit=10.0, progress=lines.append), calls, lines


def test_cases_are_all_on_all_off_and_each_alone_off_and_on():
    cases = dict(budget_cases())
    assert len(cases) == 2 + 2 * len(PLANT_EFFECTS)
    assert all(cases["all on"].values()) and not any(cases["all off"].values())
    for e in PLANT_EFFECTS:
        assert cases[f"without {e}"] == {f: f != e for f in PLANT_EFFECTS}
        assert cases[f"only {e}"] == {f: f == e for f in PLANT_EFFECTS}


def test_shares_of_known_errors_come_out_exactly(fake_budget):
    out, calls, lines = fake_budget
    assert list(out) == ["pd", "preshape-friction"] and len(calls) == len(lines) == 20
    assert lines[0] == "budget pd: all on"
    assert lines[-1] == f"budget preshape-friction: only {PLANT_EFFECTS[-1]}"
    for mode, b in out.items():
        scale = MODE_SCALE[mode]
        for name, enabled in budget_cases():
            assert b["runs"][name] == known_error(mode, enabled)
        for k in METRICS:
            for e in PLANT_EFFECTS:
                # switching e off alone removes its weight, and the coupling when it is one of the pair
                coupling = COUPLING[k] if e in PAIR else 0.0
                assert b["effects"][e][k]["adds"] == scale * (WEIGHT[k][e] + coupling)
                assert b["effects"][e][k]["alone"] == scale * WEIGHT[k][e]  # the coupling needs both
            # all on − all off = Σ weights + coupling; the adds count the coupling twice
            assert b["interaction"][k] == -scale * COUPLING[k]


def test_markdown_tables_hold_every_case_and_share(fake_budget):
    out, _, _ = fake_budget
    md = budget_markdown(out, 10.0)
    assert "±10 N m" in md
    lines = md.splitlines()
    assert "| all on | 4.250 | 0.719 | 1.062 | 0.180 |" in lines  # 2 + 1.875 + 0.375, 0.5 + 0.34375 - 0.125
    assert "| only base | 2.125 | 0.750 | 0.531 | 0.188 |" in lines
    assert "| base | +0.500 / +0.125 | +0.125 / +0.250 | +0.125 / +0.031 | +0.031 / +0.062 |" in lines
    assert "| interaction (rest of all on − all off) | -0.375 / +0.125 | – | -0.094 / +0.031 | – |" in lines
    assert "| all on − all off | +2.250 / +0.219 | – | +0.562 / +0.055 | – |" in lines
    table_rows = [ln for ln in lines if ln.startswith("| ") and "---" not in ln]
    assert len(table_rows) == 2 + len(budget_cases()) + len(PLANT_EFFECTS) + 2  # two headers


def test_the_effects_cost_the_preshaped_loop_accuracy(model):
    out = error_budget(model, modes=("preshape-friction",), torque_limit=10.0)["preshape-friction"]
    on, off = out["runs"]["all on"], out["runs"]["all off"]
    for k in METRICS:
        assert on[k] > off[k] > 0.0
        total = sum(out["effects"][e][k]["adds"] for e in PLANT_EFFECTS) + out["interaction"][k]
        assert total == pytest.approx(on[k] - off[k], rel=1e-12)
