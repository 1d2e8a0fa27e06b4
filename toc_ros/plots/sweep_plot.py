"""Trapezoid sweep (paper Figs 24, 25): mean tracking error and maximum required torque against
the motion time, the time-optimal point marked."""

from __future__ import annotations

from .figure import plt, save


def plot_sweep(points: list[dict], out: str, torque_limit: float | None = None,
               motor_rating: float | None = None) -> None:
    """Save the two panels to the PNG `out`.

    points : one dict per motion time with motion_time_s, mean_tracking_error_mm,
        max_required_torque_nm and optimal (True at the time-optimal motion time); with
        max_cruise_torque_nm also the largest torque at constant speed
    torque_limit, motor_rating : N m, drawn as horizontal lines when given
    """
    t = [p["motion_time_s"] for p in points]
    opt = [p for p in points if p.get("optimal")]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.5))
    for ax, key, ylabel in ((ax1, "mean_tracking_error_mm", "mean tracking error [mm]"),
                            (ax2, "max_required_torque_nm", "maximum required torque [N m]")):
        ax.plot(t, [p[key] for p in points], "C0o-", ms=5, label="trapezoid (PD)")
        for p in opt:
            ax.plot([p["motion_time_s"]], [p[key]], "r*", ms=16,
                    label=f"time-optimal motion time ({p['motion_time_s']:.3f} s)")
        ax.set_xlabel("motion time [s]")
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    if all("max_cruise_torque_nm" in p for p in points):
        ax2.plot(t, [p["max_cruise_torque_nm"] for p in points], "C2s--", ms=4,
                 label="largest while cruising (speed-dependent part)")
    if torque_limit is not None:
        ax2.axhline(torque_limit, color="k", ls="--", lw=1.0, label=f"plan limit ±{torque_limit:g} N m")
    if motor_rating is not None:
        ax2.axhline(motor_rating, color="C3", ls=":", lw=1.2, label=f"motor rating {motor_rating:g} N m")
    ax1.set_title("Fig 24: tracking error vs motion time", fontsize=9)
    ax2.set_title("Fig 25: required torque vs motion time", fontsize=9)
    for ax in (ax1, ax2):
        ax.legend(fontsize=8)
    save(fig, out, "Trapezoidal tip-speed profile at motion times from the optimal up")
