"""Helpers of scripts/launch.sh: the run's params file, and the summary table.

    python -m toc_ros.nodes.launch_tools params --mode MODE [--torque-limit NM] [--plant LEVEL]
        [--timing lockstep|realtime] [--out DIR] [--dds-profile FILE] [--repeat N] [--robot NAME]
        > params.yaml
        (--robot: the packaged config/NAME.yaml of a serial arm, e.g. ur5, as every node's config_file)
        (--dds-profile: also write `graph.DDS_PROFILE`, the Fast DDS discovery timing, to FILE)
    python -m toc_ros.nodes.launch_tools summary FILE     (prints the table)
    python -m toc_ros.nodes.launch_tools repetition FILE K | repetitions FILE
        (one line of the K-th repetition of the evaluator's summaries.jsonl | their table)
    python -m toc_ros.nodes.launch_tools params-doc       (the parameter tables of docs/ros.md)

The params file has one `/**` section that every node reads (a node ignores the names it
does not declare); the mode's preshaper stages come from `core.sim.modes.MODES`, the table
`toc-ros simulate --mode` uses, a module that imports nothing (the simulator loads numba, scipy
and the plant, about a second of CPU, and launch.sh starts no node before the params file is
written).
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from pathlib import Path

import yaml

from ..core.config import PLANT_LEVELS, load_config, to_dict
from ..core.sim.modes import MODES

REALTIME_PRIORITY = 50


def params(mode: str, torque_limit: float | None, plant: str | None, timing: str, out_dir: str,
           repetitions: int = 1, robot: str | None = None) -> dict:
    p = {} if robot is None else {"config_file": str(robot_config_file(robot))}
    p.update({f"preshaper.{k}": v for k, v in MODES[mode].items()})
    p.update({"profile": "trapezoid" if mode == "trapezoid" else "optimal", "timing": timing,
              "mode_label": mode, "output_dir": out_dir})
    if timing == "realtime":
        p["realtime_priority"] = REALTIME_PRIORITY  # plant and controller; refused without privilege
        p["batch_period"] = 0.0  # the recorder: log times are the run's times, take each as it comes
    if torque_limit is not None:
        p["limits.torque_max"] = [float(torque_limit)] * 2
        p["limits.torque_min"] = [-float(torque_limit)] * 2
    if plant is not None:
        p["plant.level"] = plant
    if repetitions > 1:  # the planner runs them; the preshaper learns from every tick's encoder
        p.update({"repetitions": repetitions, "learn": True, "state_publish_period": 0.0})
    return {"/**": {"ros__parameters": p}}


# what the graph runs for a serial arm (`core.sim.serial_runner.SERIAL_MODES`, its plant levels)
SERIAL_MODES = ("pd", "preshape", "preshape-friction")


def robot_config_file(name: str) -> Path:
    """The packaged config of robot `name` (config/<name>.yaml, a serial arm's); ConfigError
    naming --robot when there is none."""
    from ..core.errors import ConfigError
    from ..core.robot_config import is_robot_data, robot_config_path

    path = robot_config_path(name)
    if path is None:
        raise ConfigError(f"--robot: no packaged config config/{name}.yaml (the packaged serial arms: "
                          f"{', '.join(packaged_robots()) or 'none'})")
    from ..core.config import read_config_file

    if not is_robot_data(read_config_file(path)):
        raise ConfigError(f"--robot: {path} is the five-bar's config (run without --robot)")
    return path


def packaged_robots() -> list[str]:
    """Names of the packaged serial-arm configs (config/<name>.yaml whose arm has urdf)."""
    from ..core.config import default_config_path, read_config_file
    from ..core.robot_config import is_robot_data

    out = []
    for f in sorted(default_config_path().parent.glob("*.yaml")):
        try:
            if is_robot_data(read_config_file(f)):
                out.append(f.stem)
        except Exception:  # (a file that does not load is no robot to offer)
            continue
    return out


def check_robot_run(robot: str, mode: str, torque_limit, plant, repetitions: int) -> str | None:
    """The reason a launch of serial arm `robot` cannot run with these options, else None."""
    if mode not in SERIAL_MODES:
        return f"--mode {mode}: a serial arm runs {', '.join(SERIAL_MODES)} (the trapezoid is a tip-speed " \
               "profile of the five-bar)"
    if torque_limit is not None:
        return ("--torque-limit: a serial arm's torque limits are per joint, from its config "
                "(limits.torque_max)")
    if plant is not None:
        from ..core.robot_config import level_refusal, load_robot_config

        refused = level_refusal(f"--plant (config/{robot}.yaml)", plant,
                                load_robot_config(robot_config_file(robot)).plant.drive)
        if refused:
            return refused
    if repetitions > 1:
        return "--repeat: the repetitions learn the five-bar's reference; a serial arm runs one motion"
    return None


def repetition_line(s: dict) -> str:
    """One line of a repetition's summary (a line of the evaluator's summaries.jsonl)."""
    torque = " / ".join(f"{x:.2f}" for x in s["max_abs_motor_torque_nm"])
    return (f"repetition {s.get('repetition', '?'):>3}: mean tracking error "
            f"{s['mean_tracking_error_mm']:.4f} mm, mean geometric error "
            f"{s['mean_geometric_error_mm']:.4f} mm, max |motor torque| {torque} N m")


def repetitions_table(rows: list[dict]) -> str:
    """The repetitions as a markdown table."""
    lines = ["| repetition | mean tracking mm | max tracking mm | mean geometric mm | max motor torque N m |",
             "|---|---|---|---|---|"]
    for s in rows:
        lines.append(f"| {s.get('repetition', '?')} | {s['mean_tracking_error_mm']:.4f} | "
                     f"{s['max_tracking_error_mm']:.4f} | {s['mean_geometric_error_mm']:.4f} | "
                     + " / ".join(f"{x:.2f}" for x in s["max_abs_motor_torque_nm"]) + " |")
    return "\n".join(lines)


def serial_rows(s: dict) -> list[tuple[str, str]]:
    """The rows of a serial arm's summary (`report.serial_summary`: joint-space errors in rad)."""
    mrad = lambda v: " / ".join(f"{1e3 * x:.4f}" for x in v)  # noqa: E731
    tool = [] if "tool_frame" not in s else [
        ("tool tracking error", f"mean {s['mean_tool_tracking_error_mm']:.4f} mm, max "
                                f"{s['max_tool_tracking_error_mm']:.4f} mm ({s['tool_frame']})"),
        ("tool geometric error", f"mean {s['mean_tool_geometric_error_mm']:.4f} mm, max "
                                 f"{s['max_tool_geometric_error_mm']:.4f} mm")]
    return [
        ("robot", f"{s.get('robot')} ({len(s['joints'])} joints: {', '.join(s['joints'])})"),
        ("mode", f"{s.get('mode') or '?'} ({s.get('plant')} plant, {s.get('drive')} drive, "
                 f"{s.get('timing')})"),
        ("motion time", f"{s['motion_time_s']:.3f} s"),
        ("tracking error", f"mean {1e3 * s['mean_tracking_error_rad']:.4f} mrad, max "
                           f"{1e3 * s['max_tracking_error_rad']:.4f} mrad (joint-space distance)"),
        ("joint error, mean", f"{mrad(s['mean_joint_error_rad'])} mrad"),
        ("joint error, max", f"{mrad(s['max_joint_error_rad'])} mrad"),
        ("final error", f"{1e3 * s['final_tracking_error_rad']:.4f} mrad"),
        *tool,
        ("peak torque", " / ".join(f"{x:.1f}" for x in s["max_abs_torque_nm"]) + " N m"),
        ("saturated", f"{100 * s['saturated_fraction']:.1f} % of the periods"),
    ]


def summary_table(s: dict) -> str:
    pair = lambda v: " / ".join(f"{x:.2f}" for x in v)  # noqa: E731
    if "joints" in s:
        rows = serial_rows(s)
    else:
        rows = [
            ("mode", f"{s.get('mode') or '?'} ({s.get('plant')} plant, {s.get('drive')} drive, "
                     f"±{s.get('torque_limit_nm', 0):g} N m, {s.get('timing')})"),
            ("motion time", f"{s['motion_time_s']:.3f} s"),
            ("tracking error", f"mean {s['mean_tracking_error_mm']:.3f} mm, "
                               f"max {s['max_tracking_error_mm']:.3f} mm"),
            ("geometric error", f"mean {s['mean_geometric_error_mm']:.3f} mm, "
                                f"max {s['max_geometric_error_mm']:.3f} mm"),
            ("peak motor torque", f"{pair(s['max_abs_motor_torque_nm'])} N m (joint 1 / 2)"),
            ("saturated", f"{100 * s['saturated_fraction']:.1f} % of the motion"),
        ]
    if s.get("real_time_factor"):
        rows.append(("loop speed", f"{s['real_time_factor']:.2f}x real time ({s['simulated_time_s']:.3f} s "
                                   f"simulated in {s['loop_wall_time_s']:.3f} s)"))
    for who in ("controller", "plant"):
        j = s.get(f"{who}_jitter")
        if j:
            rows.append((f"{who} period error", f"median {j['median_period_error_us']:.0f} us, p99 "
                         f"{j['p99_period_error_us']:.0f} us, max {j['max_period_error_us']:.0f} us, "
                         f"{j['overruns']} overruns in {j['ticks']} ticks"))
    if s.get("controller_safe_stops"):
        rows.append(("safe stops", str(s["controller_safe_stops"])))
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:<{width}}  {v}" for k, v in rows)


def params_doc() -> str:
    """Markdown tables of every node's parameters, from the same metadata the nodes declare."""
    from .params import get_path, is_read_only, node_leaves

    config = to_dict(load_config())
    out = []
    for node in ("planner", "preshaper", "controller", "plant", "evaluator"):
        p = importlib.import_module(f"{__package__}.{node}_node").PARAMETERS
        defaults = to_dict(p["settings"]()) if p.get("settings") else {}
        out += [f"### {node}", "", "| parameter | default | unit | allowed | changes | description |",
                "|---|---|---|---|---|---|",
                f"| config_file | '' | | a YAML file | {'live' if p.get('config_file_dynamic') else 'start'} "
                "| the model and defaults ('' = packaged config/dda.yaml) |"]
        for leaf in node_leaves(**p):
            m = leaf.meta
            src = config if leaf.path[0] in config and leaf.path[0] in p.get("sections", ()) else defaults
            value = get_path(src, leaf.path)
            allowed = []
            if m.get("choices"):
                allowed.append(" / ".join(map(str, m["choices"])))
            if m.get("lo") is not None:
                allowed.append(f"{'>' if m.get('lo_open') else '>='} {m['lo']}")
            if m.get("hi") is not None:
                allowed.append(f"<= {m['hi']}")
            if m.get("length"):
                allowed.append(f"{m['length']} values")
            changes = "start" if is_read_only(leaf.name, p.get("read_only", ())) else "live"
            out.append(f"| `{leaf.name}` | {json.dumps(value)} | {m.get('unit', '')} | {', '.join(allowed)} "
                       f"| {changes} | {m.get('doc', '')} |")
        out.append("")
    return "\n".join(out)


def start_line(mode: str, torque_limit: float | None, plant: str | None, timing: str,
               robot: str | None = None) -> str:
    """What a run uses, the config's values filled in: mode, plant level, torque limits, timing."""
    if robot is not None:
        from ..core.robot_config import load_robot_config

        path = robot_config_file(robot)
        level = plant or load_robot_config(path).plant.level
        return (f"robot {robot} ({path}), mode {mode}, {level} plant, torque limits per joint from its "
                f"config, {timing}")
    cfg = load_config()
    if torque_limit is not None:
        limits = f"±{torque_limit:g}"
    elif len({*cfg.limits.torque_max, *(-lo for lo in cfg.limits.torque_min)}) == 1:
        limits = f"±{cfg.limits.torque_max[0]:g}"
    else:
        limits = f"{list(cfg.limits.torque_min)} .. {list(cfg.limits.torque_max)}"
    return f"mode {mode}, {plant or cfg.plant.level} plant, torque limits {limits} N m, {timing}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="launch_tools")
    sub = ap.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("params")
    p.add_argument("--mode", choices=list(MODES), default="preshape-friction")
    p.add_argument("--torque-limit", type=float, default=None)
    p.add_argument("--plant", choices=PLANT_LEVELS, default=None)
    p.add_argument("--timing", choices=("lockstep", "realtime"), default="lockstep")
    p.add_argument("--out", default="")
    p.add_argument("--dds-profile", default=None, metavar="FILE")
    p.add_argument("--repeat", type=int, default=1, metavar="N")
    p.add_argument("--robot", default=None, metavar="NAME")
    s = sub.add_parser("summary")
    s.add_argument("file")
    r = sub.add_parser("repetition")
    r.add_argument("file")
    r.add_argument("index", type=int)
    r = sub.add_parser("repetitions")
    r.add_argument("file")
    sub.add_parser("params-doc")
    args = ap.parse_args(argv)
    if args.cmd == "params-doc":
        print(params_doc())
        return 0
    if args.cmd == "params":
        if args.torque_limit is not None and not args.torque_limit > 0:
            print(f"launch: --torque-limit: expected a positive torque in N m, got {args.torque_limit}",
                  file=sys.stderr)
            return 2
        if args.repeat < 1:
            print(f"launch: --repeat: expected a whole number >= 1, got {args.repeat}", file=sys.stderr)
            return 2
        if args.robot is not None:
            from ..core.errors import ConfigError

            try:
                robot_config_file(args.robot)
            except ConfigError as exc:
                print(f"launch: {exc}", file=sys.stderr)
                return 2
            why = check_robot_run(args.robot, args.mode, args.torque_limit, args.plant, args.repeat)
            if why is not None:
                print(f"launch: --robot {args.robot}: {why}", file=sys.stderr)
                return 2
        if args.dds_profile:
            from .graph import DDS_PROFILE

            Path(args.dds_profile).write_text(DDS_PROFILE)
        yaml.safe_dump(params(args.mode, args.torque_limit, args.plant, args.timing, args.out, args.repeat,
                              args.robot), sys.stdout, sort_keys=False)
        line = start_line(args.mode, args.torque_limit, args.plant, args.timing, args.robot)
        print(f"[launch] {line}", file=sys.stderr)
        return 0
    if args.cmd in ("repetition", "repetitions"):
        with open(args.file) as fh:
            rows = [json.loads(line) for line in fh if line.strip()]
        print(repetition_line(rows[args.index - 1]) if args.cmd == "repetition" else repetitions_table(rows))
        return 0
    with open(args.file) as fh:
        print(summary_table(json.load(fh)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
