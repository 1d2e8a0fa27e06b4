"""The error budget (`core.studies.budget.error_budget`) as markdown tables: the runs, then what
each effect adds and alone causes and the interaction left (for results.md, `toc-ros simulate
--budget` and the README)."""

from __future__ import annotations

from ..core.config import PLANT_EFFECTS
from ..core.studies.budget import METRICS, budget_cases

METRIC_TEXT = {"mean_tracking_error_mm": "tracking", "mean_geometric_error_mm": "geometric"}


def _row(cells) -> str:
    return "| " + " | ".join(cells) + " |"


def runs_table(budget: dict) -> list[str]:
    """One line per case (all on, all off, each alone off, each alone on); per mode the mean
    tracking and geometric errors, mm."""
    modes = list(budget)
    head = ["case"] + [f"{m}: mean {METRIC_TEXT[k]} mm" for m in modes for k in METRICS]
    lines = [_row(head), _row(["---"] * len(head))]
    for name, _ in budget_cases():
        lines.append(_row([name] + [f"{budget[m]['runs'][name][k]:.3f}" for m in modes for k in METRICS]))
    return lines


def _pair(values: dict, part: str | None = None) -> str:
    """"tracking / geometric" in mm, signed."""
    return " / ".join(f"{(values[k] if part is None else values[k][part]):+.3f}" for k in METRICS)


def shares_table(budget: dict) -> list[str]:
    """Per effect, per mode: what it adds (all on − without it) and alone causes (only it − all
    off); then the interaction (all on − all off not explained by the sum of the adds) and
    all on − all off itself. Cells are tracking / geometric, mm."""
    modes = list(budget)
    head = ["effect"] + [f"{m}: {what} mm" for m in modes for what in ("adds", "alone causes")]
    lines = [_row(head), _row(["---"] * len(head))]
    for e in PLANT_EFFECTS:
        lines.append(_row([e] + [_pair(budget[m]["effects"][e], part) for m in modes
                                 for part in ("adds", "alone")]))
    lines.append(_row(["interaction (rest of all on − all off)"]
                      + [c for m in modes for c in (_pair(budget[m]["interaction"]), "–")]))
    total = {m: {k: budget[m]["runs"]["all on"][k] - budget[m]["runs"]["all off"][k] for k in METRICS}
             for m in modes}
    lines.append(_row(["all on − all off"] + [c for m in modes for c in (_pair(total[m]), "–")]))
    return lines


def budget_markdown(budget: dict, torque_limit: float | None = None) -> str:
    """Both tables with a line saying what they hold (the plan's limit when given, N m)."""
    limit = f" at ±{torque_limit:g} N m" if torque_limit is not None else ""
    intro = (f"The time-optimal plan{limit} on the full plant with the effects of the arm as built "
             "switched (on: as the config has them). Mean errors over the motion, mm:")
    shares = ("What each effect adds (all on − without it) and alone causes (only it − all off), "
              "tracking / geometric, mm; the interaction is what the adds leave of all on − all off:")
    return "\n".join([intro, "", *runs_table(budget), "", shares, "", *shares_table(budget)]) + "\n"
