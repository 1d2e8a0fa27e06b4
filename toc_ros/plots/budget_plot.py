"""Error budget figure: per mode and metric, what each effect of the arm as built adds and alone
causes, drawn against the all-on and all-off error levels."""

from __future__ import annotations

import numpy as np

from ..core.config import PLANT_EFFECTS
from ..core.studies.budget import METRICS
from .figure import plt, save

METRIC_LABEL = {"mean_tracking_error_mm": "mean tracking error [mm]",
                "mean_geometric_error_mm": "mean geometric error [mm]"}


def draw_budget(ax, mode_budget: dict, metric: str) -> None:
    """Bars per effect on `ax`: "alone causes" rises from the all-off level, "adds" hangs from
    the all-on level (so each bar's far end is that case's error); both levels as lines."""
    runs, effects = mode_budget["runs"], mode_budget["effects"]
    on, off = runs["all on"][metric], runs["all off"][metric]
    x = np.arange(len(PLANT_EFFECTS))
    adds = [effects[e][metric]["adds"] for e in PLANT_EFFECTS]
    alone = [effects[e][metric]["alone"] for e in PLANT_EFFECTS]
    ax.bar(x - 0.2, alone, 0.4, bottom=off, color="C0", label="alone causes (only it − all off)")
    ax.bar(x + 0.2, adds, 0.4, bottom=[on - a for a in adds], color="C3",
           label="adds (all on − without it)")
    ax.axhline(on, color="C3", ls="--", lw=1.0, label=f"all on {on:.3f} mm")
    ax.axhline(off, color="C0", ls="--", lw=1.0, label=f"all off {off:.3f} mm")
    ax.margins(y=0.08)
    ax.set_xticks(x)
    ax.set_xticklabels([e.replace("_", "\n") for e in PLANT_EFFECTS], fontsize=8)
    ax.set_ylabel(METRIC_LABEL[metric])
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend(fontsize=7, loc="best")


def plot_budget(budget: dict, out: str, torque_limit: float | None = None) -> None:
    """Save the budget (`error_budget`'s dict) as one panel per metric and mode to the PNG `out`."""
    modes = list(budget)
    fig, axes = plt.subplots(len(METRICS), len(modes), figsize=(6 * len(modes), 4.2 * len(METRICS)),
                             squeeze=False)
    for c, mode in enumerate(modes):
        for r, metric in enumerate(METRICS):
            draw_budget(axes[r, c], budget[mode], metric)
        axes[0, c].set_title(mode, fontsize=9)
    limit = f" (plan at ±{torque_limit:g} N m)" if torque_limit is not None else ""
    save(fig, out, f"Error budget of the arm as built{limit}")
