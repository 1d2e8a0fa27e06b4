"""`toc-ros identify-friction`: the paper's square-wave friction identification (§5.2, Fig 10)."""

from __future__ import annotations

import sys

from ..core.config import PLANT_LEVELS
from ..core.model.friction import LinearFriction
from ..core.model.model import load_model
from ..core.studies.identification import identify_friction
from .main import add_common, add_seed, print_json, seeded


def register(sub):
    p = sub.add_parser("identify-friction", help="fit eq. 19-20 friction lines from ±5 N m square waves",
                       description="Drive each motor in torque mode with a ±5 N m square wave, estimate "
                       "the actual torque from the encoder positions and the known load, and fit one "
                       "line (offset + slope * speed) per direction per motor to nominal - actual. "
                       "--json prints the lines in the form `simulate --friction FILE` loads.")
    add_common(p)
    add_seed(p)
    p.add_argument("--plant", choices=PLANT_LEVELS, default="full", help="plant level (default: %(default)s)")
    p.add_argument("--plot", metavar="OUT.png", help="points and fitted lines per motor (like Fig 10)")
    p.set_defaults(func=run)


def progress_printer(name: str):
    """Progress on stderr: a live percentage on a terminal, else a line every 25%."""
    tty = sys.stderr.isatty()
    last = [-1]

    def show(frac: float) -> None:
        pct = int(100 * min(max(frac, 0.0), 1.0))
        if tty:
            print(f"\r{name}: {pct:3d}%", end="", file=sys.stderr, flush=True)
        elif pct // 25 > last[0]:
            last[0] = pct // 25
            print(f"{name}: {pct}%", file=sys.stderr, flush=True)

    def done() -> None:
        if tty:
            print(file=sys.stderr)

    return show, done


def table(ident) -> list[str]:
    """Fitted lines beside the paper's eq. 19-20."""
    fit, paper = ident.friction, LinearFriction.paper()
    rows = [f"{'motor':<7}{'dir':<9}{'offset N m':>11}{'eq.19-20':>10}{'dev':>8}"
            f"{'slope N m s/rad':>17}{'eq.19-20':>10}{'dev':>8}{'rms N m':>9}{'points':>8}"]
    for j in range(2):
        for k, (d, o, s, po, ps) in enumerate((
                ("positive", fit.offset_pos, fit.slope_pos, paper.offset_pos, paper.slope_pos),
                ("negative", fit.offset_neg, fit.slope_neg, paper.offset_neg, paper.slope_neg))):
            rows.append(f"{j + 1:<7}{d:<9}{o[j]:>11.3f}{po[j]:>10.3f}{100 * (o[j] / po[j] - 1):>7.1f}%"
                        f"{s[j]:>17.3f}{ps[j]:>10.3f}{100 * (s[j] / ps[j] - 1):>7.1f}%"
                        f"{ident.residual_rms[j, k]:>9.3f}{ident.points[j, k]:>8d}")
    return rows


def run(args) -> int:
    model = seeded(load_model(args.config), args.seed)
    show, done = progress_printer("identify-friction")
    ident = identify_friction(model, level=args.plant, progress=show)
    done()
    if args.plot:
        from ..plots.friction_plot import plot_friction

        plot_friction(ident, args.plot)
    if args.json:
        print_json(ident.friction.to_dict())
    else:
        print(f"friction identification on the {args.plant} plant (±5 N m square waves, torque mode)")
        for line in table(ident):
            print(line)
        if args.plot:
            print(f"plot: {args.plot}")
    return 0
