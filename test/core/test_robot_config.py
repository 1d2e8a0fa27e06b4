"""Serial-arm configs: the limits taken from the URDF (read here with xml.etree, not through our
code) unless the config gives them, the default path, relative URDF files, and refusals naming
the field."""

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("pinocchio")

from arm2_urdf import ARM2  # noqa: E402

from toc_ros.core.errors import ConfigError, PathError  # noqa: E402
from toc_ros.core.model.model import Model, load_model  # noqa: E402
from toc_ros.core.model.serial_arm import robot_urdf  # noqa: E402
from toc_ros.core.model.serial_model import SerialModel  # noqa: E402
from toc_ros.core.robot_config import robot_config_path  # noqa: E402

REPO_CONFIG = Path(__file__).resolve().parents[2] / "config"

WAYPOINTS = [[0.0, 0.0], [0.4, 0.3], [0.8, -0.2]]


def urdf_limits(path, joints):
    """{joint: (lower, upper, effort, velocity)} straight from the URDF's XML."""
    out = {}
    for j in ET.parse(path).getroot().findall("joint"):  # the kinematic joints, not transmissions
        if j.get("name") in joints:
            lim = j.find("limit")
            out[j.get("name")] = tuple(float(lim.get(k)) for k in ("lower", "upper", "effort", "velocity"))
    return [out[name] for name in joints]


@pytest.fixture()
def arm2(tmp_path):
    path = tmp_path / "urdf" / "arm2.urdf"
    path.parent.mkdir()
    path.write_text(ARM2)
    return path


def write_config(tmp_path, data, name="robot.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return path


def base(**sections):
    data = {"arm": {"urdf": "urdf/arm2.urdf"}, "path": {"waypoints": WAYPOINTS}}
    for key, value in sections.items():
        data[key] = {**data.get(key, {}), **value}
    return data


def test_the_five_bar_stays_the_default():
    assert type(load_model()) is Model


def test_urdf_limits_are_the_defaults_and_the_config_replaces_them(tmp_path, arm2):
    lo_hi = urdf_limits(arm2, ["shoulder", "elbow"])
    model = load_model(write_config(tmp_path, base()))
    assert isinstance(model, SerialModel) and model.arm.joint_names == ("shoulder", "elbow")
    lim = model.config.limits
    assert lim.torque_max == tuple(e for _, _, e, _ in lo_hi) == (40.0, 20.0)
    assert lim.torque_min == (-40.0, -20.0)
    assert lim.velocity_max == tuple(v for _, _, _, v in lo_hi)
    assert lim.acceleration_max is None
    np.testing.assert_array_equal(model.path.lower, [lo for lo, _, _, _ in lo_hi])
    np.testing.assert_array_equal(model.path.upper, [hi for _, hi, _, _ in lo_hi])

    given = load_model(write_config(tmp_path, base(limits={"torque_max": [30.0, 25.0],
                                                           "acceleration_max": [50.0, 60.0]})))
    assert given.config.limits.torque_max == (30.0, 25.0)
    assert given.config.limits.torque_min == (-30.0, -25.0)  # -torque_max when not given
    assert given.config.limits.velocity_max == (5.0, 6.0)  # still the URDF's
    assert given.config.limits.acceleration_max == (50.0, 60.0)


@pytest.mark.parametrize("robot", ["ur5", "panda"])
def test_packaged_configs_repeat_the_urdf_limits_and_keep_the_path_inside(robot):
    cfg = yaml.safe_load((REPO_CONFIG / f"{robot}.yaml").read_text())
    joints = cfg["arm"]["joint_names"]
    xml = urdf_limits(robot_urdf(robot), joints)
    assert cfg["limits"]["torque_max"] == [e for _, _, e, _ in xml]
    assert cfg["limits"]["torque_min"] == [-e for _, _, e, _ in xml]
    assert cfg["limits"]["velocity_max"] == [v for _, _, _, v in xml]
    model = load_model(robot=robot)
    assert robot_config_path(robot) is not None and model.arm.joint_names == tuple(joints)
    q = model.path.joint(np.linspace(0.0, model.path.length, 2001))
    lower, upper = np.array([x[0] for x in xml]), np.array([x[1] for x in xml])
    assert np.all(q > lower + 0.5) and np.all(q < upper - 0.5)  # "well inside": 0.5 rad clear


def test_urdf_alone_takes_the_default_path_at_fractions_of_the_ranges(arm2):
    model = load_model(urdf=arm2)
    lower, upper = np.array([-3.0, -2.5]), np.array([2.0, 1.5])  # ARM2's ranges
    span = upper - lower
    expected = [lower + np.array([f0, f1]) * span
                for f0, f1 in zip((0.3, 0.4, 0.5, 0.6, 0.7), (0.5, 0.6, 0.5, 0.4, 0.5))]
    np.testing.assert_allclose(model.path.waypoints, expected, rtol=0, atol=1e-12)
    assert model.config.limits.torque_max == (40.0, 20.0)


def test_a_relative_urdf_is_taken_from_the_yaml_directory(tmp_path, arm2, monkeypatch):
    sub = tmp_path / "configs"
    sub.mkdir()
    path = write_config(sub, {**base(), "arm": {"urdf": "../urdf/arm2.urdf"}})
    monkeypatch.chdir(Path("/"))
    assert load_model(path).arm.n == 2


def test_the_planner_gets_its_inputs_from_a_six_joint_arm():
    """The UR5's model carries what plan() reads: its grid of path coefficients (M, 6)."""
    from toc_ros.core.planner.grid import path_grid

    model = load_model(robot="ur5")
    grid = path_grid(model, 50)
    assert grid.a.shape[1] == grid.b.shape[1] == grid.c.shape[1] == 6
    assert grid.length == pytest.approx(model.path.length, rel=1e-12)


@pytest.mark.parametrize("sections, message", [
    (dict(path={"waypoints": [[0.0, 0.0], [0.3, 0.2, 0.1]]}),
     "path.waypoints[1]: expected 2 angles (one per joint: shoulder, elbow), got 3"),
    (dict(arm={"joint_names": ["shoulder", "wrist"]}), "arm.joint_names: ['wrist'] not in the URDF"),
    (dict(arm={"urdf": "missing.urdf"}), "arm.urdf: no file"),
    (dict(arm={"urdf": "nao"}), "arm.urdf: unknown robot 'nao'; expected a URDF file or one of"),
    (dict(arm={"urdf": "arm2"}), "arm.urdf: unknown robot 'arm2'"),  # a file name has a suffix
    (dict(arm={"gravity": [0.0, -9.81]}), "arm.gravity: expected a list of 3 items"),
    (dict(limits={"torque_max": [-5.0, 5.0]}), "limits.torque_max[0]: expected a number > 0.0"),
    (dict(limits={"torque_min": [-5.0, 1.0]}), "limits.torque_min[1]: expected a number < 0"),
    (dict(limits={"velocity_max": [1.0, 0.0]}), "limits.velocity_max[1]: expected a number > 0.0"),
    (dict(limits={"acceleration_max": [1.0]}),
     "limits.acceleration_max: expected 2 values (one per joint: shoulder, elbow), got 1"),
    (dict(limits={"torque": [1.0, 1.0]}), "limits.torque: unknown field"),
    (dict(friction={"motors": [{"positive": {"offset": 0.1, "slope": 0.2},
                                "negative": {"offset": -0.1, "slope": 0.2}}]}),
     "friction.motors: expected 2 entries (one per joint: shoulder, elbow), got 1"),
    (dict(path={"waypoints": [[0.0, 0.0], [0.4, 1.8]]}), "path.waypoints[1]: elbow = 1.8 rad is outside"),
])
def test_bad_configs_are_refused_naming_the_field(tmp_path, arm2, sections, message):
    with pytest.raises((ConfigError, PathError)) as err:
        load_model(write_config(tmp_path, base(**sections)))
    assert message in str(err.value)
    if "missing.urdf" in str(err.value):
        assert str(tmp_path / "missing.urdf") in str(err.value)  # resolved against the YAML's directory


def test_a_urdf_without_limits_needs_them_from_the_config(tmp_path):
    """example-robot-data's double pendulum has effort = velocity = lower = upper = 0."""
    xml = urdf_limits(robot_urdf("double_pendulum"), ["joint1", "joint2"])
    assert all(x == (0.0, 0.0, 0.0, 0.0) for x in xml)
    data = {"arm": {"urdf": "double_pendulum"}, "path": {"waypoints": [[0.0, 0.0], [1.0, 0.5]]}}
    with pytest.raises(ConfigError, match=r"limits.torque_max: .* no effort limit for joint1, joint2"):
        load_model(write_config(tmp_path, data))
    data["limits"] = {"torque_max": [1.5, 0.6]}
    no_path = {key: value for key, value in data.items() if key != "path"}
    with pytest.raises(ConfigError, match=r"path: .* no position range .*give path.waypoints"):
        load_model(write_config(tmp_path, no_path))
    model = load_model(write_config(tmp_path, data))
    assert model.config.limits.velocity_max is None  # no speed limit anywhere
    assert np.all(np.isinf(model.path.lower)) and np.all(np.isinf(model.path.upper))


def test_robot_names_are_checked():
    with pytest.raises(ConfigError, match="--robot: unknown robot 'nao'"):
        load_model(robot="nao")
    with pytest.raises(ConfigError, match="--robot: expected a robot name"):
        load_model(robot="../config/ur5")
    with pytest.raises(ConfigError, match="give one of a config file, a robot or a URDF"):
        load_model("config/dda.yaml", robot="ur5")
