"""Figure of one closed-loop run: torques (paper Figs 14, 18, 20), tip speed (15, 21), errors
(16-17, 19, 22-23) and the controller's commands."""

from __future__ import annotations

import numpy as np

from ..core.sim.metrics import error_series, nominal_at, switch_overshoots, torque_series
from .figure import plt, save


def draw_switches(ax, sim, tq: dict, j: int) -> None:
    """The switches of joint j's nominal torque over the motion (dotted lines) and the peak of
    the applied torque after each (marker, labelled with the overshoot beyond the nominal)."""
    run = sim.run
    period = float(run.t[1] - run.t[0])
    k = run.t[:len(tq["nominal"])] < run.motion_time - 1e-9 * max(1.0, run.motion_time)
    rows = switch_overshoots(tq["applied"][k], tq["nominal"][k], period)[j]
    for i, r in enumerate(rows):
        ax.axvline(run.t[0] + r["time_s"], color="C2", ls=":", lw=0.9,
                   label="switch of the nominal" if i == 0 else None)
        ax.plot([run.t[0] + r["peak_time_s"]], [r["peak_nm"]], "v" if r["jump_nm"] < 0 else "^",
                color="C2", ms=7, label="peak after the switch" if i == 0 else None)
        ax.annotate(f"{r['overshoot_nm']:+.1f} N m", (run.t[0] + r["peak_time_s"], r["peak_nm"]),
                    textcoords="offset points", xytext=(4, 4), fontsize=7, color="C2")


def draw_torques(ax, sim, tq: dict, j: int) -> None:
    """Torques of joint j against time on `ax`: motor, applied, T_d (when friction-compensated),
    nominal u_d, the saturated periods and the switches of the nominal with the applied
    torque's peak after each; `tq` is `metrics.torque_series(...)` of `sim`."""
    run, ref = sim.run, sim.reference
    t = run.t[:len(run.command)]
    ax.plot(t, tq["motor"][:, j], "-", color="C3", lw=0.5, alpha=0.35, label="motor torque")
    ax.plot(t, tq["applied"][:, j], "-", color="C3", lw=1.2, label="applied (inverse dynamics)")
    if ref.meta.get("friction_compensation"):
        ax.step(t, tq["target"][:, j], "-", color="0.5", where="post", lw=1.0,
                label="nominal + friction model (T_d)")
    ax.step(t, tq["nominal"][:, j], "k-", where="post", lw=1.2, label="nominal u_d")
    sat = run.saturated[:, j]
    if sat.any():
        ax.plot(t[sat], tq["motor"][sat, j], "C1.", ms=2, label="saturated")
    draw_switches(ax, sim, tq, j)
    ax.set_ylabel(f"torque {j + 1} [N m]")
    ax.legend(fontsize=7, loc="best")


def plot_run(model, sim, out: str) -> None:
    """Save a 3 x 2 figure of `sim` (a runner.Simulation) to the PNG `out`."""
    run, ref, traj = sim.run, sim.reference, sim.trajectory
    n = len(run.command)
    t = run.t[:n]
    tq = torque_series(model, traj, run, ref)
    err = error_series(model, traj, run)
    fig, axes = plt.subplots(3, 2, figsize=(12, 10), sharex=True)
    for j in range(2):
        draw_torques(axes[0, j], sim, tq, j)
    ax = axes[1, 0]
    ax.plot(run.t, 1e3 * err["tracking_error"], "C3-", lw=1.0, label="tracking |x - x_d|")
    ax.plot(run.t, 1e3 * err["geometric_error"], "C2-", lw=1.0, label="geometric (to the path)")
    ax.set_ylabel("tip error [mm]")
    ax.legend(fontsize=8)
    ax = axes[1, 1]
    theta_d = nominal_at(traj, run.t)
    for j in range(2):
        ax.plot(run.t, 1e3 * (run.theta[:, j] - theta_d[:, j]), f"C{j}-", lw=1.0, label=f"joint {j + 1}")
    ax.set_ylabel("joint error θ - θ_d [mrad]")
    ax.legend(fontsize=8)
    ax = axes[2, 0]
    jac = model.arm.tip_jacobian(run.theta)
    speed = np.linalg.norm(np.einsum("nij,nj->ni", jac, run.theta_dot), axis=1)
    jac_d = model.arm.tip_jacobian(ref.theta_d)
    speed_d = np.linalg.norm(np.einsum("nij,nj->ni", jac_d, ref.theta_dot_d), axis=1)
    ax.plot(ref.t, speed_d, "k-", lw=1.2, label="nominal")
    ax.plot(run.t, speed, "C0-", lw=0.9, label="actual")
    ax.set_ylabel("tip speed [m/s]")
    ax.legend(fontsize=8)
    ax = axes[2, 1]
    unit = "rad/s" if run.meta["mode"] == "velocity" else "N m"
    for j in range(2):
        ax.plot(t, run.command[:, j], f"C{j}-", lw=0.6, alpha=0.8, label=f"command {j + 1}")
        if ref.meta.get("invert_controller"):
            ax.plot(ref.t, ref.v[:, j], f"C{j}--", lw=1.0, label=f"feed-forward v {j + 1}")
    ax.set_ylabel(f"controller output [{unit}]")
    ax.legend(fontsize=7, ncol=2)
    for ax in axes.ravel():
        ax.axvline(run.motion_time, color="0.6", lw=0.8, ls="--")
        ax.grid(True, alpha=0.3)
    for ax in axes[2]:
        ax.set_xlabel("time [s]")
    limit = "" if sim.torque_limit is None else f", plan limits ±{sim.torque_limit:g} N m"
    fig.suptitle(f"{sim.mode} on the {sim.plant_level} plant{limit}, {run.meta['mode']} mode: "
                 f"motion {run.motion_time:.3f} s")
    save(fig, out)
