"""Open-loop figure (paper Figs 5-9): nominal vs actual torque and position per plant level,
and the models of the full plant."""

from __future__ import annotations

from .figure import plt, save

STYLE = {"ideal": ("k", "nominal (rigid model)"), "friction": ("C2", "friction level (eq. 19-20)"),
         "full": ("C3", "full plant"), "motor": ("C1", "model: motor only (eq. 17-18)"),
         "motor_stiction": ("C4", "model: motor + stiction")}


def plot_open_loop(res, out: str) -> None:
    """Save a 2 x 2 figure of an `openloop.OpenLoopResult` to the PNG `out`."""
    fig, axes = plt.subplots(2, 2, figsize=(13, 8), sharex=True)
    for j in range(2):
        full = res.runs["full"][j]
        t = full.record.t
        ax = axes[0, j]
        ax.step(t, full.record.command[:, j], "k-", where="post", lw=1.2, label="nominal (command)")
        ax.plot(t, full.record.torque[:, j], "C3-", lw=0.5, alpha=0.5, label="full: motor torque (1 ms)")
        for name in ("full", "friction", "motor", "motor_stiction"):
            color, label = STYLE[name]
            ax.plot(t, res.runs[name][j].estimate.torque[:, j], "-", color=color, lw=1.0,
                    label=f"{label}: actual (encoder + load)")
        ax.set_ylabel(f"motor {j + 1} torque [N m]")
        ax.set_title(f"square wave on motor {j + 1}", fontsize=9)
        ax.legend(fontsize=6, loc="lower left")
        ax.grid(True, alpha=0.3)
        ax = axes[1, j]
        for name in ("ideal", "full", "friction", "motor", "motor_stiction"):
            color, label = STYLE[name]
            rec = res.runs[name][j].record
            ax.plot(t, rec.position[:, j] - rec.position[0, j], "-", color=color, lw=1.2, label=label)
        ax.set_ylabel(f"joint {j + 1} position - start [rad]")
        ax.set_xlabel("time [s]")
        ax.legend(fontsize=6, loc="lower left")
        ax.grid(True, alpha=0.3)
    save(fig, out, "Open loop: ±5 N m square-wave torque commands (torque mode)")
