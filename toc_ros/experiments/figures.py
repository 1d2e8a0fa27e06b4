"""Drawing the set's figures from its results (the plots live in toc_ros/plots)."""

from __future__ import annotations

from .cases import Context, limits_at


def _label(ctx: Context, key: str) -> str:
    sim = ctx.results.sims[key]
    return f"{sim.mode} at ±{sim.torque_limit:g} N m, {sim.plant_level} plant"


def phase_plane(ctx: Context, out: str) -> None:
    from ..plots.phase_plot import plot_phase

    r = ctx.results
    plot_phase(r.plans["plan10"], out, limits=limits_at(ctx.model, ctx.settings.torque_limit),
               trapezoid=r.sims["trap10"].trajectory)


def _torques(key: str):
    def draw(ctx: Context, out: str) -> None:
        from ..plots.compare_plot import plot_torques

        plot_torques(ctx.model, ctx.results.sims[key], out, _label(ctx, key))

    return draw


torques_pd10, torques_pd30, torques_pf10 = _torques("pd10"), _torques("pd30"), _torques("pf10")


def _runs(ctx: Context, keys) -> dict:
    return {_label(ctx, k): ctx.results.sims[k] for k in keys}


def tip_speed(ctx: Context, out: str) -> None:
    from ..plots.compare_plot import plot_tip_speed

    plot_tip_speed(ctx.model, _runs(ctx, ("pd10", "pf10")), out)


def joint_errors(ctx: Context, out: str) -> None:
    from ..plots.compare_plot import plot_joint_errors

    plot_joint_errors(ctx.model, _runs(ctx, ("pd10", "pd30", "pf10")), out)


def geometric_error(ctx: Context, out: str) -> None:
    from ..plots.compare_plot import plot_geometric_error

    plot_geometric_error(ctx.model, _runs(ctx, ("pd10", "pf10")), out)


def friction(ctx: Context, out: str) -> None:
    from ..plots.friction_plot import plot_friction

    plot_friction(ctx.results.identification, out)


def open_loop(ctx: Context, out: str) -> None:
    from ..plots.openloop_plot import plot_open_loop

    plot_open_loop(ctx.results.openloop, out)


def sweep(ctx: Context, out: str) -> None:
    from ..plots.sweep_plot import plot_sweep

    plot_sweep(ctx.results.sweep, out, torque_limit=ctx.settings.torque_limit,
               motor_rating=float(max(ctx.model.config.motor.peak_torque)))


def budget(ctx: Context, out: str) -> None:
    from ..plots.budget_plot import plot_budget

    plot_budget(ctx.results.budget, out, torque_limit=ctx.settings.torque_limit)


def learning(ctx: Context, out: str) -> None:
    from ..core.studies.learning import PAYLOAD_AT
    from ..plots.learning_plot import plot_repetitions

    cases = {name: entry["rows"] for name, entry in ctx.results.learning.items()}
    plot_repetitions(cases, out, bounds={"mean_tracking_error_mm": ctx.settings.learning_bound},
                     marks={"payload +20 %": PAYLOAD_AT})
