"""`toc-ros open-loop`: square-wave torques in open loop on every plant level (paper Figs 5-9)."""

from __future__ import annotations

from ..core.config import PLANT_LEVELS
from ..core.model.model import load_model
from ..core.studies.openloop import MODELS, open_loop
from .identify_cmd import progress_printer
from .main import add_common, print_json


def register(sub):
    p = sub.add_parser("open-loop", help="±5 N m square waves in open loop: nominal vs actual torque "
                       "and position per plant level",
                       description="Apply the identification's ±5 N m square wave (each motor in turn, "
                       "torque mode) to each plant level; compare the actual torque (from the encoder "
                       "and the load) and position with the nominal torque and its rigid-body "
                       "integration; then compare simpler models with the full plant.")
    add_common(p)
    p.add_argument("--plot", metavar="OUT.png", help="torques and positions against time")
    p.set_defaults(func=run)


def table(summary: dict) -> list[str]:
    rows = ["plant level     motor  gap rms N m  gap v>0 N m  gap v<0 N m  ripple rms N m  "
            "position gap rms rad  final rad"]
    for level in PLANT_LEVELS:
        for m, v in summary["levels"][level].items():
            rows.append(f"{level:<16}{m[-1]:<7}{v['torque_gap_rms_nm']:>11.3f}"
                        f"{v['torque_gap_mean_positive_nm']:>13.3f}{v['torque_gap_mean_negative_nm']:>13.3f}"
                        f"{v['ripple_rms_nm']:>16.3f}{v['position_gap_rms_rad']:>22.4f}"
                        f"{v['position_gap_final_rad']:>11.4f}")
    rows.append("")
    rows.append("model of the full plant   motor  torque gap rms N m  position gap rms rad")
    for name in MODELS:
        for m, v in summary["models_vs_full"][name].items():
            rows.append(f"{name:<26}{m[-1]:<7}{v['torque_gap_rms_nm']:>18.3f}{v['position_gap_rms_rad']:>22.4f}")
    return rows


def run(args) -> int:
    model = load_model(args.config)
    show, done = progress_printer("open-loop")
    res = open_loop(model, progress=show)
    done()
    if args.plot:
        from ..plots.openloop_plot import plot_open_loop

        plot_open_loop(res, args.plot)
        res.summary["plot"] = args.plot
    if args.json:
        print_json(res.summary)
    else:
        print(f"open loop: ±{res.settings.amplitude:g} N m square wave, period {res.settings.period:g} s, "
              f"{res.settings.cycles} cycles, each motor in turn (gap = nominal - actual)")
        for line in table(res.summary):
            print(line)
        if args.plot:
            print(f"plot: {args.plot}")
    return 0
