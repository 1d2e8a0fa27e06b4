"""Config loading and validation: every error names the field, the value and what was expected."""

import pytest

from toc_ros.core.config import config_from_dict, load_config, to_dict
from toc_ros.core.errors import ConfigError, PathError
from toc_ros.core.model.model import build_model


def default_data():
    return to_dict(load_config())


def test_default_config_loads_and_round_trips():
    cfg = load_config()
    assert config_from_dict(to_dict(cfg)) == cfg
    assert cfg.limits.torque_max == (10.0, 10.0)  # the paper's planning limit


@pytest.mark.parametrize("edit, message", [
    (lambda d: d["arm"]["links"][0].update(mass=0.0),
     r"arm\.links\[0\]\.mass: expected a number > 0.0, got 0\.0"),
    (lambda d: d["arm"]["links"][2].update(length=-0.5),
     r"arm\.links\[2\]\.length: expected a number > 0.0, got -0\.5"),
    (lambda d: d["arm"].pop("rotor_inertia"), r"arm\.rotor_inertia: missing field"),
    (lambda d: d["arm"].update(base_separation="wide"),
     r"arm\.base_separation: expected a number, got 'wide'"),
    (lambda d: d["arm"].update(rotor_inertia=[0.1]),
     r"arm\.rotor_inertia: expected a list of 2 items, got \[0\.1\]"),
    (lambda d: d["arm"].update(assembly_mode="sideways"),
     r"arm\.assembly_mode: expected one of 'elbow_out', 'elbow_in', got 'sideways'"),
    (lambda d: d["arm"]["links"][1].update(com=0.9),
     r"arm\.links\[1\]\.com: expected a number in \[0, length"),
    (lambda d: d["arm"].update(colour="red"), r"arm\.colour: unknown field"),
    (lambda d: d["limits"].update(torque_min=[-10.0, 12.0]),
     r"limits\.torque_min\[1\]: expected < torque_max"),
    (lambda d: d["limits"].update(torque_max=[10.0, float("nan")]),
     r"limits\.torque_max\[1\]: expected a finite number"),
    (lambda d: d["path"].update(waypoints=[[0.0, 0.5]]), r"path\.waypoints: expected at least 2 points"),
    (lambda d: d["path"].update(waypoints=[[0.0, 0.5], [0.1, 0.5, 0.0]]),
     r"path\.waypoints\[1\]: expected \[x, y\]"),
    (lambda d: d["arm"].update(working_mode=[1, 0]), r"arm\.working_mode\[1\]: expected \+1 or -1"),
    (lambda d: d["friction"]["motors"][0]["positive"].update(slope=-1.0),
     r"friction\.motors\[0\]\.positive\.slope: expected a number >= 0\.0"),
])
def test_bad_fields_are_named(edit, message):
    data = default_data()
    edit(data)
    with pytest.raises(ConfigError, match=message):
        config_from_dict(data)


def test_unreachable_waypoints_are_refused():
    data = default_data()
    data["path"]["waypoints"] = [[0.0, 0.5], [2.0, 2.0]]
    with pytest.raises(PathError, match=r"leaves the workspace at s="):
        build_model(config_from_dict(data))


def test_unreadable_and_invalid_files(tmp_path):
    with pytest.raises(ConfigError, match="cannot read"):
        load_config(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("arm: [unclosed")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_config(bad)
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    with pytest.raises(ConfigError, match=r"^arm: missing field"):
        load_config(empty)
