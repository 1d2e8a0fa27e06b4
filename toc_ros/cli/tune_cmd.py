"""`toc-ros tune-gains`: the PD gain sweep behind the default gains (docs/control.md)."""

from __future__ import annotations

import sys

import numpy as np

from ..core.config import PLANT_LEVELS
from ..core.errors import ConfigError
from ..core.model.serial_model import SerialModel
from ..core.robot_config import level_refusal
from ..core.sim.nominal import nominal_plan
from ..core.studies import tuning
from .main import add_common, add_seed, model_from_args, print_json, seeded

FIVE_BAR_OMEGAS, SERIAL_OMEGAS = "100,125,150,175,200,225,250", "10,20,30,45,60,90,120,150,200,250"


def register(sub):
    p = sub.add_parser("tune-gains", help="sweep the PD bandwidth; pick the highest well-damped one",
                       description="For each natural frequency ω, design K_p, K_v for damping ζ "
                       "(the five-bar: on the driver's velocity loop; a serial arm, --robot or "
                       "--urdf: on its torque drives, J the heaviest M_ii along the path plus N² J_r), "
                       "then measure on the plant: a reference step (overshoot, settling, limit cycle "
                       "at rest) and a PD run of the optimal plan (tracking error, torque noise).")
    add_common(p, robots=True)
    add_seed(p)
    p.add_argument("--omegas", default=None, metavar="LIST",
                   help="natural frequencies to try, rad/s, comma-separated (default: "
                   f"{FIVE_BAR_OMEGAS}; a serial arm {SERIAL_OMEGAS})")
    p.add_argument("--zeta", type=float, default=None,
                   help="design damping ratio (default: 0.8; a serial arm 1, critical)")
    p.add_argument("--derivative-filter", type=float, default=None, metavar="S",
                   help="derivative filter time constant, s (default: the config's)")
    p.add_argument("--plant", choices=PLANT_LEVELS, default=None,
                   help="plant level (default: full; a serial arm friction)")
    p.set_defaults(func=run)


def check_zeta(zeta: float) -> float:
    if not (np.isfinite(zeta) and zeta > 0):
        raise ConfigError(f"--zeta: expected a positive damping ratio, got {zeta!r}")
    return float(zeta)


def parse_omegas(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ConfigError(f"--omegas: expected comma-separated numbers, got {text!r}") from None
    if not values or not all(np.isfinite(v) and v > 0 for v in values):
        raise ConfigError(f"--omegas: expected positive frequencies in rad/s, got {text!r}")
    return values


def run(args) -> int:
    model = model_from_args(args)
    if isinstance(model, SerialModel):
        return run_serial(model, args)
    omegas = parse_omegas(args.omegas or FIVE_BAR_OMEGAS)
    zeta = check_zeta(0.8 if args.zeta is None else args.zeta)
    args.plant = args.plant or "full"
    model = seeded(model, args.seed)

    traj = nominal_plan(model).trajectory

    def progress(row):
        print(f"  ω = {row['omega_rad_s']:.0f} rad/s done", file=sys.stderr, flush=True)

    rows = tuning.sweep(model, omegas, zeta, args.derivative_filter, args.plant, traj, progress)
    best = tuning.select(rows)
    if args.json:
        print_json({"rows": rows, "selected_omega_rad_s": None if best is None else best["omega_rad_s"],
                    "criteria": {"max_overshoot": tuning.MAX_OVERSHOOT,
                                 "max_rest_torque_rms_nm": tuning.MAX_REST_TORQUE_RMS,
                                 "max_noise_share_of_peak_torque": tuning.MAX_NOISE_SHARE}})
        return 0
    tau_ms = rows[0]["derivative_filter_s"] * 1e3
    print(f"plant {args.plant}, ζ = {zeta}, derivative filter {tau_ms:g} ms; well damped: "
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


def run_serial(model, args) -> int:
    """A serial arm's sweep (`serial_tuning.sweep` on its `SerialPlant`), printed per ω or as JSON."""
    from ..core.planner import plan
    from ..core.studies import serial_tuning

    if args.seed is not None:
        raise ConfigError("--seed: the five-bar's plant drift; a serial arm's plant has none")
    plant = model.config.plant
    level = args.plant or (plant.level if plant else "friction")
    refused = level_refusal("--plant", level, plant.drive if plant else "geared")
    if refused:
        raise ConfigError(refused)
    omegas = parse_omegas(args.omegas or SERIAL_OMEGAS)
    zeta = check_zeta(1.0 if args.zeta is None else args.zeta)
    cfg = model.config
    traj = plan(model, method=cfg.planner.method, grid_points=cfg.planner.grid_points,
                sample_period=cfg.controller.period).trajectory

    def progress(row):
        print(f"  ω = {row['omega_rad_s']:g} rad/s done", file=sys.stderr, flush=True)

    rows = serial_tuning.sweep(model, omegas, zeta, args.derivative_filter, level, traj, progress)
    best = tuning.select(rows)
    limit = list(cfg.plant.torque_limit)
    if args.json:
        print_json({"robot": cfg.arm.urdf, "joints": list(model.arm.joint_names), "plant": level,
                    "rows": rows, "selected_omega_rad_s": None if best is None else best["omega_rad_s"],
                    "criteria": {
                        "max_overshoot": serial_tuning.MAX_OVERSHOOT,
                        "max_rest_torque_rms_nm": [serial_tuning.MAX_REST_SHARE * v for v in limit],
                        "max_torque_noise_rms_nm": [serial_tuning.MAX_NOISE_SHARE * v for v in limit]}})
        return 0
    tau_ms = rows[0]["derivative_filter_s"] * 1e3
    print(f"{cfg.arm.urdf}: plant {level}, ζ = {zeta}, derivative filter {tau_ms:g} ms, J = "
          f"{' / '.join(f'{v:.3g}' for v in rows[0]['inertia_kg_m2'])} kg m²; well damped: overshoot "
          f"<= {100 * serial_tuning.MAX_OVERSHOOT:g} %, torque rms at rest <= "
          f"{100 * serial_tuning.MAX_REST_SHARE:g} % and noise <= {100 * serial_tuning.MAX_NOISE_SHARE:g} % "
          "of each drive's limit")
    print(f"{'ω rad/s':>8} {'pole ζ':>6} {'overshoot %':>12} {'settle ms':>9} {'rest N m':>9} "
          f"{'noise N m':>10} {'PD err mrad':>11} {'tool mm':>8} {'sat %':>6}  ok")
    for r in rows:
        tool = r["pd_mean_tool_tracking_error_mm"]
        print(f"{r['omega_rad_s']:8g} {min(r['pole_damping']):6.2f} {100 * max(r['overshoot']):12.1f} "
              f"{1e3 * r['settling_time_s']:9.0f} {max(r['rest_torque_rms_nm']):9.3f} "
              f"{max(r['torque_noise_rms_nm']):10.2f} {1e3 * r['pd_mean_tracking_error_rad']:11.3f} "
              f"{'-' if tool is None else f'{tool:.3f}':>8} {100 * r['pd_saturated_fraction']:6.1f}  "
              f"{'yes' if r['well_damped'] else 'no'}")
    if best is None:
        print("no ω passes: lower the range")
    else:
        print(f"selected ω = {best['omega_rad_s']:g} rad/s: controller.torque_kp: "
              f"[{', '.join(f'{v:.1f}' for v in best['kp'])}], controller.torque_kv: "
              f"[{', '.join(f'{v:.2f}' for v in best['kv'])}]")
    return 0
