"""The model bundle most jobs start from: config, arm and path built and checked together.

`load_model` builds the five-bar's `Model` from a five-bar config (the default, the packaged
`config/dda.yaml`), or a serial arm's `SerialModel` (config, `SerialArm`, `JointPath`) from a config
whose `arm` has `urdf`, from a robot by name (`robot=`: its packaged `config/<name>.yaml`, else
example-robot-data's URDF with the defaults) or from a URDF file alone (`urdf=`).

`along_joint_path` puts either arm on a joint-space path (`JointPath`) in place of its
configured one: the planner needs only the arm's path coefficients in joint space, which the
five-bar's model gives as the serial arm's does.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

from ..config import Config, config_from_dict, default_config_path, read_config_file
from ..errors import ConfigError
from ..robot_config import RobotConfig, SerialArmConfig, is_robot_data, robot_config_from_dict
from .arm import FiveBarArm
from .joint_path import JointPath
from .path import TipPath
from .serial_model import SerialModel, build_serial_model, position_limits, robot_config


@dataclass(frozen=True)
class Model:
    config: Config
    arm: FiveBarArm
    path: TipPath


def build_model(config: Config) -> Model:
    arm = FiveBarArm(config.arm)
    return Model(config, arm, TipPath(config.path, arm))


def load_model(config_file: str | Path | None = None, *, robot: str | None = None,
               urdf: str | Path | None = None) -> Model | SerialModel:
    """Load the YAML config (default: packaged) and build the arm and path; or, with `robot` or
    `urdf` (at most one of the three), a serial arm's model (module docstring)."""
    given = [k for k, v in (("config", config_file), ("robot", robot), ("urdf", urdf)) if v is not None]
    if len(given) > 1:
        raise ConfigError(f"model: give one of a config file, a robot or a URDF, got {' and '.join(given)}")
    if robot is not None:
        return build_serial_model(robot_config(robot))
    if urdf is not None:
        return build_serial_model(RobotConfig(arm=SerialArmConfig(urdf=str(Path(urdf).absolute()))))
    path = Path(config_file) if config_file is not None else default_config_path()
    data = read_config_file(path)
    if is_robot_data(data):
        return build_serial_model(robot_config_from_dict(data, path.resolve().parent))
    return build_model(config_from_dict(data))


def along_joint_path(model: Model | SerialModel, waypoints, check_samples: int = 50) -> Model | SerialModel:
    """`model` moving along the joint-space path through `waypoints` (k, n) rad, in its joint
    order, in place of its configured path: a `JointPath` kept within the arm's joint ranges
    (the five-bar's arm.joint_min and arm.joint_max, a serial arm's URDF limits), checked at
    `check_samples` points per spline piece. PathError names the waypoint or path position."""
    if isinstance(model, SerialModel):
        lower, upper = position_limits(model.arm)
    else:
        lower, upper = model.config.arm.joint_min, model.config.arm.joint_max
    return replace(model, path=JointPath(waypoints, lower, upper, model.arm.joint_names, check_samples))


def reversed_model(model: Model | SerialModel) -> Model | SerialModel:
    """The same arm along the path traversed backwards (waypoints in reverse order: the same
    curve, since the natural spline through reversed chord-length knots is the mirror image),
    for the motion that returns the arm to the path's start."""
    if isinstance(model.path, JointPath):
        p = model.path
        return replace(model, path=JointPath(p.waypoints[::-1], p.lower, p.upper, p.joint_names))
    path = replace(model.config.path, waypoints=tuple(reversed(model.config.path.waypoints)))
    return build_model(replace(model.config, path=path))
