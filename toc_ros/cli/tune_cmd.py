"""`toc-ros tune-gains`: the PD gain sweep behind the default gains (docs/control.md)."""

from __future__ import annotations

import sys

import numpy as np

from ..core.config import PLANT_LEVELS
from ..core.errors import ConfigError
from ..core.model.model import load_model
from ..core.sim.runner import nominal_plan
from ..core.studies import tuning
from .main import add_common, add_seed, print_json, seeded


def register(sub):
    p = sub.add_parser("tune-gains", help="sweep the PD bandwidth; pick the highest well-damped one",
                       description="For each natural frequency ω, design K_p, K_v for damping ζ "
                       "on the driver's velocity loop, then measure on the plant: a 2 mrad step "
                       "(overshoot, settling, limit cycle at rest) and a PD run of the optimal "
                       "plan (tracking error, torque noise from the encoder quantisation).")
    add_common(p)
    add_seed(p)
    p.add_argument("--omegas", default="100,125,150,175,200,225,250", metavar="LIST",
                   help="natural frequencies to try, rad/s, comma-separated (default: %(default)s)")
    p.add_argument("--zeta", type=float, default=0.8, help="design damping ratio (default: %(default)s)")
    p.add_argument("--derivative-filter", type=float, default=None, metavar="S",
                   help="derivative filter time constant, s (default: the config's)")
    p.add_argument("--plant", choices=PLANT_LEVELS, default="full",
                   help="plant level (default: %(default)s)")
    p.set_defaults(func=run)


def parse_omegas(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ConfigError(f"--omegas: expected comma-separated numbers, got {text!r}") from None
    if not values or not all(np.isfinite(v) and v > 0 for v in values):
        raise ConfigError(f"--omegas: expected positive frequencies in rad/s, got {text!r}")
    return values


def run(args) -> int:
    omegas = parse_omegas(args.omegas)
    if not (np.isfinite(args.zeta) and args.zeta > 0):
        raise ConfigError(f"--zeta: expected a positive damping ratio, got {args.zeta!r}")
    model = seeded(load_model(args.config), args.seed)

    traj = nominal_plan(model).trajectory

    def progress(row):
        print(f"  ω = {row['omega_rad_s']:.0f} rad/s done", file=sys.stderr, flush=True)

    rows = tuning.sweep(model, omegas, args.zeta, args.derivative_filter, args.plant, traj, progress)
    best = tuning.select(rows)
    if args.json:
        print_json({"rows": rows, "selected_omega_rad_s": None if best is None else best["omega_rad_s"],
                    "criteria": {"max_overshoot": tuning.MAX_OVERSHOOT,
                                 "max_rest_torque_rms_nm": tuning.MAX_REST_TORQUE_RMS,
                                 "max_noise_share_of_peak_torque": tuning.MAX_NOISE_SHARE}})
        return 0
    tau_ms = rows[0]["derivative_filter_s"] * 1e3
    print(f"plant {args.plant}, ζ = {args.zeta}, derivative filter {tau_ms:g} ms; well damped: "
          f"overshoot <= {100 * tuning.MAX_OVERSHOOT:g} %, rest torque rms <= "
          f"{tuning.MAX_REST_TORQUE_RMS} N m, torque noise <= "
          f"{100 * tuning.MAX_NOISE_SHARE:g} % of the rated peak")
    print(f"{'ω rad/s':>8} {'K_p 1/s':>15} {'K_v':>11} {'pole ζ':>6} {'overshoot %':>12} {'settle ms':>9} "
          f"{'rest N m':>10} {'noise N m':>11} {'PD err mm':>9}  ok")
    for r in rows:
        f2 = lambda v, fmt: "/".join(fmt.format(x) for x in v)  # noqa: E731
        print(f"{r['omega_rad_s']:8.0f} {f2(r['kp'], '{:.1f}'):>15} {f2(r['kv'], '{:.2f}'):>11} "
              f"{min(r['pole_damping']):6.2f} {f2(np.multiply(r['overshoot'], 100), '{:.1f}'):>12} "
              f"{1e3 * r['settling_time_s']:9.0f} {f2(r['rest_torque_rms_nm'], '{:.2f}'):>10} "
              f"{f2(r['torque_noise_rms_nm'], '{:.2f}'):>11} {r['pd_mean_tracking_error_mm']:9.3f}  "
              f"{'yes' if r['well_damped'] else 'no'}")
    if best is None:
        print("no ω passes: lower the range")
    else:
        print(f"selected ω = {best['omega_rad_s']:.0f} rad/s: controller.kp: "
              f"[{', '.join(f'{v:.1f}' for v in best['kp'])}], controller.kv: "
              f"[{', '.join(f'{v:.2f}' for v in best['kv'])}]")
    return 0
