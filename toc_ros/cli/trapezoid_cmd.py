"""`toc-ros trapezoid`: the trapezoidal tip-speed profile along the path (paper §6.3)."""

from __future__ import annotations

import numpy as np

from ..core.model.model import load_model
from ..core.planner import plan, trapezoid
from .main import add_common, print_json
from .plan_cmd import add_limit_options, limits_from_args, write_csv


def register(sub):
    p = sub.add_parser("trapezoid", help="trapezoidal tip-speed profile and the torques it needs",
                       description="Constant tip acceleration, cruise, constant deceleration along the "
                       "path; given the cruise speed or the motion time (default: the optimal time, "
                       "the paper's 'equivalent trapezoid').")
    add_common(p)
    g = p.add_mutually_exclusive_group()
    g.add_argument("--motion-time", type=float, metavar="S", default=None,
                   help="motion time (default: the time-optimal plan's)")
    g.add_argument("--max-speed", type=float, metavar="M_S", default=None, help="cruise tip speed")
    p.add_argument("--accel", type=float, metavar="M_S2", default=8.0,
                   help="tip acceleration and deceleration (default: %(default)s, the paper's)")
    add_limit_options(p)
    p.add_argument("--csv", metavar="OUT", help="write the sampled trajectory as CSV")
    p.set_defaults(func=run)


def run(args) -> int:
    model = load_model(args.config)
    limits = limits_from_args(model, args)
    cfg = model.config.planner
    info = {}
    motion_time = args.motion_time
    if motion_time is None and args.max_speed is None:
        opt = plan(model, limits=limits, method=cfg.method, grid_points=cfg.grid_points,
                   sample_period=cfg.sample_period)
        motion_time = opt.motion_time
        info["optimal_motion_time_s"] = opt.motion_time
    traj = trapezoid(model, max_speed=args.max_speed, motion_time=motion_time if args.max_speed is None
                     else None, accel=args.accel, sample_period=cfg.sample_period, limits=limits,
                     grid_points=cfg.grid_points)
    t = traj.meta["trapezoid"]
    info = {"motion_time_s": t["motion_time_s"], "path_length_m": float(model.path.length),
            "max_tip_speed_m_s": t["max_tip_speed_m_s"], "accel_m_s2": t["accel_m_s2"],
            "max_abs_torque_nm": t["peak_abs_torque_nm"], "max_torque_ratio": t["max_torque_ratio"],
            "torque_max_nm": list(limits.torque_max), "torque_min_nm": list(limits.torque_min),
            "vlc_crossings": t["vlc_crossings"], "above_vlc_fraction": t["above_vlc_fraction"],
            "samples": len(traj), **info}
    if args.csv:
        write_csv(traj, args.csv)
        info["csv"] = args.csv
    if args.json:
        print_json(info)
        return 0
    print(f"motion time         {info['motion_time_s']:.4f} s  (cruise {info['max_tip_speed_m_s']:.3f} m/s, "
          f"accel {info['accel_m_s2']:g} m/s^2, {info['path_length_m']:.3f} m)")
    if "optimal_motion_time_s" in info:
        print("                    = the time-optimal plan's time (equivalent trapezoid)")
    print(f"max |torque|        {np.round(info['max_abs_torque_nm'], 2).tolist()} N m  "
          f"({info['max_torque_ratio']:.2f}x the limits)")
    print(f"velocity limit      crossed {info['vlc_crossings']} times; above it on "
          f"{info['above_vlc_fraction']:.1%} of the moving samples")
    return 0
