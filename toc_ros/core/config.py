"""Configuration: frozen dataclasses loaded from YAML and validated in one place.

Each section is a frozen dataclass whose fields carry their checks in the field metadata
(`spec(...)`): unit, description, bounds, choices, vector length. `build(cls, data, where)`
turns a YAML mapping into the dataclass and raises `ConfigError` naming the dotted field,
the value received and what was expected. Unknown keys are refused (they are usually typos).

The same metadata is what the ROS nodes use to declare their parameters with descriptions
and ranges, so a field is described once.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import types
import typing
from dataclasses import MISSING, dataclass, field
from pathlib import Path

import yaml

from .errors import ConfigError

# plant levels of detail (docs/plant.md) and drive modes of the driver (paper Fig 4)
PLANT_LEVELS = ("ideal", "friction", "full")
DRIVE_MODES = ("velocity", "torque")
# the arm as built: the full level's effects, each a `plant` block with an `enabled` switch
PLANT_EFFECTS = ("model_error", "drive_dynamics", "base", "friction_structure")


def check_choice(where: str, value, choices):
    """`value` if it is one of `choices`, else ConfigError naming `where`."""
    if value not in choices:
        raise ConfigError(f"{where}: expected one of {', '.join(choices)}, got {value!r}")
    return value


# --------------------------------------------------------------------------------------
# memory budget: the most samples one array of a command may hold
#
# The pipeline keeps every array of a run at once (the plan, the preshaped reference, the
# closed loop's time series, the metrics' intermediates). MEMORY_BUDGET_BYTES is what one
# command may use for them: 2 GiB, a fraction of a workstation's memory, so that a wrong
# period or duration is refused at once instead of swapping the machine or ending in a
# MemoryError minutes later. SAMPLE_BYTES is what one sample of a run costs across the
# pipeline: `toc-ros simulate` (ideal plant, summary included) peaks at 428 MB with 200 s of
# settling against 114 MB with 1 s, 1.6 kB per added sample (tracemalloc); 2 KiB rounds that
# up. MAX_SAMPLES (1,048,576: 17.5 minutes at 1 kHz) bounds every array that a config value
# or an option sizes, and the points of a trajectory message (`trajectory.max_points`).
MEMORY_BUDGET_BYTES = 2 << 30
SAMPLE_BYTES = 2048
MAX_SAMPLES = MEMORY_BUDGET_BYTES // SAMPLE_BYTES


def check_samples(where: str, n) -> int:
    """`n`, the number of samples an array is about to hold, as an int; ConfigError naming
    `where` (the field or fields that give the size) when it exceeds `MAX_SAMPLES`."""
    n = float(n)
    if not n <= MAX_SAMPLES:  # also NaN
        raise ConfigError(f"{where}: {n:.3g} samples, over the budget of {MAX_SAMPLES:,} per array "
                          f"({MEMORY_BUDGET_BYTES >> 30} GiB at {SAMPLE_BYTES} B per sample)")
    return int(n)


# --------------------------------------------------------------------------------------
# field specification and the generic builder


def spec(default=MISSING, *, doc: str, unit: str = "", lo=None, hi=None, lo_open: bool = False,
         choices=None, length: int | None = None, source: str = "ours"):
    """A dataclass field with validation metadata.

    lo/hi bound a number (or every element of a vector); `lo_open` makes the lower bound
    strict; `length` fixes a vector's length; `source` says where the default comes from
    ("paper" or "ours").
    """
    meta = dict(doc=doc, unit=unit, lo=lo, hi=hi, lo_open=lo_open, choices=choices,
                length=length, source=source)
    if isinstance(default, (list, dict)):
        raise TypeError("use a tuple for vector defaults")
    return field(default=default, metadata=meta)


def _fail(where: str, value, expected: str):
    raise ConfigError(f"{where}: expected {expected}, got {value!r}")


def _check_number(where: str, value, meta, kind=float):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        _fail(where, value, "a number" if kind is float else "an integer")
    if kind is int and not isinstance(value, int):
        _fail(where, value, "an integer")
    if not math.isfinite(value):
        _fail(where, value, "a finite number")
    lo, hi = meta.get("lo"), meta.get("hi")
    if lo is not None:
        if meta.get("lo_open") and not value > lo:
            _fail(where, value, f"a number > {lo}")
        if not meta.get("lo_open") and not value >= lo:
            _fail(where, value, f"a number >= {lo}")
    if hi is not None and not value <= hi:
        _fail(where, value, f"a number <= {hi}")
    return kind(value)


def _convert(where: str, value, tp, meta):
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):  # only "X | None" is used
        if value is None:
            return None
        (inner,) = [a for a in typing.get_args(tp) if a is not type(None)]
        return _convert(where, value, inner, meta)
    if dataclasses.is_dataclass(tp):
        return build(tp, value, where)
    if tp is float:
        return _check_number(where, value, meta, float)
    if tp is int:
        return _check_number(where, value, meta, int)
    if tp is bool:
        if not isinstance(value, bool):
            _fail(where, value, "true or false")
        return value
    if tp is str:
        if not isinstance(value, str):
            _fail(where, value, "a string")
        choices = meta.get("choices")
        if choices and value not in choices:
            _fail(where, value, "one of " + ", ".join(repr(c) for c in choices))
        return value
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, (list, tuple)):
            _fail(where, value, "a list")
        length = meta.get("length")
        if length is not None and len(value) != length:
            _fail(where, value, f"a list of {length} items")
        item_tp = args[0]
        item_meta = meta if not dataclasses.is_dataclass(item_tp) else {}
        return tuple(_convert(f"{where}[{i}]", v, item_tp, item_meta) for i, v in enumerate(value))
    raise TypeError(f"unsupported config type {tp!r} at {where}")


def build(cls, data, where: str = ""):
    """Build the frozen dataclass `cls` from a mapping, validating every field."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        _fail(where or cls.__name__, data, "a mapping")
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    for key in data:
        if key not in names:
            raise ConfigError(f"{_join(where, key)}: unknown field (known: {', '.join(sorted(names))})")
    values = {}
    for f in dataclasses.fields(cls):
        name = _join(where, f.name)
        if f.name in data:
            values[f.name] = _convert(name, data[f.name], hints[f.name], f.metadata)
        elif f.default is not MISSING:
            values[f.name] = f.default
        elif f.default_factory is not MISSING:
            values[f.name] = f.default_factory()
        else:
            raise ConfigError(f"{name}: missing field ({f.metadata.get('doc', '')})")
    obj = cls(**values)
    check = getattr(obj, "validate", None)
    if check is not None:
        check(where)
    return obj


def _join(where: str, key) -> str:
    return f"{where}.{key}" if where else str(key)


def to_dict(obj):
    """Plain-data (YAML/JSON-ready) form of a config dataclass."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, tuple):
        return [to_dict(v) for v in obj]
    return obj


def check_field(cls, name: str, value, where: str):
    """`value` checked and converted as field `name` of section `cls` is in a config file
    (type, finiteness, bounds, choices), with errors naming `where` (e.g. the command-line
    option that overrides the field)."""
    (f,) = [f for f in dataclasses.fields(cls) if f.name == name]
    return _convert(where, value, typing.get_type_hints(cls)[name], f.metadata)


# --------------------------------------------------------------------------------------
# sections

# Upper bounds of the arm's physical fields: ten times beyond any arm this package models
# (industrial arms reach about 3.5 m, with links and payloads well under a tonne), so that
# they refuse only a slip of units (mm for m, g for kg) or a typo, and keep every product of
# the dynamics (m l^2 w^2, M^-1) far from floating-point overflow. MAX_INERTIA covers a
# rod of MAX_MASS and MAX_LENGTH about its centre (m l^2 / 12).
MAX_LENGTH = 10.0        # m
MAX_MASS = 1000.0        # kg
MAX_INERTIA = 1.0e4      # kg m^2
MAX_GRAVITY = 100.0      # m/s^2, ten times the Earth's


@dataclass(frozen=True)
class LinkConfig:
    """One rigid link of the five-bar, measured from its proximal joint."""

    length: float = spec(doc="joint-to-joint length", unit="m", lo=0.0, lo_open=True, hi=MAX_LENGTH)
    mass: float = spec(doc="mass", unit="kg", lo=0.0, lo_open=True, hi=MAX_MASS)
    com: float = spec(doc="distance of the centre of mass from the proximal joint, along the link",
                      unit="m")
    inertia: float = spec(doc="moment of inertia about the centre of mass", unit="kg m^2", lo=0.0,
                          hi=MAX_INERTIA)


@dataclass(frozen=True)
class ArmConfig:
    """Planar five-bar: motor 1 at (-d/2, 0), motor 2 at (+d/2, 0); links in order
    proximal 1, proximal 2, distal 1 (elbow 1 to tip), distal 2 (elbow 2 to tip)."""

    base_separation: float = spec(doc="distance between the two motor axes (0: coaxial)", unit="m",
                                  lo=0.0, hi=MAX_LENGTH)
    links: tuple[LinkConfig, ...] = spec(doc="proximal 1, proximal 2, distal 1, distal 2", length=4)
    rotor_inertia: tuple[float, ...] = spec(doc="rotor inertia of motors 1 and 2", unit="kg m^2",
                                            lo=0.0, hi=MAX_INERTIA, length=2)
    payload_mass: float = spec(0.0, doc="point mass at the tip", unit="kg", lo=0.0, hi=MAX_MASS)
    gravity: tuple[float, ...] = spec((0.0, 0.0), doc="gravity in the arm plane (0: horizontal arm)",
                                      unit="m/s^2", lo=-MAX_GRAVITY, hi=MAX_GRAVITY, length=2)
    assembly_mode: str = spec("elbow_out", doc="closed-chain assembly mode (side of the tip relative"
                              " to the line elbow 1 -> elbow 2)", choices=("elbow_out", "elbow_in"))
    working_mode: tuple[int, ...] = spec((1, -1), doc="IK branch of each chain: +1 elbow "
                                         "counter-clockwise of base->tip, -1 clockwise", length=2)
    joint_names: tuple[str, ...] = spec(("joint1", "joint2"), doc="names of the two motor joints",
                                        length=2)
    joint_min: tuple[float, ...] = spec((-0.65, -2.5), doc="lowest motor angle a trajectory may ask "
                                        "for, per joint", unit="rad", length=2)
    joint_max: tuple[float, ...] = spec((5.55, 3.7), doc="highest motor angle a trajectory may ask "
                                        "for, per joint", unit="rad", length=2)

    def validate(self, where):
        for i, (lo, hi) in enumerate(zip(self.joint_min, self.joint_max)):
            if not lo < hi:
                raise ConfigError(f"{_join(where, 'joint_max')}[{i}]: expected > joint_min[{i}]={lo}, "
                                  f"got {hi!r}")
        for i, link in enumerate(self.links):
            if not 0.0 <= link.com <= link.length:
                raise ConfigError(f"{_join(where, 'links')}[{i}].com: expected a number in "
                                  f"[0, length={link.length}], got {link.com!r}")
        for i, m in enumerate(self.working_mode):
            if m not in (1, -1):
                raise ConfigError(f"{_join(where, 'working_mode')}[{i}]: expected +1 or -1, got {m!r}")
        if len(set(self.joint_names)) != 2:
            raise ConfigError(f"{_join(where, 'joint_names')}: expected two distinct names, "
                              f"got {list(self.joint_names)!r}")


@dataclass(frozen=True)
class PathConfig:
    """Tip path: waypoints joined by a C2 cubic spline, parametrised by arc length."""

    waypoints: tuple[tuple[float, ...], ...] = spec(doc="tip waypoints [[x, y], ...]", unit="m")
    min_singularity_margin: float = spec(0.15, doc="smallest allowed angle from a singular "
                                         "configuration along the path", unit="rad", lo=0.0)
    check_samples: int = spec(2001, doc="samples used to check the path against the workspace",
                              lo=10, hi=MAX_SAMPLES)

    def validate(self, where):
        if len(self.waypoints) < 2:
            raise ConfigError(f"{_join(where, 'waypoints')}: expected at least 2 points, "
                              f"got {len(self.waypoints)}")
        for i, p in enumerate(self.waypoints):
            if len(p) != 2:
                raise ConfigError(f"{_join(where, 'waypoints')}[{i}]: expected [x, y], got {list(p)!r}")


@dataclass(frozen=True)
class LimitsConfig:
    """Box torque limits T_min <= T <= T_max per motor."""

    torque_max: tuple[float, ...] = spec((10.0, 10.0), doc="upper torque limit per motor",
                                         unit="N m", length=2, source="paper")
    torque_min: tuple[float, ...] = spec((-10.0, -10.0), doc="lower torque limit per motor",
                                         unit="N m", length=2, source="paper")

    def validate(self, where):
        if not all(lo < hi for lo, hi in zip(self.torque_min, self.torque_max)):
            raise ConfigError(f"{where or 'limits'}: torque_max {list(self.torque_max)} must exceed "
                              f"torque_min {list(self.torque_min)} per joint")


@dataclass(frozen=True)
class DirectionFriction:
    """One line T_f = offset + slope * velocity, valid for one sign of the velocity."""

    offset: float = spec(doc="torque at zero speed (sign included)", unit="N m", source="paper")
    slope: float = spec(doc="torque per unit speed", unit="N m s/rad", lo=0.0, source="paper")


@dataclass(frozen=True)
class MotorFriction:
    positive: DirectionFriction = spec(doc="line for positive joint velocity")
    negative: DirectionFriction = spec(doc="line for negative joint velocity")


@dataclass(frozen=True)
class FrictionConfig:
    """The paper's empirical friction lines (eq. 19-20), one pair per motor."""

    motors: tuple[MotorFriction, ...] = spec(doc="friction lines of motors 1 and 2", length=2)


@dataclass(frozen=True)
class ControllerConfig:
    """Discrete PD position loop on the host (paper Fig 4), one gain per joint."""

    mode: str = spec("velocity", doc="output: velocity command E_dc to the driver's velocity servo, "
                     "or torque command", choices=DRIVE_MODES, source="paper")
    period: float = spec(1e-3, doc="sample period of the position loop", unit="s", lo=0.0,
                         lo_open=True, source="paper")
    kp: tuple[float, ...] = spec((201.0, 202.9), doc="velocity mode: position gain K_p (rad/s of "
                                 "command per rad of error)", unit="1/s", lo=0.0, lo_open=True, length=2)
    kv: tuple[float, ...] = spec((1.97, 2.00), doc="velocity mode: derivative gain K_v (rad/s of command "
                                 "per rad/s of error rate)", unit="-", lo=0.0, length=2)
    command_limit: tuple[float, ...] = spec((15.08, 15.08), doc="velocity command limit (driver "
                                            "rating 2.4 rev/s)", unit="rad/s", lo=0.0, lo_open=True,
                                            length=2, source="paper")
    torque_kp: tuple[float, ...] = spec((12063.0, 12175.0), doc="torque mode: position gain",
                                        unit="N m/rad", lo=0.0, lo_open=True, length=2)
    torque_kv: tuple[float, ...] = spec((148.5, 149.8), doc="torque mode: derivative gain",
                                        unit="N m s/rad", lo=0.0, length=2)
    torque_limit: tuple[float, ...] = spec((30.0, 30.0), doc="torque mode: command limit (motor "
                                           "rating)", unit="N m", lo=0.0, lo_open=True, length=2,
                                           source="paper")
    derivative_filter: float = spec(0.0005, doc="time constant of the first-order filter on the sampled "
                                    "derivative (0: plain backward difference)", unit="s", lo=0.0)


@dataclass(frozen=True)
class PreshaperConfig:
    """Trajectory preshaping stages (paper §3, eq. 13-16, 21-22), each switchable."""

    friction_compensation: bool = spec(True, doc="stage 1: T_d = u_d + T_f(dtheta_d) (eq. 21)")
    feedforward: bool = spec(True, doc="stage 2: v = K_fv w_d + T_d / (K_va K_t) (eq. 15), velocity mode")
    invert_controller: bool = spec(True, doc="stage 3: y = theta_d + z with PD(z) = v, the discrete "
                                   "difference equation inverted (eq. 13-14, 16)")
    velocity_estimate: str = spec("difference", doc="velocity w_d in eq. 15: the driver's estimate on "
                                  "the nominal (encoder difference over T, driver filter) or the "
                                  "nominal dtheta_d", choices=("difference", "nominal"))
    torque_hold: str = spec("interval", doc="torque held over each period: its mean over the interval "
                            "(switch instants recovered from the samples) or the sample value",
                            choices=("interval", "sample"))


@dataclass(frozen=True)
class LearningConfig:
    """Iterative learning of the preshaped reference over repetitions (docs/control.md)."""

    gain: float = spec(0.5, doc="learning gain: share of the last repetition's error the correction "
                       "takes up (1: all of it; smaller: slower, averages the trial-to-trial "
                       "variation)", unit="-", lo=0.0, lo_open=True, hi=1.5)
    q_cutoff: float = spec(40.0, doc="cut-off of the zero-phase Butterworth Q-filter on the "
                           "correction (learning stops above it)", unit="Hz", lo=0.0, lo_open=True)
    q_order: int = spec(2, doc="order of the Butterworth Q-filter (run forward and backward: twice "
                        "the order, zero phase)", lo=1, hi=8)
    start_ramp: float = spec(0.01, doc="the correction rises from 0 over this time from the start of "
                             "the motion (the arm's initial offset is not learned)", unit="s", lo=0.0, hi=1.0)
    repetitions: int = spec(5, doc="repetitions of the motion `toc-ros learn` and the node graph run "
                            "by default", lo=1, hi=10_000)


MAX_SETTLE_TIME = 300.0  # s: five minutes, 300,000 samples at 1 kHz, within MAX_SAMPLES


@dataclass(frozen=True)
class RunnerConfig:
    """Offline closed-loop run."""

    settle_time: float = spec(0.3, doc="time simulated after the end of the motion (at most five "
                              "minutes: the arm is at rest long before)", unit="s", lo=0.0,
                              hi=MAX_SETTLE_TIME)


@dataclass(frozen=True)
class MotorConfig:
    """Yokogawa DYNASERV direct-drive motors (paper eq. 17-18), one value per motor.

    In SI the back-EMF constant K_b (V s/rad) and the torque constant K_t (N m/A) are one
    quantity, so only K_t is given; the driver commutates so that T = K_t i at steady state.
    """

    torque_constant: tuple[float, ...] = spec((5.0, 5.0), doc="torque constant K_t (= back-EMF "
                                              "constant K_b in V s/rad)", unit="N m/A", lo=0.0,
                                              lo_open=True, length=2)
    resistance: tuple[float, ...] = spec((3.0, 3.0), doc="winding resistance R per phase",
                                         unit="ohm", lo=0.0, lo_open=True, length=2)
    inductance: tuple[float, ...] = spec((3.0e-3, 3.0e-3), doc="winding inductance L per phase "
                                         "(L/R is the electrical time constant)", unit="H", lo=0.0,
                                         lo_open=True, length=2)
    rotor_teeth: tuple[int, ...] = spec((100, 100), doc="number of rotor teeth N (electrical angle "
                                        "N theta)", lo=1, length=2)
    flux_harmonic: tuple[float, ...] = spec((0.03, 0.04), doc="fifth-harmonic share of the flux "
                                            "distribution (torque ripple at 6 N theta)", lo=-0.5,
                                            hi=0.5, length=2)
    peak_torque: tuple[float, ...] = spec((30.0, 30.0), doc="rated peak torque", unit="N m", lo=0.0,
                                          lo_open=True, length=2, source="paper")
    peak_speed: tuple[float, ...] = spec((15.0796, 15.0796), doc="rated peak speed (2.4 rev/s)",
                                         unit="rad/s", lo=0.0, lo_open=True, length=2, source="paper")


# Motor inverters switch at up to some tens of kHz; 1 MHz keeps the plant's PWM steps per
# 1 ms control period at 1000 (the switch-by-switch model runs one Python step per PWM period)
MAX_PWM_FREQUENCY = 1.0e6  # Hz


@dataclass(frozen=True)
class DriverConfig:
    """Dynaserv driver: velocity servo loop, current loop, PWM three-phase inverter."""

    velocity_loop_gain: tuple[float, ...] = spec((12.0, 12.0), doc="velocity loop gain K_va: "
                                                 "i = K_va (E_dc - K_fv dtheta_est)", unit="A s/rad",
                                                 lo=0.0, lo_open=True, length=2)
    velocity_feedback_gain: tuple[float, ...] = spec((0.5, 0.5), doc="velocity feedback gain K_fv",
                                                     unit="-", lo=0.0, length=2)
    velocity_filter: float = spec(0.0, doc="time constant of the first-order filter on the count-"
                                  "difference velocity estimate (0: none)", unit="s", lo=0.0)
    loop_period: float = spec(1e-3, doc="sample period of the driver's velocity loop", unit="s",
                              lo=0.0, lo_open=True, source="paper")
    current_limit: tuple[float, ...] = spec((6.0, 6.0), doc="current command limit (peak torque / "
                                            "K_t)", unit="A", lo=0.0, lo_open=True, length=2)
    bus_voltage: float = spec(200.0, doc="DC bus voltage of the inverter", unit="V", lo=0.0,
                              lo_open=True)
    pwm_frequency: float = spec(10000.0, doc="PWM carrier and current-loop sampling frequency (at "
                                "most 1 MHz, beyond any motor inverter's)", unit="Hz", lo=0.0,
                                lo_open=True, hi=MAX_PWM_FREQUENCY)
    pwm: str = spec("averaged", doc="inverter model: voltages averaged over each PWM period, or "
                    "simulated switch by switch", choices=("averaged", "switching"))
    current_loop_bandwidth: float = spec(1000.0, doc="bandwidth of the PI current loop (zero on the "
                                         "winding pole)", unit="Hz", lo=0.0, lo_open=True)
    dead_time: float = spec(2.0e-6, doc="inverter dead time per switching edge (voltage modulation "
                            "error)", unit="s", lo=0.0)
    current_gain_asymmetry: tuple[float, ...] = spec((0.02, -0.015), doc="current amplifier gain "
                                                     "is 1 + a for positive and 1 - a for negative "
                                                     "current commands (direction asymmetry)",
                                                     unit="-", lo=-0.5, hi=0.5, length=2)


@dataclass(frozen=True)
class EncoderConfig:
    """Rotary encoders: native counts, divided down for the host (paper §4)."""

    counts_per_rev: int = spec(655360, doc="native encoder counts per revolution (the driver's "
                               "velocity estimate uses these)", lo=1, source="paper")
    divider: int = spec(10, doc="divider to the host's 16-bit position", lo=1, source="paper")


@dataclass(frozen=True)
class StictionDirection:
    """True friction of one joint in one direction (magnitudes; the sign follows the motion)."""

    breakaway: float = spec(doc="static friction: torque needed to start moving", unit="N m", lo=0.0)
    coulomb: float = spec(doc="kinetic (Coulomb) friction", unit="N m", lo=0.0)
    viscous: float = spec(doc="viscous coefficient", unit="N m s/rad", lo=0.0)

    def validate(self, where):
        if self.breakaway < self.coulomb:
            raise ConfigError(f"{_join(where, 'breakaway')}: expected >= coulomb={self.coulomb}, "
                              f"got {self.breakaway!r}")


@dataclass(frozen=True)
class JointFrictionConfig:
    """The plant's true joint friction: stiction, Stribeck fall-off, Coulomb, viscous."""

    positive: StictionDirection = spec(doc="for positive joint velocity")
    negative: StictionDirection = spec(doc="for negative joint velocity")
    stribeck_velocity: float = spec(0.05, doc="speed over which friction falls from break-away to "
                                    "Coulomb", unit="rad/s", lo=0.0, lo_open=True)


_TRUE_FRICTION = (  # (breakaway, coulomb, viscous); calibrated, see config/dda.yaml
    JointFrictionConfig(StictionDirection(2.029, 1.652, 2.167), StictionDirection(1.687, 1.287, 1.75)),
    JointFrictionConfig(StictionDirection(1.574, 1.224, 3.094), StictionDirection(2.605, 2.179, 2.536)),
)


# Relative errors of an identified arm model that the config accepts: identification of a
# direct-drive arm gets masses and inertias within a few per cent; beyond 30 % it is no longer
# the same arm (the refusal catches a percentage written for a fraction).
MAX_MODEL_ERROR = 0.3


@dataclass(frozen=True)
class ModelErrorConfig:
    """The arm, motors and drivers as built against the identified model and the driver
    settings the planner and the preshaper use: each true value is the nominal one times
    (1 + error)."""

    enabled: bool = spec(True, doc="the plant's arm differs from the nominal model")
    link_mass: tuple[float, ...] = spec((0.03, -0.02, 0.04, -0.03), doc="relative error of each "
                                        "link's mass (links as in arm.links)", unit="-",
                                        lo=-MAX_MODEL_ERROR, hi=MAX_MODEL_ERROR, length=4)
    link_com: tuple[float, ...] = spec((0.02, -0.03, 0.03, 0.02), doc="relative error of each "
                                       "link's centre-of-mass distance", unit="-",
                                       lo=-MAX_MODEL_ERROR, hi=MAX_MODEL_ERROR, length=4)
    link_inertia: tuple[float, ...] = spec((0.05, -0.04, 0.06, -0.05), doc="relative error of "
                                           "each link's inertia about its centre of mass", unit="-",
                                           lo=-MAX_MODEL_ERROR, hi=MAX_MODEL_ERROR, length=4)
    rotor_inertia: tuple[float, ...] = spec((0.02, -0.02), doc="relative error of each rotor's "
                                            "inertia", unit="-", lo=-MAX_MODEL_ERROR,
                                            hi=MAX_MODEL_ERROR, length=2)
    payload_mass: float = spec(0.05, doc="relative error of the payload mass", unit="-",
                               lo=-MAX_MODEL_ERROR, hi=MAX_MODEL_ERROR)
    torque_constant: tuple[float, ...] = spec((0.0, 0.0), doc="relative error of each motor's "
                                              "torque constant K_t", unit="-", lo=-MAX_MODEL_ERROR,
                                              hi=MAX_MODEL_ERROR, length=2)
    velocity_loop_gain: tuple[float, ...] = spec((0.0, 0.0), doc="relative error of each driver's "
                                                 "velocity loop gain K_va", unit="-",
                                                 lo=-MAX_MODEL_ERROR, hi=MAX_MODEL_ERROR, length=2)
    velocity_feedback_gain: tuple[float, ...] = spec((0.08, -0.08), doc="relative error of each "
                                                     "driver's velocity feedback gain K_fv", unit="-",
                                                     lo=-MAX_MODEL_ERROR, hi=MAX_MODEL_ERROR, length=2)


@dataclass(frozen=True)
class DriveDynamicsConfig:
    """What the driver does that the preshaper's constant-gain driver (eq. 15) leaves out."""

    enabled: bool = spec(True, doc="the driver's computation delay acts")
    computation_delay: int = spec(1, doc="driver loop periods from the encoder sample to the "
                                  "current command it computes taking effect", lo=0, hi=10)


@dataclass(frozen=True)
class BaseFrameConfig:
    """The base frame's lowest structural mode: a torsional mode about the vertical, driven by
    the reaction torques of both motors; the encoders measure the rotors against it."""

    enabled: bool = spec(True, doc="the base frame flexes")
    inertia: float = spec(3.0, doc="modal inertia of the base's torsional mode", unit="kg m^2",
                          lo=0.0, lo_open=True, hi=MAX_INERTIA)
    frequency: float = spec(40.0, doc="natural frequency of the mode (below the 500 Hz Nyquist "
                            "frequency of the 1 kHz loop)", unit="Hz", lo=0.0, lo_open=True, hi=500.0)
    damping_ratio: float = spec(0.02, doc="damping ratio of the mode (welded steel frames: "
                                "0.01-0.05)", unit="-", lo=0.0, lo_open=True, hi=1.0)


@dataclass(frozen=True)
class FrictionStructureConfig:
    """The structure of the true friction that the straight lines of eq. 19-20 approximate."""

    enabled: bool = spec(True, doc="Stribeck dip, position ripple and trial drift act; off: the "
                         "true friction is Coulomb + viscous with break-away = Coulomb")
    ripple: tuple[float, ...] = spec((0.15, 0.12), doc="amplitude of the position-dependent "
                                     "friction (bearing and seal ripple) of each joint", unit="N m",
                                     lo=0.0, length=2)
    ripple_cycles: tuple[int, ...] = spec((8, 11), doc="ripple periods per revolution of each "
                                          "joint", lo=1, length=2)
    drift: float = spec(0.02, doc="trial-to-trial spread (one standard deviation) of each joint's "
                        "friction, as a fraction (temperature, lubrication); drawn from plant.seed",
                        unit="-", lo=0.0, hi=0.2)
    drift_correlation: float = spec(0.9, doc="correlation of the drift between consecutive "
                                    "repetitions of a motion (AR(1) over the trials: temperature "
                                    "changes over minutes, a repetition takes seconds; 0: "
                                    "independent draws)", unit="-", lo=0.0, hi=0.999)


@dataclass(frozen=True)
class PlantConfig:
    """Simulated plant: level of detail, integration, the true joint friction, and what the
    arm as built has that the nominal model lacks (full level)."""

    level: str = spec("full", doc="ideal: torque = command; friction: ideal + eq. 19-20 as the true "
                      "friction; full: motor electrics, PWM driver, ripple, stiction",
                      choices=PLANT_LEVELS)
    mode: str = spec("velocity", doc="driver mode: velocity servo or torque",
                     choices=DRIVE_MODES, source="paper")
    substeps: int = spec(1, doc="full level: integration steps per PWM period", lo=1)
    friction_substeps: int = spec(10, doc="friction level: integration steps per control period",
                                  lo=1)
    friction: tuple[JointFrictionConfig, ...] = spec(_TRUE_FRICTION, doc="true friction of joints 1 "
                                                     "and 2 (full level)", length=2)
    seed: int = spec(0, doc="seed of the trial-to-trial draws (friction drift); same seed, same run",
                     lo=0)
    model_error: ModelErrorConfig = spec(ModelErrorConfig(), doc="the arm as built against the "
                                         "nominal model (full level)")
    drive_dynamics: DriveDynamicsConfig = spec(DriveDynamicsConfig(), doc="driver dynamics the "
                                               "preshaper does not model (full level)")
    base: BaseFrameConfig = spec(BaseFrameConfig(), doc="structural mode of the base frame (full level)")
    friction_structure: FrictionStructureConfig = spec(FrictionStructureConfig(), doc="friction "
                                                       "beyond the lines of eq. 19-20 (full level)")


def with_effects(config: Config, enabled: dict) -> Config:
    """`config` with the named plant effects (PLANT_EFFECTS) switched on or off."""
    for name in enabled:
        check_choice("plant effect", name, PLANT_EFFECTS)
    plant = config.plant
    blocks = {name: dataclasses.replace(getattr(plant, name), enabled=bool(on))
              for name, on in enabled.items()}
    return dataclasses.replace(config, plant=dataclasses.replace(plant, **blocks))


@dataclass(frozen=True)
class PlannerConfig:
    """Time-optimal planning along the path."""

    method: str = spec("ni", doc="ni: phase-plane numerical integration, as in the paper; toppra: "
                       "reachability analysis (cross-check; no viscous friction)", choices=("ni", "toppra"))
    grid_points: int = spec(1000, doc="grid intervals along the path", lo=10, hi=1_000_000)
    sample_period: float = spec(1e-3, doc="clock of the planned trajectory", unit="s", lo=0.0,
                                lo_open=True, hi=0.1, source="paper")
    friction_aware: bool = spec(False, doc="plan with the eq. 19-20 friction inside the limits "
                                "(the paper plans the rigid body only)")


@dataclass(frozen=True)
class TrajectoryConfig:
    """What a node accepts as a trajectory message (planned_trajectory, reference_trajectory)."""

    max_points: int = spec(600_000, doc="most points a trajectory message may carry (600,000: "
                           "10 minutes at 1 kHz)", lo=2, hi=MAX_SAMPLES)


@dataclass(frozen=True)
class Config:
    arm: ArmConfig = spec(doc="five-bar arm model")
    path: PathConfig = spec(doc="tip path")
    limits: LimitsConfig = spec(LimitsConfig(), doc="torque limits")
    friction: FrictionConfig | None = spec(None, doc="joint friction model (eq. 19-20)")
    planner: PlannerConfig = spec(PlannerConfig(), doc="time-optimal planner")
    controller: ControllerConfig = spec(ControllerConfig(), doc="PD position loop")
    preshaper: PreshaperConfig = spec(PreshaperConfig(), doc="trajectory preshaping")
    learning: LearningConfig = spec(LearningConfig(), doc="iterative learning over repetitions")
    runner: RunnerConfig = spec(RunnerConfig(), doc="offline closed-loop run")
    motor: MotorConfig = spec(MotorConfig(), doc="direct-drive motors")
    driver: DriverConfig = spec(DriverConfig(), doc="Dynaserv drivers")
    encoder: EncoderConfig = spec(EncoderConfig(), doc="joint encoders")
    plant: PlantConfig = spec(PlantConfig(), doc="simulated plant")
    trajectory: TrajectoryConfig = spec(TrajectoryConfig(), doc="trajectory messages the nodes accept")

    def validate(self, where):
        """The array sizes that two or more fields decide together, against MAX_SAMPLES."""
        check_samples(f"{_join(where, 'runner.settle_time')} / {_join(where, 'controller.period')} "
                      f"({self.runner.settle_time:g} s / {self.controller.period:g} s)",
                      self.runner.settle_time / self.controller.period)
        d, p = self.driver, self.plant
        check_samples(f"{_join(where, 'driver.pwm_frequency')} x {_join(where, 'driver.loop_period')} x "
                      f"{_join(where, 'plant.substeps')} (the full plant's steps per control period: "
                      f"{d.pwm_frequency:g} Hz x {d.loop_period:g} s x {p.substeps})",
                      d.pwm_frequency * d.loop_period * p.substeps)
        check_samples(f"{_join(where, 'plant.friction_substeps')} (the friction plant's steps per "
                      "control period)", p.friction_substeps)


# --------------------------------------------------------------------------------------
# loading


def packaged_config_path(file_name: str) -> Path | None:
    """The packaged config `config/<file_name>`, installed or in the source tree (None: absent)."""
    here = Path(__file__).resolve().parent
    candidates = [
        here.parent.parent / "config" / file_name,  # source tree
        Path(sys.prefix) / "share" / "toc_ros" / "config" / file_name,  # installed (ament share)
    ]
    return next((c for c in candidates if c.is_file()), None)


def default_config_path() -> Path:
    """The packaged default config (`config/dda.yaml`), installed or in the source tree."""
    path = packaged_config_path("dda.yaml")
    if path is None:
        raise ConfigError("default config: config/dda.yaml not found in the source tree or the "
                          "ament share directory")
    return path


def load_config(path: str | Path | None = None) -> Config:
    """Load and validate a YAML config file (default: the packaged `config/dda.yaml`)."""
    path = Path(path) if path is not None else default_config_path()
    return config_from_dict(read_config_file(path))


def read_config_file(path: str | Path):
    """The plain data of a YAML config file; ConfigError naming the file when it cannot be read."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"config file {str(path)!r}: cannot read ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"config file {str(path)!r}: not UTF-8 text (byte 0x{exc.object[exc.start]:02x} "
                          f"at offset {exc.start})") from None
    try:
        return load_yaml(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"config file {str(path)!r}: {yaml_error(exc)}") from None


_LIBYAML_LOADER = getattr(yaml, "CSafeLoader", None)  # PyYAML built with libyaml


def load_yaml(text):
    """`yaml.safe_load(text)`, parsed by libyaml where PyYAML has it (config/dda.yaml: 3.6 ms
    against 37 ms, in every node's start-up): the same constructor and resolver, so the same
    data. On a parse error the pure-Python parser runs again, so that the error, and the
    message `yaml_error` makes of it, are safe_load's."""
    if _LIBYAML_LOADER is not None:
        try:
            return yaml.load(text, Loader=_LIBYAML_LOADER)  # noqa: S506 - a safe loader
        except yaml.YAMLError:
            pass
    return yaml.safe_load(text)


def yaml_error(exc: yaml.YAMLError) -> str:
    """A YAML parse error in one line: where (line and column, from 1) and what."""
    mark = getattr(exc, "problem_mark", None)
    what = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    if mark is None:
        return f"not valid YAML ({what})"
    return f"line {mark.line + 1}, column {mark.column + 1}: not valid YAML ({what})"


def config_from_dict(data) -> Config:
    """Validate a plain mapping (as read from YAML) into a `Config`."""
    return build(Config, data)
