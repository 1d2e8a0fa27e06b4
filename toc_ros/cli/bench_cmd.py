"""`toc-ros bench TARGET`: speed figures measured in one process (warm-up, repeats, medians).

Targets are registered in `TARGETS` as name -> (module, function, help); the function takes
the parsed arguments and a `progress(msg)` callable and returns a JSON-ready dict with a
"rows" list. Add a target by adding a line (its module is imported only when it is run).
"""

from __future__ import annotations

import importlib
import statistics
import sys
import time

from ..core.config import PlannerConfig, check_field
from ..core.errors import InputError
from ..core.planner import METHODS, plan
from ..core.planner.grid import path_grid
from .main import add_common, print_json, refuse_serial_config

TARGETS = {
    "planner": (__name__, "bench_planner", "ni vs toppra: limits -> sampled 1 kHz trajectory"),
    "loop": ("toc_ros.cli.simulate_cmd", "bench_loop", "offline closed loop of the optimal motion per "
             "plant level, against real time"),
    "plant": ("toc_ros.cli.plant_bench", "bench_plant", "the simulated plant per level against real "
              "time, and its memory over 60 s"),
    "ros": ("toc_ros.nodes.bench", "bench_ros", "the node graph: JointState codec against rclpy's "
            "serializer, bare rclpy round trip per reader (private wait set, public executors), lock-step "
            "loop per plant level with the five nodes in separate processes (private and public reader), "
            "start-up to the first step, peak RSS per node, real-time jitter"),
    "realtime": ("toc_ros.nodes.bench", "bench_realtime", "--runs consecutive default real-time runs of "
                 "the node graph (a launch each; with --background one CPU-bound process beside them): the "
                 "controller's period error p50/p99/max, overruns and safe stops per run and over all"),
    "all": (__name__, "bench_all", "every other target in turn but realtime, in this one process"),
}


def register(sub):
    p = sub.add_parser("bench", help="speed benchmarks (" + ", ".join(TARGETS) + ")",
                       description="Run a benchmark target and print its figures. " + " ".join(
                           f"{k}: {v[2]}." for k, v in TARGETS.items()))
    add_common(p, robots=True)
    p.add_argument("target", choices=sorted(TARGETS), help="what to measure")
    p.add_argument("--repeats", type=int, default=15, metavar="R", help="timed runs per case after one "
                   "warm-up run (default: %(default)s; the median is reported)")
    p.add_argument("--grids", default="250,500,1000,2000", metavar="N,N,...",
                   help="planner: grid sizes (default: %(default)s)")
    p.add_argument("--runs", type=int, default=None, metavar="N",
                   help=f"realtime: consecutive runs (default: {REALTIME_RUNS})")
    p.add_argument("--background", action="store_true",
                   help="realtime: one CPU-bound process runs beside the runs (killed at the end)")
    p.set_defaults(func=run)


REALTIME_RUNS = 20


def run(args) -> int:
    if args.repeats < 1:
        raise InputError(f"--repeats: expected a positive integer, got {args.repeats}")
    if args.target != "realtime":
        for flag, given in (("--runs", args.runs is not None), ("--background", args.background)):
            if given:
                raise InputError(f"{flag}: only for the realtime target, not {args.target}")
    if args.target not in ("planner", "loop", "ros"):
        for flag in ("robot", "urdf"):
            if getattr(args, flag, None) is not None:
                raise InputError(f"--{flag}: only for the planner, loop and ros targets (the other targets "
                                 f"run the five-bar's plant), not {args.target}")
    if args.target == "ros" and getattr(args, "urdf", None) is not None:
        raise InputError("--urdf: the ros target runs a packaged robot's graph; give --robot NAME")
    if args.target != "planner":
        args.five_bar_only = True
        refuse_serial_config(args)
    if args.runs is None:
        args.runs = REALTIME_RUNS
    if args.runs < 1:
        raise InputError(f"--runs: expected a positive integer, got {args.runs}")
    module, func, _ = TARGETS[args.target]
    fn = getattr(importlib.import_module(module), func)

    def progress(msg: str) -> None:
        print(f"bench {args.target}: {msg}", file=sys.stderr, flush=True)

    result = fn(args, progress)
    if args.json:
        print_json(result)
    else:
        for line in result.get("table", []):
            print(line)
    return 0


def bench_all(args, progress) -> dict:
    """Every other target in registry order; rows tagged with their target, tables concatenated."""
    results, rows, table = {}, [], []
    for name, (module, func, _) in TARGETS.items():
        if name in ("all", "realtime"):  # (realtime: minutes of runs of its own)
            continue
        res = getattr(importlib.import_module(module), func)(args, lambda m, n=name: progress(f"{n}: {m}"))
        results[name] = res
        rows += [{"target": name, **r} for r in res.get("rows", [])]
        table += [f"== {name}", *res.get("table", []), ""]
    return {"rows": rows, "targets": results, "table": table}


def bench_planner(args, progress) -> dict:
    """ni and toppra on the same model, path, limits and grid, in this process.

    "cached": both start from the cached grid geometry (θ, f′, f″ at the nodes, evaluated once
    per grid: `grid_time_s`); ni also reuses the limit-independent a, b, c there and at its
    inner check points, while toppra's constraint evaluates the inverse dynamics on the grid
    itself, as toppra does. For a serial arm also "fresh": each run plans a path of its own
    (a copy of the same waypoints), so that every evaluation of the path's dynamics is
    counted in both methods. Each timing covers limits -> sampled 1 kHz trajectory; toppra's
    is its own work only (`plan(check_toppra=False)`: not the check of its motion inside the
    grid cells that `toc-ros plan` reports).
    """
    from ..core.model.serial_model import SerialModel
    from ..core.studies.scaling import fresh
    from .main import model_from_args

    model = model_from_args(args)
    serial = isinstance(model, SerialModel)
    limits = model.config.limits
    try:
        grids = [int(g) for g in str(args.grids).split(",") if g.strip()]
    except ValueError:
        raise InputError(f"--grids: expected comma-separated integers, got {args.grids!r}") from None
    grids = [check_field(PlannerConfig, "grid_points", n, f"--grids {n}") for n in grids]
    modes = ("cached", "fresh") if serial else ("cached",)
    if serial:
        from types import SimpleNamespace

        base = SimpleNamespace(config=None, arm=model.arm, path=model.path, limits=limits)
    rows = []
    for n in grids:
        t0 = time.perf_counter()
        path_grid(model, n)
        grid_time = time.perf_counter() - t0
        for mode in modes:
            progress(f"N={n} ({mode}): warm-up and {args.repeats} repeats of each method in turn")
            target = model if mode == "cached" else None
            runs = {m: (lambda m=m, n=n, target=target:
                        plan(target or fresh(base), limits, method=m, grid_points=n, check_toppra=False))
                    for m in METHODS}
            results = {m: fn() for m, fn in runs.items()}  # warm-up
            wall = {m: [] for m in METHODS}
            for _ in range(max(args.repeats, 1)):  # in turn: a change of the load hits both alike
                for m, fn in runs.items():
                    t0 = time.perf_counter()
                    results[m] = fn()
                    wall[m].append(time.perf_counter() - t0)
            for m in METHODS:
                rows.append({"method": m, "grid_points": n, "mode": mode,
                             "solve_time_s": statistics.median(wall[m]), "solve_time_min_s": min(wall[m]),
                             "motion_time_s": results[m].motion_time, "repeats": len(wall[m]),
                             "grid_time_s": grid_time})
    speedup = {mode: {} for mode in modes}
    for r in rows:
        if r["method"] == "ni":
            tp = next(q for q in rows if q["method"] == "toppra" and q["grid_points"] == r["grid_points"]
                      and q["mode"] == r["mode"])
            speedup[r["mode"]][str(r["grid_points"])] = tp["solve_time_s"] / r["solve_time_s"]
    table = [f"{'method':<8}{'mode':>7}{'N':>6}{'median ms':>11}{'min ms':>9}{'T s':>11}{'grid ms':>9}"]
    for r in rows:
        table.append(f"{r['method']:<8}{r['mode']:>7}{r['grid_points']:>6}{r['solve_time_s'] * 1e3:>11.2f}"
                     f"{r['solve_time_min_s'] * 1e3:>9.2f}{r['motion_time_s']:>11.6f}"
                     f"{r['grid_time_s'] * 1e3:>9.1f}")
    for mode, sp in speedup.items():
        table.append(f"toppra / ni ({mode}): " + ", ".join(f"N={k}: {v:.1f}x" for k, v in sp.items()))
    return {"rows": rows, "speedup_toppra_over_ni": speedup["cached"],
            "speedup_toppra_over_ni_fresh": speedup.get("fresh"), "table": table,
            "note": "solve_time_s: median wall time of plan() from the limits to the sampled 1 kHz "
                    "trajectory, the methods timed in turn; cached: grid geometry cached; fresh (serial "
                    "arms): a path of its own each run, every evaluation of the dynamics counted; "
                    "grid_time_s: the one-off evaluation of the path and its dynamics on the grid"}
