"""The phase plane of a plan (paper Fig 13): velocity limit curve, optimal ṡ(s), switching
points, optionally the equivalent trapezoid; below it the joint torques against time."""

from __future__ import annotations

import numpy as np

from .figure import plt, save

_MARKERS = {"tangent": ("^", "C3"), "discontinuity": ("s", "C4"), "singular": ("*", "C5")}


def plot_phase(result, out: str, limits=None, trapezoid=None, s_unit: str = "m") -> None:
    """Phase plane and torques of a plan; `s_unit`: "m" (the tip's arc length) or "rad" (a joint
    path's chord length)."""
    ph, traj = result.phase, result.trajectory
    fig, (ax, axt) = plt.subplots(2, 1, figsize=(8, 8), gridspec_kw={"height_ratios": [3, 2]})
    finite = np.isfinite(ph.s_dot_mvc)
    top = 1.6 * float(np.max(ph.s_dot)) if np.any(ph.s_dot > 0) else 1.0
    if trapezoid is not None:
        top = max(top, 1.15 * float(np.max(trapezoid.s_dot)))
    mvc = np.where(finite, np.minimum(ph.s_dot_mvc, 10 * top), np.nan)
    ax.plot(ph.s, mvc, "k-", lw=1.2, label="velocity limit curve")
    ax.plot(ph.s, ph.s_dot, "C0-", lw=2,
            label=f"time-optimal ({result.method}, T = {result.motion_time:.3f} s)")
    if trapezoid is not None:
        info = trapezoid.meta.get("trapezoid", {})
        ax.plot(trapezoid.s, trapezoid.s_dot, "C1--", lw=1.5,
                label=f"trapezoid, same time ({info.get('vlc_crossings', '?')} VLC crossings)")
    seen = set()
    for p in ph.switching_points:
        marker, color = _MARKERS.get(p.kind, ("o", "C7"))
        ax.plot([p.s], [p.s_dot], marker, color=color, ms=9, mfc=color if p.on_profile else "none",
                label=f"{p.kind} point" if p.kind not in seen else None)
        seen.add(p.kind)
    for s, _kind in ph.switches:
        ax.axvline(s, color="C0", lw=0.5, alpha=0.4)
    ax.set_ylim(0.0, top)
    ax.set_xlim(ph.s[0], ph.s[-1])
    ax.set_xlabel(f"s [{s_unit}] ({'tip arc length' if s_unit == 'm' else 'joint-space chord length'})")
    ax.set_ylabel(f"ṡ [{s_unit}/s]")
    ax.set_title("Phase plane (filled markers: switching points on the optimal profile)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    for i, name in enumerate(traj.joint_names):
        axt.plot(traj.t, traj.torque[:, i], color=f"C{i}", lw=1.2, label=f"{name} u_d")
    if limits is not None:
        for i, (lo, hi) in enumerate(zip(limits.torque_min, limits.torque_max)):
            c = f"C{i}"
            axt.axhline(hi, color=c, ls=":", lw=0.8)
            axt.axhline(lo, color=c, ls=":", lw=0.8)
    axt.set_xlabel("t [s]")
    axt.set_ylabel("torque [N m]")
    axt.grid(True, alpha=0.3)
    axt.legend(loc="upper right", fontsize=8)
    save(fig, out, dpi=120)
