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
from ..core.model.model import load_model
from ..core.planner import METHODS, plan
from ..core.planner.grid import path_grid
from .main import add_common, print_json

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
    add_common(p)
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


def _timed(fn, repeats: int):
    """One warm-up call, then `repeats` timed calls; returns (last result, wall times in s)."""
    out, times = fn(), []
    for _ in range(max(repeats, 1)):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return out, times


def bench_planner(args, progress) -> dict:
    """ni and toppra on the same model, path, limits and grid, in this process.

    Both start from the cached grid geometry (θ, f′, f″ at the nodes, evaluated once per
    grid: `grid_time_s`); ni also reuses the limit-independent a, b, c there, while toppra's
    constraint evaluates the inverse dynamics on the grid itself, as toppra does. Each
    timing covers limits -> sampled 1 kHz trajectory (toppra: build + parameterisation +
    the same sampling).
    """
    model = load_model(args.config)
    try:
        grids = [int(g) for g in str(args.grids).split(",") if g.strip()]
    except ValueError:
        raise InputError(f"--grids: expected comma-separated integers, got {args.grids!r}") from None
    grids = [check_field(PlannerConfig, "grid_points", n, f"--grids {n}") for n in grids]
    rows = []
    for n in grids:
        t0 = time.perf_counter()
        path_grid(model, n)
        grid_time = time.perf_counter() - t0
        for method in METHODS:
            progress(f"{method} N={n}: warm-up and {args.repeats} repeats")
            res, wall = _timed(lambda m=method, n=n: plan(model, method=m, grid_points=n), args.repeats)
            rows.append({"method": method, "grid_points": n,
                         "solve_time_s": statistics.median(wall), "solve_time_min_s": min(wall),
                         "motion_time_s": res.motion_time, "repeats": len(wall),
                         "grid_time_s": grid_time})
    speedup = {}
    for n in grids:
        ni = next(r for r in rows if r["method"] == "ni" and r["grid_points"] == n)
        tp = next(r for r in rows if r["method"] == "toppra" and r["grid_points"] == n)
        speedup[str(n)] = tp["solve_time_s"] / ni["solve_time_s"]
    table = [f"{'method':<8}{'N':>6}{'median ms':>11}{'min ms':>9}{'T s':>11}{'grid ms':>9}"]
    for r in rows:
        table.append(f"{r['method']:<8}{r['grid_points']:>6}{r['solve_time_s'] * 1e3:>11.2f}"
                     f"{r['solve_time_min_s'] * 1e3:>9.2f}{r['motion_time_s']:>11.6f}"
                     f"{r['grid_time_s'] * 1e3:>9.1f}")
    table.append("toppra / ni: " + ", ".join(f"N={k}: {v:.1f}x" for k, v in speedup.items()))
    return {"rows": rows, "speedup_toppra_over_ni": speedup, "table": table,
            "note": "solve_time_s: median wall time of plan() from the limits to the sampled 1 kHz "
                    "trajectory, grid geometry cached; grid_time_s: the one-off evaluation of the path "
                    "and its dynamics on the grid"}
