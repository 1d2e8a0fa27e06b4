"""Figures that compare closed-loop runs (paper Figs 14-23): torques of one run, tip speed and
geometric error along the path, joint tracking errors. Each takes runner.Simulation objects."""

from __future__ import annotations

import numpy as np

from ..core.sim.metrics import error_series, nominal_at, torque_series
from .figure import plt, save
from .run_plot import draw_torques


def _motion_end(ax, sim) -> None:
    ax.axvline(sim.run.motion_time, color="0.6", lw=0.8, ls="--")


def plot_torques(model, sim, out: str, title: str) -> None:
    """Nominal vs actual torques of both joints against time (paper Figs 14, 18, 20)."""
    tq = torque_series(model, sim.trajectory, sim.run, sim.reference)
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), sharex=True)
    for j, ax in enumerate(axes):
        draw_torques(ax, sim, tq, j)
        _motion_end(ax, sim)
        ax.set_xlabel("time [s]")
        ax.grid(True, alpha=0.3)
    save(fig, out, title + " (dashed: end of the nominal motion)")


def _along_path(model, sim):
    """Arc length of the actual tip's closest path point at each sample, m."""
    return model.path.closest_s(sim.run.tip)


def plot_tip_speed(model, sims: dict, out: str) -> None:
    """Tip speed against the arc length s, nominal vs actual, one panel per run (Figs 15, 21)."""
    fig, axes = plt.subplots(len(sims), 1, figsize=(9, 3.4 * len(sims)), sharex=True, squeeze=False)
    for ax, (label, sim) in zip(axes[:, 0], sims.items()):
        traj, run = sim.trajectory, sim.run
        speed = np.linalg.norm(model.arm.tip_velocity(run.theta, run.theta_dot), axis=-1)
        s = _along_path(model, sim)
        ax.plot(traj.s, traj.tip_speed, "k-", lw=1.4, label="nominal")
        ax.plot(s, speed, "C0-", lw=0.9, label="actual")
        ax.set_ylabel("tip speed [m/s]")
        ax.set_title(label, fontsize=9)
        ax.grid(True, alpha=0.3)
        # the difference at the same s is too small to see on the speed axis
        axd = ax.twinx()
        axd.plot(s, 1e3 * (speed - np.interp(s, traj.s, traj.tip_speed)), "C1-", lw=0.6, alpha=0.7,
                 label="actual − nominal at the same s (right)")
        axd.set_ylabel("speed difference [mm/s]", color="C1")
        lines = ax.get_legend_handles_labels()
        more = axd.get_legend_handles_labels()
        ax.legend(lines[0] + more[0], lines[1] + more[1], fontsize=8, loc="lower center")
    axes[-1, 0].set_xlabel("s, distance along the path [m]")
    save(fig, out, "Tip speed along the path")


def plot_joint_errors(model, sims: dict, out: str) -> None:
    """Joint tracking errors θ − θ_d against time, one panel per run (Figs 16, 19, 22)."""
    fig, axes = plt.subplots(len(sims), 1, figsize=(9, 3.0 * len(sims)), squeeze=False)
    for ax, (label, sim) in zip(axes[:, 0], sims.items()):
        run = sim.run
        err = 1e3 * (run.theta - nominal_at(sim.trajectory, run.t))
        for j in range(2):
            ax.plot(run.t, err[:, j], f"C{j}-", lw=1.0, label=f"joint {j + 1}")
        _motion_end(ax, sim)
        ax.set_ylabel("θ − θ_d [mrad]")
        ax.set_title(label, fontsize=9)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    axes[-1, 0].set_xlabel("time [s]")
    save(fig, out, "Tracking error per joint (dashed: end of the nominal motion)")


def plot_geometric_error(model, sims: dict, out: str) -> None:
    """Distance of the actual tip to the path against the arc length, over the motion (Figs 17, 23)."""
    fig, axes = plt.subplots(len(sims), 1, figsize=(9, 3.2 * len(sims)), sharex=True, squeeze=False)
    for ax, (label, sim) in zip(axes[:, 0], sims.items()):
        run = sim.run
        k = run.t <= run.motion_time
        geom = error_series(model, sim.trajectory, run)["geometric_error"]
        ax.plot(_along_path(model, sim)[k], 1e3 * geom[k], "C2-", lw=1.0,
                label=f"mean {1e3 * geom[k].mean():.3f} mm")
        ax.set_ylabel("geometric error [mm]")
        ax.set_title(label, fontsize=9)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    axes[-1, 0].set_xlabel("s, distance along the path [m]")
    save(fig, out, "Geometric error (distance of the tip to the path) over the motion")
