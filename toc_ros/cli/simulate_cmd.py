"""`toc-ros simulate`: plan, preshape, and run the 1 kHz loop on the simulated plant (paper §6)."""

from __future__ import annotations

import json
from dataclasses import fields, replace

import numpy as np

from ..core.config import DRIVE_MODES, PLANT_LEVELS, RunnerConfig, check_field
from ..core.errors import ConfigError
from ..core.model.friction import LinearFriction
from ..core.model.model import load_model
from ..core.model.serial_model import SerialModel
from ..core.sim.report import summary, write_run_csv
from ..core.sim.runner import MODES, loop_benchmark, simulate
from .main import add_common, add_seed, model_from_args, print_json, seeded

MODE_DEFAULT = "preshape-friction"


def register(sub):
    p = sub.add_parser("simulate", help="closed-loop run of the plan on the simulated plant",
                       description="Plan the time-optimal motion (or the equivalent trapezoid), "
                       "preshape it according to --mode, and run the 1 kHz PD loop on the plant.")
    add_common(p, robots=True)
    add_seed(p)
    p.add_argument("--mode", choices=list(MODES), default=MODE_DEFAULT,
                   help="pd: plan straight into the PD; preshape: eq. 15-16; preshape-friction: "
                   "plus friction compensation eq. 21; trapezoid: equivalent trapezoid through the PD "
                   "(default: %(default)s)")
    p.add_argument("--torque-limit", type=float, metavar="NM", default=None,
                   help="planning torque limits ±NM (default: the config's limits)")
    p.add_argument("--plant", choices=PLANT_LEVELS, default=None,
                   help="plant level (default: the config's; a serial arm: friction, or ideal)")
    p.add_argument("--motion-time", type=float, metavar="S", default=None,
                   help="trapezoid mode: motion time (default: the optimal time)")
    p.add_argument("--drive", choices=DRIVE_MODES, default=None,
                   help="driver mode (default: the config's controller.mode)")
    p.add_argument("--friction", metavar="FILE", default=None,
                   help="friction lines from `toc-ros identify-friction --json` (default: the config's)")
    p.add_argument("--plan-friction", action="store_true",
                   help="plan with the friction model inside the torque limits (u_d + T_f within "
                   "±limit), so that the motors can deliver the friction-compensated plan")
    p.add_argument("--settle", type=float, metavar="S", default=None,
                   help="time simulated after the motion (default: runner.settle_time)")
    p.add_argument("--no-quantisation", action="store_true",
                   help="encoders without quantisation (ideal-sensor experiments)")
    p.add_argument("--plot", metavar="OUT.png", help="torques, errors, tip speed and commands against time")
    p.add_argument("--csv", metavar="OUT", help="write the time series as CSV")
    p.add_argument("--budget", action="store_true",
                   help="instead of one run: the error budget of the arm as built (pd and "
                   "preshape-friction on the full plant with each effect switched) at --torque-limit; "
                   "progress on stderr")
    p.set_defaults(func=run)


def load_friction(path: str) -> LinearFriction:
    """Friction lines from the `toc-ros identify-friction --json` file at `path`."""
    expected = "the identify-friction JSON (motor1/motor2, positive/negative, offset_nm/slope_nm_s_per_rad)"
    try:
        with open(path) as fh:
            data = json.load(fh)
        lines = LinearFriction.from_dict(data)
        values = [np.asarray(getattr(lines, f.name), float) for f in fields(lines)]
    except json.JSONDecodeError as exc:
        raise ConfigError(f"--friction {path!r}: not valid JSON ({exc})") from None
    except (KeyError, TypeError, ValueError) as exc:
        raise ConfigError(f"--friction {path!r}: expected {expected}; problem: {exc!r}") from None
    if not all(np.all(np.isfinite(v)) for v in values):
        raise ConfigError(f"--friction {path!r}: non-finite offsets or slopes")
    return lines


def unquantised(config):
    """The config with encoders fine enough that quantisation is below rounding (2^50 counts/rev)."""
    return replace(config, encoder=replace(config.encoder, counts_per_rev=2**50, divider=1))


def result_dict(model, sim, quantised: bool) -> dict:
    """The `--json` summary of a simulation (`core.sim.report.summary`); `sim.torque_limit`
    set to the limit planned with."""
    return summary(model, sim.trajectory, sim.run, sim.reference.T_d, mode=sim.mode, plant=sim.plant_level,
                   torque_limit=sim.torque_limit, drive=sim.run.meta["mode"], quantisation=quantised,
                   loop_wall_time=sim.run.meta["loop_wall_time_s"],
                   optimal_motion_time_s=sim.plan_motion_time,
                   plan_friction=bool(sim.meta.get("plan_friction", False)),
                   refused_commands=sim.run.meta["refused_commands"],
                   samples_beyond_command_limit=sim.reference.meta["samples_beyond_limit"])


BUDGET_REFUSES = ("mode", "plant", "motion_time", "drive", "friction", "plan_friction", "settle",
                  "no_quantisation", "plot", "csv")


def run_budget(model, args) -> int:
    """`--budget`: `error_budget` at --torque-limit (default: the config's limits), printed as
    the tables of results.md or with --json as the dict (results.json's `budget`)."""
    import sys

    from ..core.studies.budget import error_budget
    from ..experiments.budget_table import budget_markdown

    given = [f"--{k.replace('_', '-')}" for k in BUDGET_REFUSES
             if getattr(args, k) not in (None, False) and not (k == "mode" and args.mode == MODE_DEFAULT)]
    if given:
        raise ConfigError(f"--budget: runs its own modes and plant; drop {', '.join(given)}")
    limit = args.torque_limit if args.torque_limit is not None else float(max(model.config.limits.torque_max))
    budget = error_budget(model, torque_limit=limit,
                          progress=lambda text: print(text, file=sys.stderr, flush=True))
    if args.json:
        print_json(budget)
    else:
        print(budget_markdown(budget, limit), end="")
    return 0


SERIAL_REFUSES = ("seed", "torque_limit", "motion_time", "drive", "friction", "plan_friction",
                  "no_quantisation", "plot", "csv", "budget")


def run_serial(model, args) -> int:
    """A serial arm (--robot, --urdf or a serial-arm config): `serial_runner.simulate_serial`,
    printed as a summary or with --json as one object (joint-space errors in rad)."""
    from ..core.sim.serial_runner import simulate_serial

    given = [f"--{k.replace('_', '-')}" for k in SERIAL_REFUSES if getattr(args, k) not in (None, False)]
    if given:
        raise ConfigError(f"{', '.join(given)}: the five-bar's options; a serial arm's run takes --mode, "
                          "--plant and --settle")
    settle = None if args.settle is None else check_field(RunnerConfig, "settle_time", args.settle,
                                                          "--settle")
    plant = model.config.plant
    sim = simulate_serial(model, args.mode, args.plant or (plant.level if plant else "friction"), settle)
    run = sim.run
    wall = run.meta["loop_wall_time_s"]
    info = {"robot": model.config.arm.urdf, "joints": list(model.arm.joint_names), "mode": sim.mode,
            "plant": sim.plant_level, "drive": "torque", **sim.meta["joint_metrics"],
            **sim.meta["tool_metrics"],
            "max_abs_torque_nm": np.abs(run.torque).max(axis=0).tolist(),
            "saturated_fraction": float(run.saturated.any(axis=1).mean()),
            "samples_beyond_command_limit": sim.reference.meta["samples_beyond_limit"],
            "refused_commands": run.meta["refused_commands"], "loop_wall_time_s": wall,
            "realtime_factor": run.meta["simulated_time_s"] / wall if wall > 0 else None}
    if args.json:
        print_json(info)
        return 0
    j = lambda key, fmt="{:.3f}": " / ".join(fmt.format(1e3 * v) for v in info[key])  # noqa: E731
    print(f"{info['robot']}: mode {info['mode']}, plant {info['plant']}, drive torque")
    print(f"motion time            {info['motion_time_s']:.3f} s (time-optimal plan)")
    print(f"tracking error         mean {1e3 * info['mean_tracking_error_rad']:.3f} mrad, max "
          f"{1e3 * info['max_tracking_error_rad']:.3f} mrad (joint-space distance)")
    print(f"joint error            mean {j('mean_joint_error_rad')} mrad")
    print(f"                       max  {j('max_joint_error_rad')} mrad")
    if "tool_frame" in info:
        print(f"tool tracking error    mean {info['mean_tool_tracking_error_mm']:.3f} mm, max "
              f"{info['max_tool_tracking_error_mm']:.3f} mm ({info['tool_frame']})")
        print(f"tool geometric error   mean {info['mean_tool_geometric_error_mm']:.3f} mm, max "
              f"{info['max_tool_geometric_error_mm']:.3f} mm")
    print(f"saturated              {100 * info['saturated_fraction']:.1f} % of the periods")
    print(f"loop                   {info['realtime_factor']:.1f} x real time")
    return 0


def run(args) -> int:
    model = model_from_args(args)
    if isinstance(model, SerialModel):
        return run_serial(model, args)
    model = seeded(model, args.seed)
    if args.budget:
        return run_budget(model, args)
    cfg = model.config
    level = args.plant or cfg.plant.level
    settle = None if args.settle is None else check_field(RunnerConfig, "settle_time", args.settle,
                                                          "--settle")
    friction = load_friction(args.friction) if args.friction else None
    plant_config = unquantised(cfg) if args.no_quantisation else None
    sim = simulate(model, args.mode, level, args.torque_limit, args.motion_time, settle, friction,
                   args.drive, plant_config, plan_friction=args.plan_friction)
    if sim.torque_limit is None:
        sim = replace(sim, torque_limit=float(max(cfg.limits.torque_max)))
    info = result_dict(model, sim, not args.no_quantisation)
    if args.csv:
        write_run_csv(args.csv, model, sim.trajectory, sim.run, sim.reference.T_d)
        info["csv"] = args.csv
    if args.plot:
        from ..plots.run_plot import plot_run

        plot_run(model, sim, args.plot)
        info["plot"] = args.plot
    if args.json:
        print_json(info)
        return 0
    j = lambda key, fmt="{:.2f}": " / ".join(fmt.format(v) for v in info[key])  # noqa: E731
    print(f"mode {info['mode']}, plant {info['plant']}, drive {info['drive']}, limits "
          f"±{info['torque_limit_nm']:g} N m, quantisation {'on' if info['quantisation'] else 'off'}")
    print(f"motion time            {info['motion_time_s']:.3f} s "
          f"(optimal {info['optimal_motion_time_s']:.3f} s)")
    print(f"tracking error         mean {info['mean_tracking_error_mm']:.3f} mm, "
          f"max {info['max_tracking_error_mm']:.3f} mm")
    print(f"geometric error        mean {info['mean_geometric_error_mm']:.3f} mm, "
          f"max {info['max_geometric_error_mm']:.3f} mm")
    print(f"joint error (1 / 2)    mean {j('mean_joint_error_mrad', '{:.3f}')} mrad, "
          f"max {j('max_joint_error_mrad', '{:.3f}')} mrad")
    print(f"max |motor torque|     {j('max_abs_motor_torque_nm')} N m (nominal "
          f"{j('max_abs_nominal_torque_nm')} N m)")
    print(f"torque diff. rms       {j('rms_torque_difference_nm')} N m, "
          f"lag {j('torque_lag_ms', '{:.0f}')} ms")
    print(f"saturated              {100 * info['saturated_fraction']:.1f} % of the motion "
          f"({j('saturated_time_s', '{:.3f}')} s)")
    for key in ("csv", "plot"):
        if key in info:
            print(f"{key:<22} {info[key]}")
    return 0


def bench_loop(args, progress) -> dict:
    """`toc-ros bench loop`: the offline closed loop of the optimal motion, per plant level; with
    --robot or --urdf the serial arm's levels, and the five-bar's full plant beside them."""
    if getattr(args, "robot", None) is not None or getattr(args, "urdf", None) is not None:
        return bench_serial_loop(args, progress)
    rows = loop_benchmark(load_model(args.config), repeats=args.repeats, progress=progress)
    table = [f"{'plant':<10}{'simulated s':>12}{'median wall s':>15}{'min wall s':>12}{'x real time':>13}"]
    for r in rows:
        table.append(f"{r['level']:<10}{r['simulated_time_s']:>12.3f}{r['wall_time_s']:>15.4f}"
                     f"{r['wall_time_min_s']:>12.4f}{r['realtime_factor']:>13.1f}")
    return {"rows": rows, "table": table,
            "note": "wall time of run_closed_loop (controller + plant, 1 kHz) over the optimal +-limit "
                    "motion, preshape-friction, no settling; plan and preshaping outside the timing"}


def bench_serial_loop(args, progress) -> dict:
    """`toc-ros bench loop --robot NAME`: the serial arm's closed loop and its plant alone per
    level (`serial_runner.serial_loop_cases`), and as the reference the five-bar's full plant
    (the packaged config), the cases taking turns in each of --repeats rounds after a warm-up
    round, so that a changing machine load falls on all of them alike; medians."""
    from ..core.sim.nominal import nominal_plan
    from ..core.sim.runner import Plant, make_controller, make_preshaper, run_closed_loop
    from ..core.sim.serial_runner import serial_loop_cases

    model = model_from_args(args)
    cases = serial_loop_cases(model)
    five_bar = load_model()
    traj = nominal_plan(five_bar).trajectory
    drive = five_bar.config.controller.mode
    reference = make_preshaper(five_bar, MODE_DEFAULT, drive).shape(traj)

    def five_bar_full():
        plant = Plant(five_bar, five_bar.config, "full", drive)
        run = run_closed_loop(five_bar, traj, reference, plant, make_controller(five_bar, drive))
        return run.meta["simulated_time_s"], run.meta["loop_wall_time_s"], None

    cases["five-bar full"] = five_bar_full
    times = {name: [] for name in cases}
    for r in range(args.repeats + 1):
        progress(f"round {r} of {args.repeats} ({', '.join(cases)})")
        for name, run_once in cases.items():
            times[name].append(run_once())
    rows, joints = [], {"five-bar full": 2}
    for name, samples in times.items():
        sim_time = samples[0][0]
        loop = float(np.median([s[1] for s in samples[1:]]))  # the warm-up round dropped
        alone = None if samples[0][2] is None else float(np.median([s[2] for s in samples[1:]]))
        rows.append({"level": name, "joints": joints.get(name, model.arm.n), "mode": MODE_DEFAULT,
                     "simulated_time_s": sim_time, "wall_time_s": loop, "realtime_factor": sim_time / loop,
                     "plant_wall_time_s": alone,
                     "plant_realtime_factor": None if alone is None else sim_time / alone,
                     "repeats": args.repeats})
    table = [f"{'plant':<16}{'joints':>7}{'simulated s':>12}{'loop wall s':>13}{'loop x rt':>11}"
             f"{'plant x rt':>12}"]
    for r in rows:
        alone = f"{'-':>12}" if r["plant_realtime_factor"] is None else f"{r['plant_realtime_factor']:>12.1f}"
        table.append(f"{r['level']:<16}{r['joints']:>7}{r['simulated_time_s']:>12.3f}{r['wall_time_s']:>13.4f}"
                     f"{r['realtime_factor']:>11.1f}{alone}")
    return {"rows": rows, "table": table,
            "note": "wall time of run_closed_loop (controller + plant, 1 kHz) over the optimal motion, "
                    "preshape-friction, no settling, median of the rounds; 'plant x rt': the plant alone "
                    "replaying the loop's commands; plan and preshaping outside the timing"}
