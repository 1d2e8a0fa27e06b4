"""`toc-ros learn`: repeat the motion on the plant and learn its reference (iterative learning)."""

from __future__ import annotations

import sys
from dataclasses import replace

from ..core.config import PLANT_LEVELS, LearningConfig, check_field
from ..core.control.learning import load_correction, save_correction
from ..core.errors import ConfigError
from ..core.model.model import load_model
from ..core.sim.repeat import repeat
from ..core.sim.runner import MODES
from ..core.studies.learning import repetition_row
from .main import add_common, add_seed, print_json, seeded


def register(sub):
    p = sub.add_parser("learn", help="repeat the motion and learn the reference from each repetition",
                       description="Run the motion, its time-optimal return along the reversed path, the "
                       "motion again, ...; after each repetition the preshaped reference's correction is "
                       "updated from the encoder errors (docs/control.md). One line per repetition.")
    add_common(p)
    add_seed(p)
    p.add_argument("--repetitions", type=int, metavar="N", default=None,
                   help="repetitions of the motion (default: learning.repetitions)")
    p.add_argument("--mode", choices=[m for m in MODES if m != "trapezoid"], default="preshape-friction",
                   help="preshaper mode of the motion and the return (default: %(default)s)")
    p.add_argument("--no-learning", action="store_true",
                   help="repeat without updating the reference (the baseline)")
    p.add_argument("--gain", type=float, metavar="G", default=None,
                   help="learning gain (default: learning.gain)")
    p.add_argument("--q-cutoff", type=float, metavar="HZ", default=None,
                   help="Q-filter cut-off (default: learning.q_cutoff)")
    p.add_argument("--plant", choices=PLANT_LEVELS, default=None, help="plant level (default: the config's)")
    p.add_argument("--torque-limit", type=float, metavar="NM", default=None,
                   help="planning torque limits ±NM (default: the config's limits)")
    p.add_argument("--payload-change", metavar="J:FACTOR", default=None,
                   help="the true payload times FACTOR from repetition J + 1 on (the model keeps its own)")
    p.add_argument("--correction", metavar="FILE", default=None,
                   help="start from a saved correction (`--out` of an earlier run)")
    p.add_argument("--out", metavar="FILE", default=None,
                   help="write the learned correction (for the next repetition) as CSV")
    p.add_argument("--plot", metavar="OUT.png", default=None, help="the error per repetition (log scale)")
    p.set_defaults(func=run)


def payload_change(text: str | None):
    """--payload-change J:FACTOR -> (J, FACTOR), or None."""
    if text is None:
        return None
    try:
        at, factor = text.split(":")
        at, factor = int(at), float(factor)
    except ValueError:
        raise ConfigError(f"--payload-change: expected J:FACTOR (e.g. 10:1.2), got {text!r}") from None
    if at < 0 or not factor > 0:
        raise ConfigError(f"--payload-change: expected J >= 0 and FACTOR > 0, got {text!r}")
    return at, factor


def learning_config(cfg, args) -> LearningConfig:
    lc = cfg.learning
    if args.gain is not None:
        lc = replace(lc, gain=check_field(LearningConfig, "gain", args.gain, "--gain"))
    if args.q_cutoff is not None:
        lc = replace(lc, q_cutoff=check_field(LearningConfig, "q_cutoff", args.q_cutoff, "--q-cutoff"))
    return lc


def run(args) -> int:
    model = seeded(load_model(args.config), args.seed)
    cfg = model.config
    lc = learning_config(cfg, args)
    n = lc.repetitions if args.repetitions is None else check_field(LearningConfig, "repetitions",
                                                                     args.repetitions, "--repetitions")
    correction = None
    if args.correction:
        from ..core.sim.nominal import nominal_plan
        from ..core.sim.runner import make_preshaper

        traj = nominal_plan(model, torque_limit=args.torque_limit).trajectory
        samples = len(make_preshaper(model, args.mode).shape(traj, cfg.runner.settle_time))
        correction = load_correction(args.correction, cfg.arm.joint_names, samples)
    stream = sys.stderr if args.json else sys.stdout

    def line(rep):
        r = repetition_row(rep)
        torque = " / ".join(f"{v:.2f}" for v in r["max_abs_torque_nm"])
        print(f"repetition {r['repetition']:>3}: mean tracking error {r['mean_tracking_error_mm']:.4f} mm, "
              f"mean geometric error {r['mean_geometric_error_mm']:.4f} mm, max |motor torque| {torque} N m",
              file=stream, flush=True)

    result = repeat(model, n, args.mode, args.plant or cfg.plant.level, learning=not args.no_learning,
                    learning_config=lc, torque_limit=args.torque_limit, correction=correction,
                    payload_change=payload_change(args.payload_change), progress=line)
    rows = [repetition_row(r) for r in result.repetitions]
    info = {"repetitions": rows, "mode": args.mode, "plant": result.meta["plant"],
            "learning": result.meta["learning"], "gain": lc.gain, "q_cutoff_hz": lc.q_cutoff,
            "q_order": lc.q_order, "payload_change": result.meta["payload_change"]}
    if args.out:
        save_correction(args.out, result.reference.t, result.correction, cfg.arm.joint_names)
        info["out"] = args.out
    if args.plot:
        from ..plots.learning_plot import plot_repetitions

        plot_repetitions({("learning" if info["learning"] else args.mode): rows}, args.plot)
        info["plot"] = args.plot
    if args.json:
        print_json(info)
    else:
        for key in ("out", "plot"):
            if key in info:
                print(f"{key:<10} {info[key]}")
    return 0
