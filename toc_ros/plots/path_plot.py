"""Drawing of the five-bar arm and the tip path in the plane."""

from __future__ import annotations

import numpy as np

from .figure import plt, save


def plot_path(model, out: str) -> None:
    arm, path = model.arm, model.path
    s = np.linspace(0.0, path.length, 600)
    tip = path.tip(s)
    fig, ax = plt.subplots(figsize=(7, 5))
    ax.plot(tip[:, 0], tip[:, 1], "C0-", lw=2, label=f"tip path ({path.length:.3f} m)")
    ax.plot(path.waypoints[:, 0], path.waypoints[:, 1], "C0o", ms=4, label="waypoints")
    for frac, alpha in ((0.0, 1.0), (0.5, 0.5), (1.0, 0.25)):
        pts = arm.link_points(path.joint([frac * path.length])[0])
        ax.plot(pts[:, 0], pts[:, 1], "k.-", lw=3, alpha=alpha,
                label="arm at s = 0, s_f/2, s_f" if frac == 0.0 else None)
    ax.plot([arm.base1[0], arm.base2[0]], [0, 0], "ks", ms=9, label="motors")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("Five-bar arm and the default tip path")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower left", fontsize=8)
    save(fig, out, dpi=120)
