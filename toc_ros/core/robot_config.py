"""Configuration of a serial arm from its URDF: arm, joint-space path, limits, planner and
friction sections for planning; plant, controller, preshaper and runner sections for the offline
closed loop (`sim.serial_runner`); validated by `config.build` as the five-bar's sections are.

A YAML file is a serial-arm config when its `arm` section has `urdf` (`is_robot_data`). The
sections hold what the file says; what it leaves out comes from the URDF once the arm is loaded
(`model.serial_model.build_serial_model`): the torque limits default to ± the URDF's
`effort`, the speed limits to its `velocity`; a value in the config replaces the URDF's. Every
per-joint list is checked there against the arm's joint count, the error naming the field.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

from .config import (
    MAX_GRAVITY,
    MAX_INERTIA,
    MAX_SAMPLES,
    MotorFriction,
    PlannerConfig,
    PreshaperConfig,
    RunnerConfig,
    build,
    packaged_config_path,
    read_config_file,
    spec,
)
from .errors import ConfigError


def _field(where: str, key: str) -> str:
    return f"{where}.{key}" if where else key


def is_file_name(urdf: str) -> bool:
    """True when `arm.urdf` names a file (it has a directory or a suffix), False for a robot name."""
    return "/" in urdf or "\\" in urdf or "." in Path(urdf).name


@dataclass(frozen=True)
class SerialArmConfig:
    """The rigid-body model: a URDF file or an example-robot-data robot by name."""

    urdf: str = spec(doc="URDF file (a name with a directory or a suffix; a relative path is taken "
                     "from the YAML file's directory) or an example-robot-data robot by name "
                     "(serial_arm.ROBOTS: ur3, ur5, ur10, panda, double_pendulum)")
    joint_names: tuple[str, ...] | None = spec(None, doc="the joints the arm moves, in the URDF's "
                                               "chain order; the others are locked at 0 (default: "
                                               "every joint, or the robot's arm joints)")
    gravity: tuple[float, ...] | None = spec(None, doc="gravity in the base frame (default: "
                                             "(0, 0, -9.81))", unit="m/s^2", lo=-MAX_GRAVITY,
                                             hi=MAX_GRAVITY, length=3)
    tool_frame: str | None = spec(None, doc="the URDF frame whose origin is the tool point, for the "
                                  "tool's tracking and geometric errors (default: the last body "
                                  "on the last joint, e.g. the UR5's tool0)")

    def validate(self, where):
        if self.tool_frame is not None and not self.tool_frame.strip():
            raise ConfigError(f"{_field(where, 'tool_frame')}: expected a frame name or none, got ''")
        if not self.urdf.strip():
            raise ConfigError(f"{_field(where, 'urdf')}: expected a URDF file or a robot name, got ''")
        if self.joint_names is not None and len(set(self.joint_names)) != len(self.joint_names):
            raise ConfigError(f"{_field(where, 'joint_names')}: expected distinct names, got "
                              f"{list(self.joint_names)!r}")


@dataclass(frozen=True)
class JointPathConfig:
    """Joint-space path: waypoints joined by a C2 natural spline, parametrised by chord length."""

    waypoints: tuple[tuple[float, ...], ...] = spec(doc="joint-space waypoints [[q_1, ..., q_n], "
                                                    "...], one angle per joint", unit="rad")
    check_samples: int = spec(50, doc="samples per spline piece used to check the path against the "
                              "joint limits", lo=2, hi=MAX_SAMPLES)

    def validate(self, where):
        if len(self.waypoints) < 2:
            raise ConfigError(f"{_field(where, 'waypoints')}: expected at least 2 points, "
                              f"got {len(self.waypoints)}")


@dataclass(frozen=True)
class SerialLimitsConfig:
    """Box limits per joint. None: from the URDF (torque_max: its effort; torque_min: -torque_max;
    velocity_max: its velocity); acceleration_max None: no acceleration limit."""

    torque_max: tuple[float, ...] | None = spec(None, doc="upper torque limit per joint (default: "
                                                "the URDF's effort)", unit="N m", lo=0.0, lo_open=True)
    torque_min: tuple[float, ...] | None = spec(None, doc="lower torque limit per joint (default: "
                                                "-torque_max)", unit="N m")
    velocity_max: tuple[float, ...] | None = spec(None, doc="speed limit |q̇| per joint (default: "
                                                  "the URDF's velocity)", unit="rad/s", lo=0.0,
                                                  lo_open=True)
    acceleration_max: tuple[float, ...] | None = spec(None, doc="acceleration limit |q̈| per joint "
                                                      "(default: none)", unit="rad/s^2", lo=0.0,
                                                      lo_open=True)

    def validate(self, where):
        for i, v in enumerate(self.torque_min or ()):
            if not v < 0.0:
                raise ConfigError(f"{_field(where, 'torque_min')}[{i}]: expected a number < 0, "
                                  f"got {v!r}")


@dataclass(frozen=True)
class SerialFrictionConfig:
    """The friction lines of eq. 19-20 (offset and viscous slope per direction), one pair per joint."""

    motors: tuple[MotorFriction, ...] = spec(doc="friction lines of each joint, in joint order")


MAX_GEAR_RATIO = 1.0e4
MAX_STEP = 0.01  # s, the longest internal step of the plant
SERIAL_PLANT_LEVELS = ("ideal", "friction", "full")  # the levels of plant.serial_plant.SerialPlant
SERIAL_DRIVES = ("geared", "direct")  # plant.drive
DRIVE_LEVELS = {"geared": ("ideal", "friction"), "direct": SERIAL_PLANT_LEVELS}


def level_refusal(field: str, level: str, drive: str) -> str | None:
    """Why `level` is not a plant level of a serial arm's `drive`, naming `field` (the config
    key or the option it came from); None when it is one."""
    levels = DRIVE_LEVELS.get(drive, SERIAL_PLANT_LEVELS)
    if level in levels:
        return None
    why = (" (the full level models a direct drive's motors and drivers, which the geared servo does "
           "not have: drive: direct, e.g. config/ur5_direct.yaml)" if level == "full" else "")
    return f"{field}: expected one of {', '.join(levels)} for the {drive} drive, got {level!r}{why}"


@dataclass(frozen=True)
class SerialDirectDriveConfig:
    """A direct-drive motor and its driver on each joint (`plant.direct_drive`): the five-bar's
    Dynaserv drive (`core/plant/driver.py`, `motor.py`, `encoder.py`) with one value per joint
    where a list. Torque mode: the driver turns the torque command into a current command T / K_t."""

    torque_constant: tuple[float, ...] = spec(doc="torque constant K_t (= back-EMF constant) per joint",
                                              unit="N m/A", lo=0.0, lo_open=True)
    resistance: tuple[float, ...] = spec(doc="winding resistance R per phase, per joint", unit="ohm",
                                         lo=0.0, lo_open=True)
    inductance: tuple[float, ...] = spec(doc="winding inductance L per phase, per joint", unit="H",
                                         lo=0.0, lo_open=True)
    rotor_teeth: tuple[int, ...] = spec(doc="rotor teeth N per joint (electrical angle N theta)", lo=1)
    flux_harmonic: tuple[float, ...] = spec(doc="fifth-harmonic share of the flux per joint (torque "
                                            "ripple at 6 N theta)", lo=-0.5, hi=0.5)
    peak_torque: tuple[float, ...] = spec(doc="rated peak torque per joint: the driver's command limit "
                                          "and the current limiter's torque", unit="N m", lo=0.0,
                                          lo_open=True)
    peak_speed: tuple[float, ...] = spec(doc="rated peak speed per joint (over-speed protection)",
                                         unit="rad/s", lo=0.0, lo_open=True)
    current_limit: tuple[float, ...] = spec(doc="current command limit per joint", unit="A", lo=0.0,
                                            lo_open=True)
    current_gain_asymmetry: tuple[float, ...] = spec(doc="current amplifier gain error per joint, + in "
                                                     "the positive direction, - in the negative", unit="-",
                                                     lo=-0.5, hi=0.5)
    bus_voltage: float = spec(200.0, doc="DC bus voltage of the inverters", unit="V", lo=0.0, lo_open=True)
    pwm_frequency: float = spec(10000.0, doc="PWM carrier and current-loop sampling frequency", unit="Hz",
                                lo=0.0, lo_open=True, hi=1.0e6)
    current_loop_bandwidth: float = spec(1000.0, doc="bandwidth of the PI current loops", unit="Hz",
                                         lo=0.0, lo_open=True)
    dead_time: float = spec(2.0e-6, doc="inverter dead time per switching edge", unit="s", lo=0.0)
    motor_steps: int = spec(1, doc="full level: motor integration steps per PWM period", lo=1, hi=1000)
    counts_per_rev: int = spec(655360, doc="native encoder counts per revolution (the driver's "
                               "velocity estimate)", lo=1, hi=2**40)
    divider: int = spec(10, doc="divider from the native counts to the host's position", lo=1)

    def torque_limits(self) -> tuple[float, ...]:
        """The driver's torque limit per joint (N m): the rated peak, or less where K_t times the
        current limit is lower."""
        return tuple(min(t, k * i) for t, k, i in zip(self.peak_torque, self.torque_constant,
                                                      self.current_limit))


@dataclass(frozen=True)
class SerialAsBuiltConfig:
    """What a serial arm on direct drives has at the `full` level that the nominal model lacks
    (`plant.as_built`; the five-bar's `model_error`, `drive_dynamics` and `friction_structure`
    for n joints, one value per joint where a list): the planner and the preshaper use the URDF
    and the nominal drives."""

    enabled: bool = spec(True, doc="the arm and its drives as built differ from the nominal")
    link_mass: tuple[float, ...] | None = spec(None, doc="relative error of the mass of the body each "
                                               "joint moves (default: none)", unit="-", lo=-0.5, hi=0.5)
    link_com: tuple[float, ...] | None = spec(None, doc="relative error of that body's centre of mass "
                                              "(its lever from the joint)", unit="-", lo=-0.5, hi=0.5)
    link_inertia: tuple[float, ...] | None = spec(None, doc="relative error of that body's rotational "
                                                  "inertia about its centre of mass", unit="-", lo=-0.5,
                                                  hi=0.5)
    torque_constant: tuple[float, ...] | None = spec(None, doc="relative error of each motor's torque "
                                                     "constant (the driver commands with the nominal)",
                                                     unit="-", lo=-0.5, hi=0.5)
    computation_delay: int = spec(1, doc="driver loop periods from the encoder sample to the current "
                                  "command taking effect", lo=0, hi=100)
    ripple: tuple[float, ...] | None = spec(None, doc="amplitude of each joint's position-dependent "
                                            "friction a sin(n theta) against the motion", unit="N m",
                                            lo=0.0)
    ripple_cycles: tuple[int, ...] | None = spec(None, doc="ripple periods n per revolution of each "
                                                 "joint", lo=0, hi=10000)


@dataclass(frozen=True)
class SerialPlantConfig:
    """The simulated plant of a serial arm (`plant.serial_plant`): the rigid body (Pinocchio) and
    a drive per joint, commanded in torque: a geared servo, or a direct-drive motor with its driver
    (`direct_drive`). Per-joint lists hold one value per joint."""

    gear_ratio: tuple[float, ...] = spec(doc="gear ratio N per joint (motor turns per joint turn)",
                                         unit="-", lo=0.0, lo_open=True, hi=MAX_GEAR_RATIO)
    rotor_inertia: tuple[float, ...] = spec(doc="motor rotor inertia J_r per joint, on the motor side "
                                            "(the joint sees N^2 J_r more)", unit="kg m^2", lo=0.0,
                                            hi=MAX_INERTIA)
    viscous: tuple[float, ...] = spec(doc="viscous friction per joint, at the joint",
                                      unit="N m s/rad", lo=0.0)
    coulomb: tuple[float, ...] = spec(doc="Coulomb friction per joint, at the joint", unit="N m", lo=0.0)
    coulomb_velocity: float = spec(0.005, doc="speed over which the Coulomb friction rises to its "
                                   "level (F_c tanh(q_dot / this)): the friction is smooth through "
                                   "zero speed, and a joint held by it creeps below this speed",
                                   unit="rad/s", lo=0.0, lo_open=True)
    torque_limit: tuple[float, ...] | None = spec(None, doc="drive torque limit per joint, at the "
                                                  "joint (default: the limits' torque_max)", unit="N m",
                                                  lo=0.0, lo_open=True)
    encoder_counts: int = spec(131072, doc="encoder counts per motor turn (the joint reads N times "
                               "as many per joint turn; a direct drive's: direct_drive.counts_per_rev)",
                               lo=1, hi=2**40)
    internal_step: float = spec(0.0005, doc="integration step of the rigid body (RK4); the "
                                "controller period must be a whole number of them", unit="s", lo=0.0,
                                lo_open=True, hi=MAX_STEP)
    level: str = spec("friction", doc="model fidelity: ideal (no friction), friction, or full (the "
                      "direct drive's motor electrics, current loop and PWM inverter; drive: direct)")
    drive: str = spec("geared", doc="the drive on each joint: geared (a torque servo behind a gear) or "
                      "direct (a direct-drive motor and its driver, direct_drive)", choices=SERIAL_DRIVES)
    direct_drive: SerialDirectDriveConfig | None = spec(None, doc="the direct-drive motors and drivers "
                                                        "(drive: direct)")
    as_built: SerialAsBuiltConfig | None = spec(None, doc="the arm and drives as built, at the full "
                                                "level of direct drives (default: as nominal)")

    def validate(self, where):
        refused = level_refusal(_field(where, "level"), self.level, self.drive)
        if refused:
            raise ConfigError(refused)
        if self.drive == "direct":
            if self.direct_drive is None:
                raise ConfigError(f"{_field(where, 'direct_drive')}: drive: direct needs the motors and "
                                  "drivers (torque_constant, resistance, inductance, ... per joint)")
            if any(r != 1.0 for r in self.gear_ratio):
                raise ConfigError(f"{_field(where, 'gear_ratio')}: a direct drive has no gear: expected "
                                  f"1 on every joint, got {list(self.gear_ratio)}")
            if self.torque_limit is not None:
                raise ConfigError(f"{_field(where, 'torque_limit')}: a direct drive's limit is its motor's "
                                  "(direct_drive.peak_torque and current_limit): leave this out")
        elif self.as_built is not None:
            raise ConfigError(f"{_field(where, 'as_built')}: the arm as built is a direct drive's full "
                              "level (drive: direct)")
        built = self.as_built
        if built is not None and (built.ripple is None) != (built.ripple_cycles is None):
            raise ConfigError(f"{_field(where, 'as_built.ripple_cycles')}: give ripple and ripple_cycles "
                              "together")


@dataclass(frozen=True)
class SerialControllerConfig:
    """The discrete PD position loop (`control.controller`) on each joint, in torque mode."""

    torque_kp: tuple[float, ...] = spec(doc="position gain per joint", unit="N m/rad", lo=0.0,
                                        lo_open=True)
    torque_kv: tuple[float, ...] = spec(doc="derivative gain per joint", unit="N m s/rad", lo=0.0)
    mode: str = spec("torque", doc="output: the torque command to the drive (the geared servo has "
                     "no velocity loop)")
    period: float = spec(1e-3, doc="sample period of the position loop", unit="s", lo=0.0,
                         lo_open=True, hi=MAX_STEP)
    torque_limit: tuple[float, ...] | None = spec(None, doc="command limit per joint (default: the "
                                                  "plant's torque_limit)", unit="N m", lo=0.0,
                                                  lo_open=True)
    derivative_filter: float = spec(0.0005, doc="time constant of the first-order filter on the "
                                    "sampled derivative (0: plain backward difference)", unit="s",
                                    lo=0.0)

    def validate(self, where):
        if self.mode != "torque":
            why = (" (the five-bar's velocity-servo drive; a serial arm's geared servo takes a torque "
                   "command and has no velocity loop)" if self.mode == "velocity" else "")
            raise ConfigError(f"{_field(where, 'mode')}: expected torque for a serial arm, got "
                              f"{self.mode!r}{why}")


@dataclass(frozen=True)
class RobotConfig:
    arm: SerialArmConfig = spec(doc="serial arm from its URDF")
    path: JointPathConfig | None = spec(None, doc="joint-space path (default: 5 waypoints at fixed "
                                        "fractions of each joint's range, serial_model.DEFAULT_PATH)")
    limits: SerialLimitsConfig = spec(SerialLimitsConfig(), doc="torque, speed and acceleration limits")
    planner: PlannerConfig = spec(PlannerConfig(), doc="time-optimal planner")
    friction: SerialFrictionConfig | None = spec(None, doc="joint friction lines (eq. 19-20) the "
                                                 "planner and the preshaper use (default: none for "
                                                 "planning; the plant's viscous and Coulomb friction "
                                                 "for the preshaper)")
    plant: SerialPlantConfig | None = spec(None, doc="simulated plant (default: none; simulating "
                                           "needs one)")
    controller: SerialControllerConfig | None = spec(None, doc="PD position loop (default: none; "
                                                     "simulating needs one)")
    preshaper: PreshaperConfig = spec(PreshaperConfig(), doc="trajectory preshaping stages")
    runner: RunnerConfig = spec(RunnerConfig(), doc="offline closed-loop run")


def is_robot_data(data) -> bool:
    """True for the plain data of a serial-arm config (its `arm` section has `urdf`)."""
    return isinstance(data, dict) and isinstance(data.get("arm"), dict) and "urdf" in data["arm"]


def robot_config_from_dict(data, base_dir: str | Path | None = None) -> RobotConfig:
    """Validate plain data into a `RobotConfig`; a relative `arm.urdf` file is taken from
    `base_dir` (the YAML file's directory; default: the working directory)."""
    cfg = build(RobotConfig, data)
    urdf = cfg.arm.urdf
    if is_file_name(urdf) and base_dir is not None and not Path(urdf).is_absolute():
        cfg = replace(cfg, arm=replace(cfg.arm, urdf=str(Path(base_dir) / urdf)))
    return cfg


def load_robot_config(path: str | Path) -> RobotConfig:
    """Load and validate a serial-arm YAML config."""
    path = Path(path)
    return robot_config_from_dict(read_config_file(path), path.resolve().parent)


def robot_config_path(name: str) -> Path | None:
    """The packaged config of robot `name` (`config/<name>.yaml`), None when there is none."""
    if not name or "/" in name or "\\" in name or name.startswith("."):
        raise ConfigError(f"--robot: expected a robot name, got {name!r}")
    return packaged_config_path(f"{name}.yaml")
