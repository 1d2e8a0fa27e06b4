"""The error per repetition (log scale), one line per case: the learning figure."""

from __future__ import annotations

from .figure import plt, save

METRICS = (("mean_tracking_error_mm", "mean tracking error [mm]"),
           ("mean_geometric_error_mm", "mean geometric error [mm]"))


def plot_repetitions(cases: dict, out: str, bounds: dict | None = None, marks: dict | None = None,
                     title: str | None = None) -> None:
    """`cases` {label: rows of `repetition_rows`}; `bounds` {metric: a horizontal bound line, mm};
    `marks` {label: repetition}: a vertical line (e.g. a payload change). Saved as PNG `out`."""
    fig, axes = plt.subplots(1, len(METRICS), figsize=(11, 4.2))
    for ax, (key, label) in zip(axes, METRICS):
        for i, (name, rows) in enumerate(cases.items()):
            ax.semilogy([r["repetition"] for r in rows], [r[key] for r in rows], "o-", ms=3, lw=1.2,
                        color=f"C{i}", label=name)
        if bounds and key in bounds:
            ax.axhline(bounds[key], color="k", ls=":", lw=1.0, label=f"{bounds[key]:g} mm")
        for name, rep in (marks or {}).items():
            ax.axvline(rep + 0.5, color="0.5", ls="--", lw=1.0, label=name)
        ax.set_xlabel("repetition")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    save(fig, out, title)
