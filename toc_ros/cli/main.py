"""`toc-ros`: one command with a subcommand per job (path, plan, simulate, ...).

Each subcommand lives in its own module exposing `register(subparsers)`, which adds its
parser and sets `func(args) -> int`. Errors from the core (`TocError`) become a one-line
reason on stderr and exit status 2, never a traceback. A reader that closes stdout early
(`toc-ros plan | head`) is not an error: the command stops quietly with status 141, the
status a shell reports for any tool stopped by SIGPIPE (128 + 13), so that a pipeline under
`set -o pipefail` sees the same as with `seq 100000 | head`.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import sys

from .. import __version__
from ..core.errors import TocError

# subcommand modules, in the order `--help` lists them
SUBCOMMANDS = ["path_cmd", "simulate_cmd", "tune_cmd", "plan_cmd", "trapezoid_cmd", "identify_cmd",
               "openloop_cmd", "learn_cmd", "experiments_cmd", "bench_cmd", "robustness_cmd"]


def add_common(parser: argparse.ArgumentParser, json_flag: bool = True, robots: bool = False) -> None:
    """Options every subcommand takes; `robots`: also --robot and --urdf (a serial arm from its
    URDF, for the subcommands that take one: plan, simulate, bench). Without them the subcommand
    refuses a serial-arm config (`five_bar_only`: what it runs models the five-bar only)."""
    group = parser.add_mutually_exclusive_group() if robots else parser
    group.add_argument("--config", metavar="FILE", default=None,
                       help="YAML config (default: the installed config/dda.yaml)"
                       + ("; a serial-arm config has arm.urdf (docs/robots.md)" if robots else ""))
    if robots:
        group.add_argument("--robot", metavar="NAME", default=None,
                           help="serial arm by name: the packaged config/NAME.yaml (ur5, panda, "
                           "double_pendulum), else example-robot-data's robot NAME with the URDF's "
                           "limits and a default path")
        group.add_argument("--urdf", metavar="FILE", default=None,
                           help="serial arm from a URDF file, with its limits and a default path")
    else:
        parser.set_defaults(five_bar_only=True)
    if json_flag:
        parser.add_argument("--json", action="store_true", help="print one JSON object")


def model_from_args(args):
    """The model the options --config, --robot and --urdf ask for (`load_model`): the five-bar's
    `Model` by default, a serial arm's `SerialModel` for --robot, --urdf or a serial-arm config."""
    from ..core.model.model import load_model

    return load_model(getattr(args, "config", None), robot=getattr(args, "robot", None),
                      urdf=getattr(args, "urdf", None))


def refuse_serial_config(args) -> None:
    """ConfigError when a subcommand that needs the five-bar's plant model gets a serial-arm config."""
    from ..core.config import read_config_file
    from ..core.errors import ConfigError
    from ..core.robot_config import is_robot_data

    if getattr(args, "five_bar_only", False) and getattr(args, "config", None) is not None:
        if is_robot_data(read_config_file(args.config)):
            raise ConfigError(f"--config {args.config}: a serial-arm config (arm.urdf); `{args.command}` "
                              "needs a five-bar config (only the five-bar has a plant model and a tip "
                              "path); a serial arm is planned with toc-ros plan and simulated with "
                              "toc-ros simulate")


def add_seed(parser: argparse.ArgumentParser) -> None:
    """The --seed option: plant.seed of the run (the trial-to-trial friction drift)."""
    parser.add_argument("--seed", type=int, metavar="N", default=None,
                        help="plant.seed for this run: the draw of the trial-to-trial friction drift "
                        "(same seed, same numbers; default: the config's)")


def seeded(model, seed: int | None):
    """`model` with plant.seed set to `seed` (checked as the config checks it, errors naming
    --seed); `model` itself when `seed` is None."""
    if seed is None:
        return model
    from dataclasses import replace

    from ..core.config import PlantConfig, check_field

    seed = check_field(PlantConfig, "seed", seed, "--seed")
    cfg = model.config
    return replace(model, config=replace(cfg, plant=replace(cfg.plant, seed=seed)))


def print_json(obj) -> None:
    json.dump(obj, sys.stdout, indent=2, allow_nan=False)
    sys.stdout.write("\n")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="toc-ros",
        description="Time-optimal control along specified paths (Shiller, Chang & Wong 1996): "
                    "offline planning, simulation and experiments.")
    parser.add_argument("--version", action="version", version=f"toc-ros {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in SUBCOMMANDS:
        importlib.import_module(f"{__package__}.{name}").register(sub)
    return parser


# exit status when the reader of stdout has gone: 128 + SIGPIPE, as a shell reports it
EXIT_PIPE_CLOSED = 141


def main(argv=None) -> int:
    try:
        try:
            return _run(argv)
        finally:
            sys.stdout.flush()  # a closed pipe raises here, not in the interpreter's final flush
    except BrokenPipeError:
        # what is still buffered goes nowhere: the interpreter's flush at exit must not raise
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
        return EXIT_PIPE_CLOSED


def _run(argv) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        refuse_serial_config(args)
        return int(args.func(args) or 0)
    except TocError as exc:
        print(f"toc-ros {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # the reader of stdout has gone: `main` ends quietly
        raise
    except OSError as exc:
        print(f"toc-ros {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"toc-ros {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
