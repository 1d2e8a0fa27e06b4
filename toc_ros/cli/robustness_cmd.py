"""`toc-ros robustness`: a planner on random joint-space paths of serial arms
(`core/studies/robustness.py`)."""

from __future__ import annotations

from ..core.errors import InputError
from ..core.studies.planners import PLANNERS
from ..core.studies.robustness import LIMIT_TOL, REFERENCE, ROBOTS, robustness
from .main import print_json


def register(sub):
    p = sub.add_parser("robustness", help="a planner on random joint-space paths of the UR5 and the Panda",
                       description="Plan K random natural-spline paths (3 to 8 waypoints inside the joint "
                       "limits) per robot under the URDF's torque and velocity limits; count the failures "
                       "by type and message, summarise the motion times and compare them with a reference "
                       "plan (toppra on 10,000 intervals). Progress on stderr every 50 paths.")
    p.add_argument("--robot", default=",".join(ROBOTS), metavar="NAME,NAME",
                   help="example-robot-data robots (default: %(default)s)")
    p.add_argument("--paths", type=int, default=1000, metavar="K",
                   help="paths per robot (default: %(default)s)")
    p.add_argument("--grid", type=int, default=1000, metavar="N",
                   help="grid intervals (default: %(default)s)")
    p.add_argument("--seed", type=int, default=0, metavar="S",
                   help="seed of the paths (default: %(default)s)")
    p.add_argument("--method", choices=sorted(PLANNERS), default="ni",
                   help="the planner under study (default: %(default)s)")
    p.add_argument("--reference-grid", type=int, default=REFERENCE[1], metavar="N",
                   help="grid intervals of the toppra reference (default: %(default)s; 0: no reference)")
    p.add_argument("--margin", type=float, default=0.1, metavar="F",
                   help="waypoints keep this fraction of each joint's range off its limits "
                   "(default: %(default)s)")
    p.add_argument("--json", action="store_true", help="print one JSON object (with every path)")
    p.set_defaults(func=run)


def run(args) -> int:
    robots = [r.strip() for r in args.robot.split(",") if r.strip()]
    if not robots:
        raise InputError(f"--robot: expected robot names separated by commas, got {args.robot!r}")
    if args.reference_grid < 0:
        raise InputError(f"--reference-grid: expected an integer >= 0, got {args.reference_grid}")
    reference = ("toppra", args.reference_grid) if args.reference_grid else None
    out = robustness(robots, paths=args.paths, grid_points=args.grid, seed=args.seed, method=args.method,
                     reference=reference, margin=args.margin)
    if args.json:
        print_json({"seed": args.seed, "robots": out})
        return 0
    for robot, r in out.items():
        print(f"{robot} ({r['joints']} joints), {r['method']} N={r['grid_points']}: {r['succeeded']}/"
              f"{r['paths']} planned, {r['redrawn']} splines redrawn (outside the joint limits)")
        for kind, msgs in r["failures"].items():
            for msg, count in msgs.items():
                print(f"  {count:5d} x {kind}: {msg}")
        if r["motion_time_s"]:
            t = r["motion_time_s"]
            print(f"  motion time {t['min']:.3f} / {t['median']:.3f} / {t['max']:.3f} s (min/median/max); "
                  f"solve {r['solve_time_s']['median'] * 1e3:.1f} ms median")
        for key, what in (("max_torque_ratio", "torque"), ("max_velocity_ratio", "velocity")):
            if key in r["limits"]:
                e = r["limits"][key]
                print(f"  {what} at the 1 kHz samples: worst {e['max']:.4f} x the limit (path {e['path']}); "
                      f"{e['paths_over']}/{e['paths']} paths above {1 + LIMIT_TOL:g} x")
        if "reference" in r:
            ref, d = r["reference"], r["relative_difference"]
            print(f"  reference {ref['method']} N={ref['grid_points']}: {ref['succeeded']}/{r['paths']} "
                  "planned")
            for kind, msgs in ref["failures"].items():
                for msg, count in msgs.items():
                    print(f"  {count:5d} x {kind}: {msg}")
            if d["count"]:
                print(f"  (T - T_ref)/T_ref on {d['count']} paths: median {d['median']:.3g}, "
                      f"max |.| {d['max_abs']:.3g}")
    return 0
