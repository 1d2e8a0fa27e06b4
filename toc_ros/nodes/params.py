"""ROS parameters declared from the config metadata, validated by `core.config.build`.

A node names the config sections it uses (e.g. ``("limits", "controller")``) and, optionally,
a settings dataclass of its own written with the same `spec(...)` fields. Every scalar or
vector field becomes one parameter named by its dotted path (``controller.kp``,
``limits.torque_max``; settings fields keep their bare name) with the field's description,
unit, range or choices, and `read_only` where the node cannot change it while running.
Nested lists of records (the arm's links, the path's waypoints, friction tables) have no
ROS parameter type: they come from the YAML file named by the `config_file` parameter.

A node with `serial_configs=True` (every node of the graph but the recorder) also takes a
serial arm's config (`core.robot_config.RobotConfig`, a file whose `arm` has `urdf`): its
sections are declared from that class (a section it lacks, e.g. `motor`, is left out), whose
per-joint lists that default to the URDF's values (None) have no ROS parameter; they come
from the file. A change of `config_file` from one kind of config to
the other is refused (the node's parameters would change): the node starts again with it.

Each parameter is declared with the ROS type of its field (``PARAMETER_DOUBLE``,
``PARAMETER_DOUBLE_ARRAY``, ...), so `ros2 param describe` shows it and a value of another
type is refused. An integer where a float is expected is what people write (``10``,
``[400, 400]``), so it is converted to a float, at start (params file, ``--ros-args -p``)
and on `set_parameters`; any other type mismatch is refused with a reason naming the
parameter. `build` then checks the values, and its message is the refusal reason, both at
start (`NodeParameters` raises ConfigError) and on `set_parameters` (the result carries it).
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import sys
import types
import typing
from collections.abc import Callable
from pathlib import Path

import yaml
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.parameter import Parameter, parameter_dict_from_yaml_file

from ..core.config import (
    Config,
    build,
    config_from_dict,
    default_config_path,
    load_yaml,
    read_config_file,
    to_dict,
)
from ..core.errors import ConfigError, TocError
from ..core.robot_config import RobotConfig, is_robot_data, robot_config_from_dict

_SCALARS = {float: ParameterType.PARAMETER_DOUBLE, int: ParameterType.PARAMETER_INTEGER,
            bool: ParameterType.PARAMETER_BOOL, str: ParameterType.PARAMETER_STRING}
_ARRAYS = {float: ParameterType.PARAMETER_DOUBLE_ARRAY, int: ParameterType.PARAMETER_INTEGER_ARRAY,
           bool: ParameterType.PARAMETER_BOOL_ARRAY, str: ParameterType.PARAMETER_STRING_ARRAY}


@dataclasses.dataclass(frozen=True)
class Leaf:
    """One parameter: its dotted name, where it sits in the config mapping, its metadata."""

    name: str
    path: tuple[str, ...]
    ros_type: int
    scalar: type
    meta: dict


def _ros_type(tp):
    """(ROS type, scalar type) of a field type, or None when ROS cannot hold it."""
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        return None
    if tp in _SCALARS:
        return _SCALARS[tp], tp
    if typing.get_origin(tp) is tuple:
        item = typing.get_args(tp)[0]
        if item in _ARRAYS:
            return _ARRAYS[item], item
    return None


def leaves(cls, prefix: tuple[str, ...] = ()) -> list[Leaf]:
    """The parameter-shaped fields of dataclass `cls`, recursing into nested sections."""
    out = []
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        tp = hints[f.name]
        path = prefix + (f.name,)
        if dataclasses.is_dataclass(tp):
            out.extend(leaves(tp, path))
            continue
        kind = _ros_type(tp)
        if kind is not None:
            out.append(Leaf(".".join(path), path, kind[0], kind[1], dict(f.metadata)))
    return out


def describe(leaf: Leaf, read_only: bool) -> ParameterDescriptor:
    m = leaf.meta
    text = m.get("doc", "")
    if m.get("unit"):
        text += f" [{m['unit']}]"
    limits = []
    if m.get("lo") is not None:
        limits.append(f"{'>' if m.get('lo_open') else '>='} {m['lo']}")
    if m.get("hi") is not None:
        limits.append(f"<= {m['hi']}")
    if m.get("choices"):
        limits.append("one of " + ", ".join(map(str, m["choices"])))
    if m.get("length"):
        limits.append(f"{m['length']} values")
    if m.get("source") == "paper":
        text += "; default from the paper"
    d = ParameterDescriptor(name=leaf.name, type=leaf.ros_type, description=text,
                            additional_constraints="; ".join(limits), read_only=read_only)
    lo, hi = m.get("lo"), m.get("hi")
    if leaf.ros_type == ParameterType.PARAMETER_DOUBLE and (lo is not None or hi is not None):
        d.floating_point_range = [FloatingPointRange(from_value=-math.inf if lo is None else float(lo),
                                                     to_value=math.inf if hi is None else float(hi))]
    if leaf.ros_type == ParameterType.PARAMETER_INTEGER and lo is not None and hi is not None:
        d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
    return d


_EXPECTED = {float: "a number", int: "an integer", bool: "true or false", str: "a string"}
_EXPECTED_ITEMS = {float: "numbers", int: "integers", bool: "true/false values", str: "strings"}
_ARRAY_TYPES = set(_ARRAYS.values())


def _item(kind: type, value):
    """`value` as a `kind` (an int widened to a float where a float is expected), or None."""
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if kind in (int, float) and isinstance(value, bool):
        return None
    return value if isinstance(value, kind) else None


def typed(leaf: Leaf, value) -> Parameter:
    """The parameter `leaf` holding `value`, in the type `leaf` declares.

    Integers become floats where floats are expected (``10`` -> ``10.0``, ``[400, 400]`` ->
    ``[400.0, 400.0]``). Raises ConfigError naming the parameter for any other type.
    """
    value = _plain(value)
    if leaf.ros_type in _ARRAY_TYPES:
        if not isinstance(value, list):
            raise ConfigError(f"{leaf.name}: expected a list, got {value!r}")
        items = [_item(leaf.scalar, v) for v in value]
        if any(v is None for v in items):
            raise ConfigError(f"{leaf.name}: expected a list of {_EXPECTED_ITEMS[leaf.scalar]}, "
                              f"got {value!r}")
    else:
        items = _item(leaf.scalar, value)
        if items is None:
            raise ConfigError(f"{leaf.name}: expected {_EXPECTED[leaf.scalar]}, got {value!r}")
    return Parameter(leaf.name, Parameter.Type(leaf.ros_type), items)


def get_path(data: dict, path):
    for key in path:
        data = data[key]
    return data


def _set(data: dict, path, value) -> None:
    for key in path[:-1]:
        data = data.setdefault(key, {})
    data[path[-1]] = value


def _plain(value):
    """A parameter value as YAML would give it: Python scalars, arrays as lists."""
    if hasattr(value, "item") and not hasattr(value, "__len__"):
        return value.item()
    if isinstance(value, (list, tuple)) or hasattr(value, "__len__") and not isinstance(value, str):
        return [_plain(v) for v in value]
    return value


class NodeParameters:
    """The parameters of one node: the config `sections` it uses and its own `settings`.

    Parameters
    ----------
    node : rclpy Node
    sections : names of `Config` sections, e.g. ("limits", "controller")
    settings : a frozen dataclass of `spec` fields (node behaviour), or None
    read_only : dotted names that cannot change once the node runs ("*" suffix: a prefix)
    include : the section fields to declare (same patterns; default all); the others keep
        the config file's values
    config_file_dynamic : True when changing `config_file` at run time is allowed (planner)
    serial_configs : True when the node takes a serial arm's config too (module docstring)
    check : optional `check(config, settings) -> prepared` run on every accepted change
        before it is applied (e.g. the planner plans); a TocError it raises refuses the
        change with its message; the result is `self.prepared` when the listeners run

    Attributes
    ----------
    config : Config (or RobotConfig), the file with the parameter values applied
    settings : the settings dataclass instance

    Raises
    ------
    ConfigError at construction when a start value (params file, --ros-args -p) is invalid.
    """

    def __init__(self, node, sections=(), settings=None, read_only=(), config_file_dynamic=False,
                 check=None, include=("*",), serial_configs=False):
        self.node = node
        self._serial_configs = serial_configs
        self._check = check
        self.prepared = None
        self.sections = tuple(sections)
        self.settings_cls = settings
        self._read_only = tuple(read_only)
        self._listeners: list[Callable[[set], None]] = []
        node.declare_parameter("config_file", "", ParameterDescriptor(
            name="config_file", type=ParameterType.PARAMETER_STRING, read_only=not config_file_dynamic,
            description="YAML config with the model and the defaults ('' = the packaged "
                        "config/dda.yaml); parameters below override its values"))
        self.config_file = node.get_parameter("config_file").value or None
        self._config_file_leaf = Leaf("config_file", ("config_file",), ParameterType.PARAMETER_STRING,
                                      str, {})
        self._file_config = _load_config(self.config_file, serial_configs, node.get_name())
        self.leaves = node_leaves(self.sections, None, include, config_cls=type(self._file_config))
        self.setting_leaves = leaves(settings) if settings is not None else []
        base = to_dict(self._file_config)
        defaults = to_dict(settings()) if settings is not None else {}
        for leaf in self.leaves:
            self._declare(leaf, get_path(base, leaf.path))
        for leaf in self.setting_leaves:
            self._declare(leaf, get_path(defaults, leaf.path))
        self._by_name = {leaf.name: leaf for leaf in
                         [self._config_file_leaf, *self.leaves, *self.setting_leaves]}
        self._refused: dict[str, str] = {}
        check_given_names(node)
        self.config, self.settings = self._build({})
        if check is not None:
            self.prepared = check(self.config, self.settings)
        node.add_pre_set_parameters_callback(self._convert)
        node.add_on_set_parameters_callback(self._validate)
        node.add_post_set_parameters_callback(self._applied)

    # ------------------------------------------------------------------ public

    def on_change(self, callback: Callable[[set], None]) -> None:
        """Call `callback(names)` after accepted changes (self.config/settings already updated)."""
        self._listeners.append(callback)

    # ------------------------------------------------------------------ internals

    def _is_read_only(self, name: str) -> bool:
        return is_read_only(name, self._read_only)

    def _declare(self, leaf: Leaf, default) -> None:
        """Declare `leaf` with its start value: the override if there is one, else `default`.

        rclpy would refuse an integer override (params file, ``-p``) of a float parameter, so
        the name is first declared untyped, which takes the override as it is; its value is
        converted and the name declared again with its type (`ignore_override`).
        """
        untyped = ParameterDescriptor(dynamic_typing=True)
        probe = self.node.declare_parameter(leaf.name, _plain(default), untyped)
        value = probe.value
        self.node.undeclare_parameter(leaf.name)
        try:
            start = typed(leaf, value)
        except ConfigError as exc:
            raise ConfigError(f"parameter {exc}") from None
        try:
            self.node.declare_parameter(leaf.name, start.value, describe(leaf, self._is_read_only(leaf.name)),
                                        ignore_override=True)
        except Exception as exc:  # rclpy refuses a value outside the declared range
            raise ConfigError(f"parameter {leaf.name}: {exc}") from None

    def _convert(self, params) -> list:
        """Pre-set callback: each value in its parameter's declared type (integers widened).

        A value that cannot be converted is replaced by the parameter's current value and
        its reason kept, so that `_validate` refuses the whole change with a reason that
        names the parameter (rclpy's own type check does not name it).
        """
        self._refused = {}
        out = []
        for p in params:
            leaf = self._by_name.get(p.name)
            if leaf is None or p.type_ == Parameter.Type.NOT_SET:
                out.append(p)
                continue
            try:
                out.append(typed(leaf, p.value))
            except ConfigError as exc:
                self._refused[p.name] = str(exc)
                out.append(self.node.get_parameter(p.name))
        return out

    def _build(self, changes: dict):
        """Config and settings from the current values with `changes` (name -> value) applied."""
        config_file = changes.get("config_file", self.config_file) or None
        file_config = self._file_config
        if config_file != self.config_file:
            file_config = _load_config(config_file, self._serial_configs, self.node.get_name())
            if type(file_config) is not type(self._file_config):
                kinds = {Config: "a five-bar config", RobotConfig: "a serial arm's config"}
                given, running = kinds[type(file_config)], kinds[type(self._file_config)]
                raise ConfigError(f"config_file: {config_file or 'the packaged config/dda.yaml'} is {given}, "
                                  f"the node runs {running}; their parameters differ: start the node "
                                  "again with it")
        data = to_dict(file_config)
        for leaf in self.leaves:
            _set(data, leaf.path, self._value(leaf.name, changes))
        config = config_from_dict(data) if isinstance(file_config, Config) else build(RobotConfig, data)
        settings = None
        if self.settings_cls is not None:
            sdata = {}
            for leaf in self.setting_leaves:
                _set(sdata, leaf.path, self._value(leaf.name, changes))
            settings = build(self.settings_cls, sdata, "")
        return config, settings

    def _value(self, name: str, changes: dict):
        return _plain(changes[name] if name in changes else self.node.get_parameter(name).value)

    def _validate(self, params) -> SetParametersResult:
        refused, self._refused = self._refused, {}
        if refused:
            return SetParametersResult(successful=False, reason="; ".join(refused.values()))
        changes = {p.name: p.value for p in params}
        for name in changes:
            if name != "config_file" and self._is_read_only(name):
                return SetParametersResult(successful=False, reason=f"{name}: read-only while the node runs")
        try:
            config, settings = self._build(changes)
            prepared = self._check(config, settings) if self._check is not None else None
        except TocError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self._pending = (config, settings, prepared, changes.get("config_file", self.config_file))
        return SetParametersResult(successful=True)

    def _applied(self, params) -> None:
        config, settings, prepared, config_file = self._pending
        self.prepared = prepared
        if config_file != self.config_file:
            self.config_file = config_file or None
            self._file_config = _load_config(self.config_file, self._serial_configs, self.node.get_name())
        self.config, self.settings = config, settings
        names = {p.name for p in params}
        for cb in self._listeners:
            cb(names)


def is_read_only(name: str, patterns) -> bool:
    """`name` matches one of `patterns` (exact, or a prefix ending in "*")."""
    return any(name == r or (r.endswith("*") and name.startswith(r[:-1])) for r in patterns)


def node_leaves(sections=(), settings=None, include=("*",), config_cls=Config, **_) -> list[Leaf]:
    """Every parameter a node declares from its PARAMETERS (besides config_file), for a config
    of class `config_cls` (the five-bar's `Config`, or `RobotConfig`)."""
    # a serial arm's config has no motor, driver, encoder or learning section: those of the
    # five-bar's sections a node names are not declared for it
    known = typing.get_type_hints(config_cls)
    sections = [s for s in sections if config_cls is Config or s in known]
    out = [leaf for s in sections for leaf in leaves(_section_type(s, config_cls), (s,))
           if is_read_only(leaf.name, include)]
    return out + (leaves(settings) if settings is not None else [])


def _section_type(name: str, config_cls=Config):
    hints = typing.get_type_hints(config_cls)
    if name not in hints:
        raise ConfigError(f"node parameters: unknown config section {name!r}")
    tp = hints[name]
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        (tp,) = [a for a in typing.get_args(tp) if a is not type(None)]
    return tp


def _load_config(path, serial_configs: bool = False, node_name: str = "node"):
    """The config named by the `config_file` parameter (None: the packaged default): a five-bar
    `Config`, or with `serial_configs` a `RobotConfig` too; a refusal names the parameter."""
    try:
        file = Path(path) if path is not None else default_config_path()
        data = read_config_file(file)
        if not is_robot_data(data):
            return config_from_dict(data)
        if not serial_configs:
            raise ConfigError(f"{str(file)!r} is a serial arm's config (arm.urdf); the {node_name} "
                              "models the five-bar only")
        return robot_config_from_dict(data, file.resolve().parent)
    except ConfigError as exc:
        raise ConfigError(f"config_file: {exc}") from None


def serial_model(config):
    """The `SerialModel` of a serial arm's config (`build_serial_model`: the URDF loaded, the
    limits filled in), None for a five-bar `Config`."""
    if not isinstance(config, RobotConfig):
        return None
    from ..core.model.serial_model import build_serial_model

    return build_serial_model(config)


def given_names(argv, node_name: str, fqn: str) -> list[tuple[str, str]]:
    """The parameter names given to node `node_name` (fully qualified `fqn`) in `argv`, each
    with where: ``-p name:=value`` (also ``-p node:name:=value`` for this node) after
    ``--ros-args``, and the names under a section of a ``--params-file`` that names this node
    exactly (``/plant``, ``plant``, ``/ns/plant``). Names under a wildcard section (``/**``,
    ``/*/plant``) are not included: such a section is read by every node, each taking the
    names it declares."""
    out, files, ros, i = [], [], False, 0
    argv = list(argv)
    while i < len(argv):
        a = argv[i]
        if a == "--ros-args":
            ros = True
        elif a == "--":
            ros = False
        elif ros and a in ("-p", "--param") and i + 1 < len(argv):
            i += 1
            name = argv[i].split(":=", 1)[0]
            target, _, bare = name.rpartition(":")
            if not target or target in (node_name, fqn, fqn.lstrip("/")):
                out.append((bare, "on the command line"))
        elif ros and a == "--params-file" and i + 1 < len(argv):
            i += 1
            files.append(argv[i])
        i += 1
    for path in files:
        try:
            with open(path, encoding="utf-8") as f:
                keys = list((load_yaml(f.read()) or {}).keys())
        except (OSError, UnicodeDecodeError, yaml.YAMLError, AttributeError) as exc:
            raise ConfigError(f"params file {path!r}: cannot read it ({type(exc).__name__})") from None
        for key in keys:
            if isinstance(key, str) and "*" not in key and key in (fqn, fqn.lstrip("/"), node_name):
                try:
                    names = parameter_dict_from_yaml_file(path, target_nodes=[key])
                except RuntimeError as exc:
                    raise ConfigError(f"params file {path!r}: {exc}") from None
                out.extend((name, f"in {path} under {key}") for name in names)
    return out


def close_names(name: str, known) -> list[str]:
    """Known names close to `name`, as a whole or by their last dotted part (``kp`` ->
    ``controller.kp``)."""
    known = sorted(known)
    close = difflib.get_close_matches(name, known, n=3, cutoff=0.6)
    last = name.rsplit(".", 1)[-1]
    by_last = {}
    for k in known:
        by_last.setdefault(k.rsplit(".", 1)[-1], []).append(k)
    for part in difflib.get_close_matches(last, list(by_last), n=3, cutoff=0.75):
        close += [k for k in by_last[part] if k not in close]
    return close[:5]


def check_given_names(node, argv=None) -> None:
    """Refuse (ConfigError) a parameter name given to `node` at start that it does not declare,
    with the close known names. `argv` defaults to sys.argv, whose --ros-args rclpy.init read
    in a node process."""
    known = set(node.list_parameters([], 0).names)
    fqn = node.get_fully_qualified_name()
    unknown = [(n, where) for n, where in given_names(sys.argv if argv is None else argv,
                                                     node.get_name(), fqn) if n not in known]
    if not unknown:
        return
    parts = []
    for name, where in dict(unknown).items():
        close = close_names(name, known)
        hint = f"close known names: {', '.join(close)}" if close else "no known name is close"
        parts.append(f"unknown parameter {name!r} {where} ({hint})")
    raise ConfigError(f"{fqn}: " + "; ".join(parts))
