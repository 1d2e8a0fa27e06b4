"""A serial arm's model bundle: its config with the limits filled in from the URDF, the arm and
the joint-space path, each per-joint list checked against the arm's joint count.

Limits: a value in the config replaces the URDF's. torque_max defaults to the URDF's `effort`,
torque_min to -torque_max, velocity_max to the URDF's `velocity`, acceleration_max to none. A
URDF entry of 0 (the placeholder many URDFs carry) gives no value: a missing effort must then
come from the config, a missing velocity leaves that joint's speed free (inf; velocity_max is
None when no joint has one). A joint whose URDF range is empty (lower = upper) has no position
limit.

The default path (no `path` section) runs through 5 waypoints at fixed fractions of each joint's
range (`DEFAULT_PATH`) [ours]: even joints (0, 2, ...) sweep 0.3 -> 0.7 of their range, odd joints
swing 0.5 -> 0.6 -> 0.5 -> 0.4 -> 0.5, a curve in joint space that keeps 30 % of the range clear
of each limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np

from ..config import check_samples
from ..errors import ConfigError
from ..robot_config import (
    RobotConfig,
    SerialArmConfig,
    SerialLimitsConfig,
    is_file_name,
    load_robot_config,
    robot_config_path,
)
from .joint_path import JointPath
from .serial_arm import ROBOTS, SerialArm

# fractions of each joint's range at the 5 default waypoints: (even joints, odd joints) [ours]
DEFAULT_PATH = ((0.3, 0.4, 0.5, 0.6, 0.7), (0.5, 0.6, 0.5, 0.4, 0.5))


@dataclass(frozen=True)
class SerialModel:
    """config (limits filled in), arm, path: what `planner.plan` takes."""

    config: RobotConfig
    arm: SerialArm
    path: JointPath


def build_serial_model(config: RobotConfig) -> SerialModel:
    a = config.arm
    if is_file_name(a.urdf):
        arm = SerialArm.from_urdf(a.urdf, a.joint_names, a.gravity)
    else:
        arm = SerialArm.from_robot(a.urdf, a.joint_names, a.gravity)
    if a.tool_frame is not None:
        arm.use_tool_frame(a.tool_frame)
    config = replace(config, limits=resolve_limits(config.limits, arm))
    n = arm.n
    if config.friction is not None and len(config.friction.motors) != n:
        raise ConfigError(f"friction.motors: expected {n} entries (one per joint: "
                          f"{', '.join(arm.joint_names)}), got {len(config.friction.motors)}")
    config = resolve_sim_sections(config, arm)
    lower, upper = position_limits(arm)
    if config.path is None:
        waypoints, samples = default_waypoints(arm), 50
    else:
        waypoints, samples = config.path.waypoints, config.path.check_samples
        check_samples(f"path.check_samples x pieces ({samples} x {len(waypoints) - 1})",
                      samples * (len(waypoints) - 1))
        for i, p in enumerate(waypoints):
            if len(p) != n:
                raise ConfigError(f"path.waypoints[{i}]: expected {n} angles (one per joint: "
                                  f"{', '.join(arm.joint_names)}), got {len(p)}")
    path = JointPath(waypoints, lower, upper, arm.joint_names, check_samples=samples)
    return SerialModel(config, arm, path)


def with_config(model: SerialModel, config: RobotConfig) -> SerialModel:
    """`model` with `config` (same arm and path; e.g. the node's parameters applied): its limits
    and the plant's and controller's torque limits filled in as `build_serial_model` does."""
    config = replace(config, limits=resolve_limits(config.limits, model.arm))
    return replace(model, config=resolve_sim_sections(config, model.arm))


def _check_joints(where: str, values, arm: SerialArm) -> None:
    if values is not None and len(values) != arm.n:
        raise ConfigError(f"{where}: expected {arm.n} values (one per joint: {', '.join(arm.joint_names)}), "
                          f"got {len(values)}")


def resolve_sim_sections(config: RobotConfig, arm: SerialArm) -> RobotConfig:
    """`config` with the plant's and the controller's per-joint lists checked against the arm's
    joints and their torque limits filled in: plant.torque_limit defaults to the limits'
    torque_max (which `resolve_limits` filled in), controller.torque_limit to the plant's."""
    plant, ctrl = config.plant, config.controller
    if plant is not None:
        for key in ("gear_ratio", "rotor_inertia", "viscous", "coulomb", "torque_limit"):
            _check_joints(f"plant.{key}", getattr(plant, key), arm)
        if plant.drive == "direct":
            for key in ("direct_drive", "as_built"):
                section = getattr(plant, key)
                for f in fields(section) if section is not None else ():
                    if isinstance(getattr(section, f.name), tuple):
                        _check_joints(f"plant.{key}.{f.name}", getattr(section, f.name), arm)
            plant = replace(plant, torque_limit=plant.direct_drive.torque_limits())
        elif plant.torque_limit is None:
            plant = replace(plant, torque_limit=tuple(abs(v) for v in config.limits.torque_max))
    if ctrl is not None:
        for key in ("torque_kp", "torque_kv", "torque_limit"):
            _check_joints(f"controller.{key}", getattr(ctrl, key), arm)
        if ctrl.torque_limit is None:
            if plant is None:
                raise ConfigError("controller.torque_limit: give one per joint (there is no plant "
                                  "section to take the drive's limit from)")
            ctrl = replace(ctrl, torque_limit=plant.torque_limit)
    return replace(config, plant=plant, controller=ctrl)


def robot_config(name: str) -> RobotConfig:
    """The packaged config of robot `name` (`config/<name>.yaml`), else the URDF defaults of
    example-robot-data's robot `name`."""
    path = robot_config_path(name)
    if path is not None:
        return load_robot_config(path)
    if name not in ROBOTS:
        raise ConfigError(f"--robot: unknown robot {name!r}; expected one of {', '.join(sorted(ROBOTS))}"
                          " (or give --urdf FILE or --config FILE)")
    return RobotConfig(arm=SerialArmConfig(urdf=name))


def resolve_limits(limits: SerialLimitsConfig, arm: SerialArm, where: str = "limits") -> SerialLimitsConfig:
    """`limits` with every torque limit and the speed limits filled in from the URDF (module
    docstring), each list checked to hold one value per joint."""
    names = ", ".join(arm.joint_names)
    for key in ("torque_max", "torque_min", "velocity_max", "acceleration_max"):
        v = getattr(limits, key)
        if v is not None and len(v) != arm.n:
            raise ConfigError(f"{where}.{key}: expected {arm.n} values (one per joint: {names}), "
                              f"got {len(v)}")
    tmax = limits.torque_max
    if tmax is None:
        missing = [j for j, e in zip(arm.joint_names, arm.effort_limit) if not e > 0.0]
        if missing:
            raise ConfigError(f"{where}.torque_max: the URDF {arm.source} gives no effort limit for "
                              f"{', '.join(missing)} (effort = 0); give one per joint")
        tmax = tuple(float(e) for e in arm.effort_limit)
    tmin = limits.torque_min if limits.torque_min is not None else tuple(-v for v in tmax)
    vmax = limits.velocity_max
    if vmax is None:
        v = tuple(float(x) if x > 0.0 else math.inf for x in arm.velocity_limit)
        vmax = None if all(math.isinf(x) for x in v) else v
    return replace(limits, torque_max=tmax, torque_min=tmin, velocity_max=vmax)


def position_limits(arm: SerialArm):
    """(lower, upper) (n,) rad: the URDF's, ±inf for a joint whose range is empty."""
    empty = ~(arm.position_upper > arm.position_lower)
    return (np.where(empty, -np.inf, arm.position_lower), np.where(empty, np.inf, arm.position_upper))


def default_waypoints(arm: SerialArm) -> np.ndarray:
    """The 5 default waypoints (5, n) rad at `DEFAULT_PATH`'s fractions of each joint's range."""
    lower, upper = position_limits(arm)
    free = [j for j, lo, hi in zip(arm.joint_names, lower, upper) if not np.isfinite(hi - lo)]
    if free:
        raise ConfigError(f"path: the URDF {arm.source} gives {', '.join(free)} no position range "
                          "to place the default path in; give path.waypoints")
    frac = np.array([DEFAULT_PATH[j % 2] for j in range(arm.n)]).T  # (5, n)
    return lower + frac * (upper - lower)


def override_limits(limits: SerialLimitsConfig, given: SerialLimitsConfig, arm: SerialArm,
                    where: str = "limits") -> SerialLimitsConfig:
    """`limits` with the values `given` has replacing its own (a torque_max given alone brings
    torque_min = -torque_max), checked against the arm's joints."""
    if given.torque_max is not None and given.torque_min is None:
        given = replace(given, torque_min=tuple(-v for v in given.torque_max))
    keys = ("torque_max", "torque_min", "velocity_max", "acceleration_max")
    merged = {k: getattr(limits, k) if getattr(given, k) is None else getattr(given, k) for k in keys}
    return resolve_limits(SerialLimitsConfig(**merged), arm, where)
