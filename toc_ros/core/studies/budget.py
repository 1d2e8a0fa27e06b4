"""Error budget: what each effect of the arm as built costs in tracking and geometric error.

For a loop mode (`pd`, `preshape-friction`) the optimal motion is planned and shaped once
(the nominal model does not change), then run on the `full` plant with every effect of
PLANT_EFFECTS on, with all off, with each alone off and with each alone on. An effect's
share is what switching it off alone removes from the all-on error; the shares need not add
up to the all-on error minus the all-off error: the rest is the effects' interaction (for
example a delay that matters more once the base mode rings).
"""

from __future__ import annotations

from ..config import PLANT_EFFECTS, with_effects
from ..sim.metrics import evaluate
from ..sim.nominal import nominal_plan
from ..sim.runner import simulate

METRICS = ("mean_tracking_error_mm", "mean_geometric_error_mm")
BUDGET_MODES = ("pd", "preshape-friction")


def budget_cases() -> list[tuple[str, dict]]:
    """(name, effects switched) of every run: all on, all off, each alone off, each alone on."""
    all_on = {e: True for e in PLANT_EFFECTS}
    cases = [("all on", all_on), ("all off", {e: False for e in PLANT_EFFECTS})]
    cases += [(f"without {e}", {**all_on, e: False}) for e in PLANT_EFFECTS]
    cases += [(f"only {e}", {f: f == e for f in PLANT_EFFECTS}) for e in PLANT_EFFECTS]
    return cases


def budget_run(model, trajectory, mode: str, enabled: dict) -> dict:
    """METRICS (mm) of `mode` running `trajectory` on the full plant with the effects `enabled`
    ({effect: bool}, the others as the config has them)."""
    sim = simulate(model, mode, "full", trajectory=trajectory,
                   plant_config=with_effects(model.config, enabled))
    met = evaluate(model, sim.trajectory, sim.run, sim.reference)
    return {k: float(met[k]) for k in METRICS}


def budget_shares(runs: dict) -> dict:
    """The shares of one mode from its runs ({case: METRICS}, every case of `budget_cases`).

    effects[e][metric] holds "adds" (`all on` − `without e`: what switching e off alone
    removes) and "alone" (`only e` − `all off`: what e causes on an arm without the others);
    interaction[metric] is `all on` − `all off` minus the sum of the adds.
    """
    on, off = runs["all on"], runs["all off"]
    effects = {e: {k: {"adds": on[k] - runs[f"without {e}"][k], "alone": runs[f"only {e}"][k] - off[k]}
                   for k in METRICS} for e in PLANT_EFFECTS}
    interaction = {k: (on[k] - off[k]) - sum(effects[e][k]["adds"] for e in PLANT_EFFECTS)
                   for k in METRICS}
    return {"effects": effects, "interaction": interaction}


def error_budget(model, modes=BUDGET_MODES, torque_limit: float | None = None, progress=None) -> dict:
    """The budget of each mode: {mode: {"runs": {case: metrics}, "effects": ..., "interaction": ...}}.

    runs[case] holds METRICS (mm) of each case of `budget_cases`; effects and interaction are
    `budget_shares` of the runs. The plan is at ±torque_limit N m (default: the config's
    limits); `progress(text)` is called after each run.
    """
    plan = nominal_plan(model, torque_limit=torque_limit, period=model.config.controller.period)
    out = {}
    for mode in modes:
        runs = {}
        for name, enabled in budget_cases():
            runs[name] = budget_run(model, plan.trajectory, mode, enabled)
            if progress is not None:
                progress(f"budget {mode}: {name}")
        out[mode] = {"runs": runs, **budget_shares(runs)}
    return out
