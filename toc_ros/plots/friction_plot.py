"""Friction identification figure (paper Fig 10): nominal − actual torque against speed,
the fitted lines, and the paper's eq. 19-20."""

from __future__ import annotations

import numpy as np

from ..core.model.friction import LinearFriction
from .figure import plt, save


def plot_friction(ident, out: str) -> None:
    """Save a figure of an `identification.Identification` to the PNG `out`."""
    paper = LinearFriction.paper()
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8))
    for j, ax in enumerate(axes):
        est = ident.estimates[j]
        v, f, keep = est.velocity[:, j], est.friction, est.keep
        ax.plot(v[~keep], f[~keep], ".", color="0.8", ms=1.5, label="left out (switches, |v| small)")
        ax.plot(v[keep], f[keep], ".", color="C0", ms=1.5, alpha=0.5, label="nominal - actual")
        for sign, side in ((1, "pos"), (-1, "neg")):
            vv = np.linspace(0.0, sign * np.abs(v[keep]).max(), 50)

            fit, ref = (getattr(f, f"offset_{side}")[j] + getattr(f, f"slope_{side}")[j] * vv
                        for f in (ident.friction, paper))
            ax.plot(vv, fit, "C3-", lw=2, label="fitted lines" if sign > 0 else None)
            ax.plot(vv, ref, "k--", lw=1.2, label="paper eq. 19-20" if sign > 0 else None)
        fr = ident.friction
        ax.set_title(f"motor {j + 1}: {fr.offset_pos[j]:.2f} + {fr.slope_pos[j]:.2f} v (v > 0), "
                     f"{fr.offset_neg[j]:.2f} + {fr.slope_neg[j]:.2f} v (v < 0)", fontsize=9)
        ax.set_xlabel("joint speed [rad/s]")
        ax.set_ylabel("friction torque (nominal - actual) [N m]")
        ax.axhline(0.0, color="0.6", lw=0.5)
        ax.axvline(0.0, color="0.6", lw=0.5)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="upper left", markerscale=4)
    save(fig, out, "Friction identification: ±5 N m square waves in torque mode", dpi=120)
