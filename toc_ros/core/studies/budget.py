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
from ..sim.runner import nominal_plan, simulate

METRICS = ("mean_tracking_error_mm", "mean_geometric_error_mm")
BUDGET_MODES = ("pd", "preshape-friction")


def budget_cases() -> list[tuple[str, dict]]:
    """(name, effects switched) of every run: all on, all off, each alone off, each alone on."""
    all_on = {e: True for e in PLANT_EFFECTS}
    cases = [("all on", all_on), ("all off", {e: False for e in PLANT_EFFECTS})]
    cases += [(f"without {e}", {**all_on, e: False}) for e in PLANT_EFFECTS]
    cases += [(f"only {e}", {f: f == e for f in PLANT_EFFECTS}) for e in PLANT_EFFECTS]
    return cases


def error_budget(model, modes=BUDGET_MODES, torque_limit: float | None = None, progress=None) -> dict:
    """The budget of each mode: {mode: {"runs": {case: metrics}, "effects": {effect: share}}}.

    runs[case] holds METRICS (mm); effects[e] holds, per metric, the error e alone adds
    (`all on` − `without e`) and alone causes (`only e` − `all off`); "interaction" per metric is
    the all-on minus all-off error not explained by the sum of the first.
    """
    plan = nominal_plan(model, torque_limit=torque_limit, period=model.config.controller.period)
    out = {}
    for mode in modes:
        runs = {}
        for name, enabled in budget_cases():
            sim = simulate(model, mode, "full", trajectory=plan.trajectory,
                           plant_config=with_effects(model.config, enabled))
            met = evaluate(model, sim.trajectory, sim.run, sim.reference)
            runs[name] = {k: float(met[k]) for k in METRICS}
            if progress is not None:
                progress(f"budget {mode}: {name}")
        on, off = runs["all on"], runs["all off"]
        effects = {e: {k: {"adds": on[k] - runs[f"without {e}"][k], "alone": runs[f"only {e}"][k] - off[k]}
                       for k in METRICS} for e in PLANT_EFFECTS}
        interaction = {k: (on[k] - off[k]) - sum(effects[e][k]["adds"] for e in PLANT_EFFECTS)
                       for k in METRICS}
        out[mode] = {"runs": runs, "effects": effects, "interaction": interaction}
    return out
