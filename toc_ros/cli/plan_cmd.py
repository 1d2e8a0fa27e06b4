"""`toc-ros plan`: the time-optimal motion along the path under the torque limits (paper §2, §6).

For the five-bar (default) the path parameter s is the tip's arc length in m; for a serial arm
(--robot, --urdf or a serial-arm config) it is the joint-space chord length in rad, the
summary reports each joint's peak torque and speed against its limits, and the tip entries
and the trapezoid (a tip-speed profile) do not apply.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import yaml

from ..core.columns import write_columns
from ..core.config import LimitsConfig, build
from ..core.errors import ConfigError
from ..core.model.serial_model import SerialModel, override_limits
from ..core.planner import METHODS, equivalent_trapezoid, limit_usage, plan
from ..core.robot_config import SerialLimitsConfig
from ..core.sim.nominal import nominal_plan
from .main import add_common, model_from_args, print_json


def register(sub):
    p = sub.add_parser("plan", help="time-optimal motion along the path (phase plane or toppra)",
                       description="Minimum-time rest-to-rest motion along the configured path under "
                       "box torque limits, sampled at the planner's clock (1 kHz).")
    add_common(p, robots=True)
    add_limit_options(p)
    p.add_argument("--method", choices=METHODS, default=None,
                   help="ni: phase-plane integration (the paper's); toppra: cross-check "
                   "(default: the config's planner.method)")
    p.add_argument("--grid", type=int, metavar="N", default=None,
                   help="grid intervals along the path (default: planner.grid_points)")
    p.add_argument("--friction-aware", action="store_true", default=None,
                   help="keep u_d + T_f (eq. 19-20 friction) within the limits "
                   "(default: planner.friction_aware)")
    p.add_argument("--csv", metavar="OUT", help="write the sampled trajectory as CSV")
    p.add_argument("--plot", metavar="OUT.png", help="draw the phase plane (velocity limit curve, "
                   "optimal curve, switching points) and the torques")
    p.add_argument("--trapezoid", action="store_true",
                   help="with --plot: add the equivalent trapezoid (paper Fig 13)")
    p.set_defaults(func=run)


def add_limit_options(p):
    g = p.add_mutually_exclusive_group()
    g.add_argument("--torque-limit", type=float, metavar="NM", default=None,
                   help="symmetric limits ±NM on every joint (default: the config's limits)")
    g.add_argument("--torque-limits", metavar="FILE", default=None,
                   help="YAML with torque_max and torque_min per joint (the config's limits section; for a "
                   "serial arm also velocity_max, acceleration_max, and what the file leaves out "
                   "stays the config's)")


def limits_from_args(model, args):
    """The limits the options ask for, validated: a LimitsConfig for the five-bar, a
    SerialLimitsConfig filled in from the URDF for a serial arm."""
    serial = isinstance(model, SerialModel)
    if getattr(args, "torque_limit", None) is not None:
        v, n = args.torque_limit, len(model.arm.joint_names)
        return replace(model.config.limits, torque_max=(v,) * n, torque_min=(-v,) * n)
    if getattr(args, "torque_limits", None):
        try:
            with open(args.torque_limits) as fh:
                data = yaml.safe_load(fh)
        except yaml.YAMLError as exc:
            raise ConfigError(f"--torque-limits {args.torque_limits!r}: not valid YAML ({exc})") from None
        if isinstance(data, dict) and "limits" in data:
            data = data["limits"]
        if not serial:
            return build(LimitsConfig, data, "limits")
        return override_limits(model.config.limits, build(SerialLimitsConfig, data, "limits"), model.arm)
    return model.config.limits


def plan_from_args(args):
    model = model_from_args(args)
    cfg = model.config.planner
    limits = limits_from_args(model, args)
    aware = cfg.friction_aware if args.friction_aware is None else args.friction_aware
    nominal = nominal_plan(model, limits=limits, method=args.method, grid_points=args.grid,
                           friction_aware=aware, period=cfg.sample_period)
    return model, limits, nominal.friction, nominal.result


def summary(model, limits, friction, result) -> dict:
    traj = result.trajectory
    usage = limit_usage(traj, limits)
    unit = path_unit(traj)
    info = {"motion_time_s": result.motion_time, f"path_length_{unit}": float(model.path.length)}
    if traj.tip is not None:
        info["peak_tip_speed_m_s"] = float(traj.tip_speed.max())
        info["mean_tip_speed_m_s"] = float(model.path.length / result.motion_time)
    info.update({
        "max_abs_torque_nm": np.abs(traj.torque).max(axis=0).tolist(),
        "torque_max_nm": list(limits.torque_max),
        "torque_min_nm": list(limits.torque_min),
        "method": result.method,
        "grid_points": result.grid_points,
        "solve_time_s": result.solve_time_s,
        "grid_time_s": result.meta["grid_time_s"],
        "samples": len(traj),
        "sample_period_s": traj.sample_period,
        "friction_aware": friction is not None,
        **usage,
        "switching_points": [p.to_dict(traj.joint_names) for p in result.phase.switching_points],
        "switches": [{"s": s, "kind": k} for s, k in result.phase.switches],
    })
    if isinstance(model, SerialModel):
        info["joints"] = joint_usage(traj, limits)
    if friction is not None:
        rigid = plan(model, limits=limits, method=result.method, grid_points=result.grid_points,
                     sample_period=traj.sample_period)
        info["rigid_motion_time_s"] = rigid.motion_time
        info["friction_time_increase"] = result.motion_time / rigid.motion_time - 1.0
        with_friction = rigid.trajectory.torque + friction.torque(rigid.trajectory.theta_dot)
        info["rigid_plan_with_friction_max_torque_ratio"] = limit_usage(
            rigid.trajectory, limits, torque=with_friction)["max_torque_ratio"]
    return info


def path_unit(traj) -> str:
    """Unit of the path parameter s: m along the five-bar's tip path, rad along a joint path."""
    return "m" if traj.tip is not None else "rad"


def _limit(values, i):
    """values[i] as a float, None where there is no limit (no list, or inf)."""
    return None if values is None or not np.isfinite(values[i]) else float(values[i])


def joint_usage(traj, limits) -> dict:
    """Per joint (by name): peak |torque|, the worst torque/limit ratio (the side the torque is on),
    peak |speed| and |acceleration| against velocity_max and acceleration_max (None: no limit)."""
    tau = traj.torque
    ratio = np.maximum(tau / np.asarray(limits.torque_max), tau / np.asarray(limits.torque_min)).max(axis=0)
    vmax, amax = getattr(limits, "velocity_max", None), getattr(limits, "acceleration_max", None)
    out = {}
    for i, name in enumerate(traj.joint_names):
        speed, accel = float(np.abs(traj.theta_dot[:, i]).max()), float(np.abs(traj.theta_ddot[:, i]).max())
        v, a = _limit(vmax, i), _limit(amax, i)
        out[name] = {"max_abs_torque_nm": float(np.abs(tau[:, i]).max()),
                     "torque_max_nm": float(limits.torque_max[i]),
                     "torque_min_nm": float(limits.torque_min[i]),
                     "max_torque_ratio": float(ratio[i]),
                     "peak_speed_rad_s": speed, "velocity_max_rad_s": v,
                     "speed_ratio": None if v is None else speed / v,
                     "peak_acceleration_rad_s2": accel, "acceleration_max_rad_s2": a,
                     "acceleration_ratio": None if a is None else accel / a}
    return out


def write_csv(traj, out: str) -> None:
    names = traj.joint_names
    u = path_unit(traj)
    cols = {"t_s": traj.t, f"s_{u}": traj.s, f"s_dot_{u}_s": traj.s_dot, f"s_ddot_{u}_s2": traj.s_ddot}
    for i, n in enumerate(names):
        cols[f"{n}_theta_rad"] = traj.theta[:, i]
        cols[f"{n}_theta_dot_rad_s"] = traj.theta_dot[:, i]
        cols[f"{n}_theta_ddot_rad_s2"] = traj.theta_ddot[:, i]
        cols[f"{n}_torque_nm"] = traj.torque[:, i]
    if traj.tip is not None:
        cols["tip_x_m"], cols["tip_y_m"] = traj.tip[:, 0], traj.tip[:, 1]
        cols["tip_speed_m_s"] = traj.tip_speed
    write_columns(out, cols, fmt=".17g")  # full precision: the positions can be differentiated


def run(args) -> int:
    model, limits, friction, result = plan_from_args(args)
    serial = isinstance(model, SerialModel)
    if args.trapezoid and serial:
        raise ConfigError("--trapezoid: the equivalent trapezoid is a tip-speed profile of the five-bar; "
                          "a serial arm's path is in joint space")
    info = summary(model, limits, friction, result)
    if args.csv:
        write_csv(result.trajectory, args.csv)
        info["csv"] = args.csv
    if args.plot:
        from ..plots.phase_plot import plot_phase

        trap = None
        if args.trapezoid:
            trap = equivalent_trapezoid(model, result.motion_time,
                                        sample_period=result.trajectory.sample_period, limits=limits)
        plot_phase(result, args.plot, limits=limits, trapezoid=trap, s_unit=path_unit(result.trajectory))
        info["plot"] = args.plot
    if args.json:
        print_json(info)
        return 0
    lim = f"[{', '.join(f'{lo:g}..{hi:g}' for lo, hi in zip(limits.torque_min, limits.torque_max))}] N m"
    print(f"motion time         {info['motion_time_s']:.4f} s  ({info['method']}, N = {info['grid_points']},"
          f" {info['solve_time_s'] * 1e3:.1f} ms)")
    print(f"torque limits       {lim}{'  friction-aware' if friction is not None else ''}")
    if serial:
        print(f"path                {info['path_length_rad']:.3f} rad in joint space ({model.arm.n} joints, "
              f"{Path(model.arm.source).name})")
    else:
        print(f"tip speed           peak {info['peak_tip_speed_m_s']:.3f} m/s, mean "
              f"{info['mean_tip_speed_m_s']:.3f} m/s over {info['path_length_m']:.3f} m")
    print(f"max |torque|        {np.round(info['max_abs_torque_nm'], 3).tolist()} N m  (worst "
          f"|τ|/limit {info['max_torque_ratio']:.5f}; saturated on {info['saturated_fraction']:.1%} of "
          f"{info['samples']} samples)")
    if friction is not None:
        print(f"friction            +{info['friction_time_increase']:.2%} motion time; the rigid plan "
              f"with friction needs {info['rigid_plan_with_friction_max_torque_ratio']:.2f}x the limit")
    for name, j in info.get("joints", {}).items():
        vmax = "no limit" if j["velocity_max_rad_s"] is None else f"limit {j['velocity_max_rad_s']:g}"
        print(f"  {name:<18}|τ| {j['max_abs_torque_nm']:.3f} N m (τ/limit {j['max_torque_ratio']:.4f}), "
              f"|q̇| {j['peak_speed_rad_s']:.3f} rad/s ({vmax})")
    u = path_unit(result.trajectory)
    for sp in info["switching_points"]:
        print(f"switching point     s = {sp['s']:.4f} {u}  {sp['kind']:<13} ṡ = {sp['s_dot']:.3f} {u}/s"
              f"{'  (on the optimal profile)' if sp['on_profile'] else ''}")
    for key in ("csv", "plot"):
        if key in info:
            print(f"{key:<20}{info[key]}")
    return 0
