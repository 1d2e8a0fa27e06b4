"""`toc-ros experiments`: the paper's §5-6 set as a report (results.json, results.md, figures)."""

from __future__ import annotations

import shlex

from ..core.errors import InputError
from ..core.model.model import load_model
from .main import add_common, add_seed, print_json, seeded


def register(sub):
    from ..experiments.cases import CASES

    p = sub.add_parser("experiments", help="run the paper's experiments and write the report with figures",
                       description="Plan at ±10 and ±30 N m, run pd, preshape-friction and the "
                       "equivalent trapezoid on the simulated plant, sweep the trapezoid's motion time, "
                       "identify the friction and run the open-loop tests; write results.json, "
                       "results.md (our numbers beside the paper's) and the figures into DIR. "
                       "Progress goes to stderr.")
    add_common(p)
    add_seed(p)
    p.add_argument("--out", metavar="DIR", default="out/experiments",
                   help="output directory (default: %(default)s)")
    p.add_argument("--ros", action="store_true",
                   help="run the closed-loop cases through the ROS node graph in lock-step")
    p.add_argument("--no-fork", action="store_true",
                   help="with --ros: start every node as a new Python process (default: fork the nodes "
                   "from one process that imported them, toc_ros.nodes.forker)")
    p.add_argument("--no-record", action="store_true",
                   help="with --ros: no recorder beside the nodes (no run.mcap per run; the recorder "
                   "costs lock-step speed)")
    p.add_argument("--only", metavar="CASES", default=None,
                   help="comma-separated subset of the cases (with what they need): "
                   + ", ".join(c.key for c in CASES))
    p.add_argument("--sweep-points", type=int, metavar="N", default=None,
                   help="trapezoid motion times in the sweep (default: 12)")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..experiments import Settings, run_experiments, write_report

    only = [k.strip() for k in args.only.split(",") if k.strip()] if args.only else None
    if only == []:
        raise InputError("--only: expected a comma-separated list of cases")
    model = seeded(load_model(args.config), args.seed)
    settings = Settings() if args.sweep_points is None else Settings(sweep_points=args.sweep_points)
    loop, backend = None, "offline"
    if args.ros:
        from ..experiments.ros_loop import RosLoop

        loop = RosLoop(args.out, args.config, fork=not args.no_fork, record=not args.no_record)
        backend = "ros"
    outcome = run_experiments(model, args.out, settings, only, loop, backend)
    command = " ".join(["toc-ros experiments", "--out", shlex.quote(str(args.out))]
                       + (["--config", shlex.quote(args.config)] if args.config else [])
                       + (["--ros"] if args.ros else [])
                       + (["--no-fork"] if args.ros and args.no_fork else [])
                       + (["--no-record"] if args.ros and args.no_record else [])
                       + (["--only", args.only] if args.only else [])
                       + (["--sweep-points", str(args.sweep_points)] if args.sweep_points else [])
                       + (["--seed", str(args.seed)] if args.seed is not None else []))
    rep = write_report(outcome, command, args.config)
    if args.json:
        print_json(rep)
        return 0
    width = max((len(r["quantity"]) for r in rep["rows"]), default=10)
    print(f"{'quantity':<{width}}  {'paper':>22}  {'ours':>10}  status")
    for r in rep["rows"]:
        ours = "–" if r["ours"] is None else f"{r['ours']:.4g}"
        print(f"{r['quantity']:<{width}}  {r['paper_text'][:22]:>22}  {ours:>10}  {r['status']}")
    print(f"wrote {outcome.out_dir / 'results.md'}, results.json and {len(rep['figures'])} figures "
          f"in {rep['wall_time_s']:.1f} s")
    return 0
