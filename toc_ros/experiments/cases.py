"""The runs behind the experiment set (paper §5-6): each case calls the core and keeps its output.

A case is one job (a plan, a closed-loop run, the friction identification, the trapezoid
sweep); `steps()` splits it into the steps the runner times and reports (the sweep gives one
step per motion time). Cases only call the public core functions (`nominal_plan`, `simulate`,
`evaluate`, `identify_friction`, ...); the numbers of the table are read from what they keep
in `Results`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..core.errors import InputError
from ..core.sim.metrics import evaluate
from ..core.sim.nominal import nominal_plan
from ..core.sim.runner import simulate
from ..core.studies.budget import BUDGET_MODES, budget_cases, budget_run, budget_shares
from ..core.studies.identification import identify_friction
from ..core.studies.learning import LEARNING_CASES, PAYLOAD_AT, case_rows, case_summary
from ..core.studies.openloop import open_loop


@dataclass(frozen=True)
class Settings:
    """What the set runs with; defaults are the paper's (or ours where it gives none)."""

    torque_limit: float = 10.0  # N m [paper] main experiment
    high_torque_limit: float = 30.0  # N m [paper] the DDA's rating
    trapezoid_accel: float = 8.0  # m/s² [paper] accel = decel of the trapezoid
    sweep_points: int = 12  # [ours] trapezoid motion times, the optimal one included
    sweep_max_time: float = 5.0  # s [paper] right end of Figs 24-25
    plant: str | None = None  # plant level; None: the config's plant.level (full)
    learning_repetitions: int = 50  # [issue] repetitions of pd, preshape-friction and learning
    payload_repetitions: int = 20  # [ours] repetitions of learning through the payload change
    learning_bound: float = 0.03  # mm [ours] the paper's 0.30 mm divided by 10

    def validate(self) -> None:
        if not (self.torque_limit > 0 and self.high_torque_limit > 0):
            raise InputError("experiments: torque limits must be positive (N m)")
        if self.sweep_points < 2:
            raise InputError(f"experiments.sweep_points: expected >= 2, got {self.sweep_points}")
        if self.learning_repetitions < 5 or self.payload_repetitions <= PAYLOAD_AT + 1:
            raise InputError("experiments: learning_repetitions must be >= 5 and payload_repetitions > "
                             f"{PAYLOAD_AT + 1} (the payload changes after repetition {PAYLOAD_AT})")
        if not self.trapezoid_accel > 0:
            raise InputError(f"experiments.trapezoid_accel: expected > 0 m/s², got {self.trapezoid_accel}")


@dataclass(frozen=True)
class LoopRun:
    """One closed-loop run from a loop back end.

    sim : runner.Simulation (its series draw the figures)
    metrics : `metrics.evaluate` dict of the run (the numbers of the table)
    offline_metrics : the offline runner's metrics of the same run, when the back end is not
        the offline runner (for the comparison in the report); None otherwise
    """

    sim: object
    metrics: dict
    offline_metrics: dict | None = None


def offline_loop(model, mode, plant, torque_limit, motion_time, accel) -> LoopRun:
    """The offline closed loop: `runner.simulate`, as `toc-ros simulate` runs it."""
    sim = simulate(model, mode, plant, torque_limit=torque_limit, motion_time=motion_time,
                   trapezoid_accel=accel)
    return LoopRun(sim, evaluate(model, sim.trajectory, sim.run, sim.reference))


@dataclass
class Results:
    """Everything the cases produced, by case key."""

    plans: dict = field(default_factory=dict)  # "plan10", "plan30" -> PlanResult
    sims: dict = field(default_factory=dict)  # "pd10", ... -> runner.Simulation
    metrics: dict = field(default_factory=dict)  # same keys -> metrics.evaluate(...) dict
    # run key -> (back end's metrics, offline runner's metrics), when the back end is not offline
    comparisons: dict = field(default_factory=dict)
    sweep: list = field(default_factory=list)  # one dict per motion time
    identification: object = None  # identification.Identification
    openloop: object = None  # openloop.OpenLoopResult
    budget: dict = field(default_factory=dict)  # mode -> {"runs", "effects", "interaction"} (error_budget)
    learning: dict = field(default_factory=dict)  # case -> {"rows", "summary"} (studies.learning)
    path_length: float = 0.0  # m


@dataclass
class Context:
    """What a step sees: the model, the settings, the results so far and the loop back end."""

    model: object
    settings: Settings
    results: Results
    closed_loop: Callable  # (model, mode, plant, torque_limit, motion_time, accel) -> LoopRun
    plant: str = "full"


@dataclass(frozen=True)
class Step:
    label: str
    cost: float  # a priori estimate, s of wall time on an idle 2-core machine
    run: Callable[[Context], str | None]  # returns a short result for the progress line


@dataclass(frozen=True)
class Case:
    """One job of the set.

    key : name used by rows, figures and `--only`; what : what runs, in words;
    needs : cases that must run first; closed_loop : goes through the loop back end
    (offline runner or the ROS graph)
    """

    key: str
    what: str
    needs: tuple[str, ...]
    make_steps: Callable[[Settings], list[Step]]
    closed_loop: bool = False

    def steps(self, settings: Settings) -> list[Step]:
        return self.make_steps(settings)


# ------------------------------------------------------------------------------ plans


def limits_at(model, torque: float):
    """The config's limits set to ±torque (N m) on both joints."""
    from dataclasses import replace

    return replace(model.config.limits, torque_max=(torque,) * 2, torque_min=(-torque,) * 2)


def plan_case(key: str, attr: str) -> Case:
    def run(ctx: Context) -> str:
        limit = getattr(ctx.settings, attr)
        result = nominal_plan(ctx.model, torque_limit=limit).result
        ctx.results.plans[key] = result
        return f"T = {result.motion_time:.4f} s"

    return Case(key, f"time-optimal plan at ±{{{attr}}} N m (config planner: method, grid)", (),
                lambda s: [Step(f"plan at ±{getattr(s, attr):g} N m", 0.5, run)])


# ------------------------------------------------------------------------------ closed loop


def sim_case(key: str, mode: str, attr: str, what: str) -> Case:
    def run(ctx: Context) -> str:
        limit = getattr(ctx.settings, attr)
        run = ctx.closed_loop(ctx.model, mode, ctx.plant, limit, None, ctx.settings.trapezoid_accel)
        ctx.results.sims[key] = run.sim
        ctx.results.metrics[key] = m = run.metrics
        if run.offline_metrics is not None:
            ctx.results.comparisons[key] = (run.metrics, run.offline_metrics)
        return (f"tracking {m['mean_tracking_error_mm']:.3f} mm, geometric "
                f"{m['mean_geometric_error_mm']:.3f} mm")

    return Case(key, what, (), lambda s: [Step(f"{mode} at ±{getattr(s, attr):g} N m", 2.5, run)],
                closed_loop=True)


def cruise_torque(traj) -> float:
    """Largest nominal |torque| (N m) of a trapezoid while it cruises (s̈ = 0, moving): the
    speed-dependent part of what it needs."""
    cruise = (traj.s_ddot == 0.0) & (traj.s_dot > 0.0)
    return float(np.abs(traj.torque[cruise]).max()) if cruise.any() else 0.0


def sweep_times(t_opt: float, settings: Settings) -> np.ndarray:
    """Motion times of the sweep, s: from the optimal up to `sweep_max_time`, evenly spaced."""
    return np.linspace(t_opt, max(settings.sweep_max_time, t_opt), settings.sweep_points)


def sweep_case() -> Case:
    def point(i: int):
        def run(ctx: Context) -> str:
            s = ctx.settings
            t_opt = ctx.results.plans["plan10"].motion_time
            t = float(sweep_times(t_opt, s)[i])
            run = ctx.closed_loop(ctx.model, "trapezoid", ctx.plant, s.torque_limit, t, s.trapezoid_accel)
            m = run.metrics
            if run.offline_metrics is not None:
                ctx.results.comparisons[f"sweep{i + 1}"] = (m, run.offline_metrics)
            traj = run.sim.trajectory
            info = traj.meta["trapezoid"]
            row = {"motion_time_s": traj.duration, "requested_motion_time_s": t,
                   "optimal": i == 0,
                   "max_tip_speed_m_s": info["max_tip_speed_m_s"],
                   "max_required_torque_nm": float(max(info["peak_abs_torque_nm"])),
                   "peak_abs_torque_nm": list(info["peak_abs_torque_nm"]),
                   "max_cruise_torque_nm": cruise_torque(traj),
                   "vlc_crossings": info["vlc_crossings"],
                   "mean_tracking_error_mm": m["mean_tracking_error_mm"],
                   "mean_geometric_error_mm": m["mean_geometric_error_mm"],
                   "saturated_fraction": m["saturated_fraction"]}
            if i == 0:
                ctx.results.sweep.clear()
            ctx.results.sweep.append(row)
            return f"T = {t:.3f} s: tracking {m['mean_tracking_error_mm']:.3f} mm, " \
                   f"max torque {row['max_required_torque_nm']:.1f} N m"

        return run

    def steps(s: Settings) -> list[Step]:
        n = s.sweep_points
        # cost grows with the simulated time: from ~1.2 s to sweep_max_time
        times = np.linspace(1.2, s.sweep_max_time, n)
        return [Step(f"trapezoid sweep {i + 1}/{n}", 1.0 + 0.6 * times[i], point(i)) for i in range(n)]

    return Case("sweep", "equivalent trapezoid through the PD at motion times from the optimal to "
                "{sweep_max_time} s ({sweep_points} points), accel {trapezoid_accel} m/s²",
                ("plan10",), steps, closed_loop=True)


# ------------------------------------------------------------------------------ identification


def friction_case() -> Case:
    def run(ctx: Context) -> str:
        ctx.results.identification = ident = identify_friction(ctx.model, level=ctx.plant)
        f = ident.friction
        return "motor 1 " + ", ".join(f"{o:+.2f} + {k:.3f} v" for o, k in
                                       ((f.offset_pos[0], f.slope_pos[0]), (f.offset_neg[0], f.slope_neg[0])))

    return Case("friction", "friction identification: ±5 N m square-wave torque per motor in torque "
                "mode, Savitzky-Golay torque estimate, one line per direction (paper §5.2)", (),
                lambda s: [Step("friction identification", 2.0, run)])


def openloop_case() -> Case:
    def run(ctx: Context) -> str:
        ctx.results.openloop = res = open_loop(ctx.model)
        gap = res.summary["levels"]["full"]["motor1"]["torque_gap_rms_nm"]
        return f"motor 1: nominal - actual torque {gap:.2f} N m rms"

    return Case("openloop", "open loop: the identification's square waves on every plant level, and "
                "simpler models of the full plant (motor only, motor + stiction, rigid + eq. 19-20)", (),
                lambda s: [Step("open-loop square waves", 5.0, run)])


# ------------------------------------------------------------------------------ error budget


def budget_case() -> Case:
    """`error_budget` of the ±torque_limit plan (plan10's trajectory), one step per run; a mode's
    shares are computed after its last run."""
    cases = budget_cases()

    def point(mode: str, name: str, enabled: dict):
        def run(ctx: Context) -> str:
            traj = ctx.results.plans["plan10"].trajectory
            entry = ctx.results.budget.setdefault(mode, {"runs": {}})
            entry["runs"][name] = m = budget_run(ctx.model, traj, mode, enabled)
            if len(entry["runs"]) == len(cases):
                entry.update(budget_shares(entry["runs"]))
            return (f"tracking {m['mean_tracking_error_mm']:.3f} mm, geometric "
                    f"{m['mean_geometric_error_mm']:.3f} mm")

        return run

    def steps(s: Settings) -> list[Step]:
        return [Step(f"budget {mode}: {name}", 1.2, point(mode, name, enabled))
                for mode in BUDGET_MODES for name, enabled in cases]

    return Case("budget", "error budget of the arm as built: the optimal plan at ±{torque_limit} N m, pd "
                "and preshape-friction on the full plant (offline runner) with all effects on, all off, "
                "each alone off and each alone on", ("plan10",), steps)


# ------------------------------------------------------------------------------ repetitions


def learning_case() -> Case:
    """The cases of `studies.learning.LEARNING_CASES`, one step each; the summaries after the last."""
    def point(name: str):
        def run(ctx: Context) -> str:
            s = ctx.settings
            n = s.payload_repetitions if "payload_change" in LEARNING_CASES[name] else s.learning_repetitions
            ctx.results.learning[name] = {"rows": case_rows(ctx.model, name, n)}
            if len(ctx.results.learning) == len(LEARNING_CASES):
                base = ctx.results.learning["preshape-friction"]["rows"]
                for key, entry in ctx.results.learning.items():
                    at = PAYLOAD_AT if "payload_change" in LEARNING_CASES[key] else None
                    entry["summary"] = case_summary(entry["rows"], base, s.learning_bound, at)
            rows = ctx.results.learning[name]["rows"]
            return (f"mean tracking error {rows[0]['mean_tracking_error_mm']:.4f} -> "
                    f"{rows[-1]['mean_tracking_error_mm']:.4f} mm")

        return run

    def steps(s: Settings) -> list[Step]:
        return [Step(f"repetitions: {name}", 0.5 * (s.payload_repetitions if "payload_change" in kw
                                                    else s.learning_repetitions), point(name))
                for name, kw in LEARNING_CASES.items()]

    return Case("learning", "the motion repeated {learning_repetitions} times with its time-optimal return "
                "(full plant, offline runner): pd, preshape-friction, and preshape-friction learning its "
                "reference from each repetition; learning again over {payload_repetitions} repetitions "
                "with the true payload +20 % from repetition 11 on", (), steps)


# ------------------------------------------------------------------------------ the set

CASES: tuple[Case, ...] = (
    plan_case("plan10", "torque_limit"),
    plan_case("plan30", "high_torque_limit"),
    sim_case("pd10", "pd", "torque_limit",
             "optimal plan at ±{torque_limit} N m straight into the PD (no preshaping, no friction "
             "compensation)"),
    sim_case("pf10", "preshape-friction", "torque_limit",
             "optimal plan at ±{torque_limit} N m, preshaped (eq. 15-16) with friction compensation "
             "(eq. 21)"),
    sim_case("trap10", "trapezoid", "torque_limit",
             "equivalent trapezoid (optimal motion time, accel {trapezoid_accel} m/s²) through the PD"),
    sim_case("pd30", "pd", "high_torque_limit",
             "optimal plan at ±{high_torque_limit} N m straight into the PD"),
    sweep_case(),
    friction_case(),
    openloop_case(),
    budget_case(),
    learning_case(),
)


def case(key: str) -> Case:
    for c in CASES:
        if c.key == key:
            return c
    raise InputError(f"experiments: unknown case {key!r}; expected one of {', '.join(c.key for c in CASES)}")


def describe(c: Case, settings: Settings) -> str:
    """The case's `what` with the settings filled in."""
    return c.what.format(**{k: f"{v:g}" if isinstance(v, float) else v
                            for k, v in vars(settings).items()})
