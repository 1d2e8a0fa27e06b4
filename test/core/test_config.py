"""Config loading and validation: every error names the field, the value and what was expected."""

import dataclasses
import typing

import pytest

from toc_ros.core.config import (
    MAX_SAMPLES,
    MEMORY_BUDGET_BYTES,
    SAMPLE_BYTES,
    Config,
    RunnerConfig,
    check_field,
    check_samples,
    config_from_dict,
    load_config,
    to_dict,
)
from toc_ros.core.errors import ConfigError, PathError
from toc_ros.core.model.model import build_model
from toc_ros.core.sim.runner import simulate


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
     r"^limits: torque_max \[10\.0, 10\.0\] must exceed torque_min \[-10\.0, 12\.0\] per joint$"),
    (lambda d: d["limits"].update(torque_max=[10.0, -12.0]),
     r"^limits: torque_max \[10\.0, -12\.0\] must exceed torque_min \[-10\.0, -10\.0\] per joint$"),
    # physical upper bounds
    (lambda d: d["arm"].update(rotor_inertia=[0.082, 1e300]),
     r"arm\.rotor_inertia\[1\]: expected a number <= 10000\.0, got 1e\+300"),
    (lambda d: d["arm"]["links"][3].update(mass=1e308),
     r"arm\.links\[3\]\.mass: expected a number <= 1000\.0"),
    (lambda d: d["arm"]["links"][0].update(length=400.0),
     r"arm\.links\[0\]\.length: expected a number <= 10\.0"),
    (lambda d: d["arm"]["links"][1].update(inertia=1e5), r"arm\.links\[1\]\.inertia: expected a number <= "),
    (lambda d: d["arm"].update(payload_mass=1360.0), r"arm\.payload_mass: expected a number <= 1000\.0"),
    (lambda d: d["arm"].update(gravity=[0.0, -981.0]), r"arm\.gravity\[1\]: expected a number >= -100\.0"),
    (lambda d: d["arm"].update(base_separation=200.0), r"arm\.base_separation: expected a number <= 10\.0"),
    # fields that size arrays, alone and together
    (lambda d: d["runner"].update(settle_time=1e9), r"runner\.settle_time: expected a number <= 300\.0"),
    (lambda d: d["driver"].update(pwm_frequency=1e12),
     r"driver\.pwm_frequency: expected a number <= 1000000\.0"),
    (lambda d: d["path"].update(check_samples=MAX_SAMPLES + 1),
     r"path\.check_samples: expected a number <= "),
    (lambda d: (d["runner"].update(settle_time=300.0), d["controller"].update(period=1e-4)),
     r"^runner\.settle_time / controller\.period \(300 s / 0\.0001 s\): 3e\+06 samples, over the budget"),
    (lambda d: d["plant"].update(substeps=10**6),  # 10 kHz x 1 ms x 10^6
     r"^driver\.pwm_frequency x driver\.loop_period x plant\.substeps .*: 1e\+07 samples, over the budget"),
    (lambda d: d["plant"].update(friction_substeps=MAX_SAMPLES + 1),
     r"^plant\.friction_substeps .*: 1\.05e\+06 samples, over the budget"),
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
    with pytest.raises(ConfigError, match=r"bad\.yaml': line 1, column 15: not valid YAML \(expected ',' or "
                       r"'\]', but got '<stream end>'\)$"):
        load_config(bad)
    latin1 = tmp_path / "latin1.yaml"
    latin1.write_bytes("# réglages\n".encode("latin-1"))
    with pytest.raises(ConfigError, match=r"latin1\.yaml': not UTF-8 text \(byte 0xe9 at offset 3\)$"):
        load_config(latin1)
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    with pytest.raises(ConfigError, match=r"^arm: missing field"):
        load_config(empty)


def test_sample_budget_holds_the_longest_trajectory_message():
    # 2 GiB at 2 KiB per sample, and at least the 10 minutes at 1 kHz a trajectory may carry
    assert MAX_SAMPLES == MEMORY_BUDGET_BYTES // SAMPLE_BYTES == 2**31 // 2**11 == 1_048_576
    assert MAX_SAMPLES >= load_config().trajectory.max_points >= 600_000


@pytest.mark.parametrize("n", [0, 1, MAX_SAMPLES, float(MAX_SAMPLES)])
def test_check_samples_passes_sizes_within_the_budget(n):
    assert check_samples("x", n) == int(n)


@pytest.mark.parametrize("n", [MAX_SAMPLES + 1, 1e12, float("inf"), float("nan")])
def test_check_samples_refuses_sizes_beyond_the_budget(n):
    with pytest.raises(ConfigError, match=rf"^where it is: .* samples, over the budget of {MAX_SAMPLES:,} "
                       r"per array \(2 GiB at 2048 B per sample\)$"):
        check_samples("where it is", n)


def test_check_field_applies_the_fields_spec_under_another_name():
    assert check_field(RunnerConfig, "settle_time", 2, "--settle") == 2.0
    for value, reason in [(float("nan"), "a finite number"), (-1.0, "a number >= 0.0"),
                          (1e9, "a number <= 300.0"), ("1", "a number")]:
        with pytest.raises(ConfigError, match=rf"^--settle: expected {reason}, got "):
            check_field(RunnerConfig, "settle_time", value, "--settle")


def test_settle_time_past_the_budget_is_refused_before_the_loop(model):
    # 1e9 s at 1 kHz would be 1e12 samples; refused by the size check, not by allocating
    with pytest.raises(ConfigError, match=r"^simulate: \(motion time 1\.17\d* s \+ settle time 1e\+09 s\) / "
                       r"controller\.period 0\.001 s: 1e\+12 samples, over the budget"):
        simulate(model, "pd", "ideal", settle_time=1e9)


def test_descriptions_of_paper_defaults_leave_the_source_to_the_metadata():
    """Fields whose default is the paper's say so in `source`, not in their text as well
    (the ROS description adds the source once)."""
    def walk(cls, prefix=""):
        hints = typing.get_type_hints(cls)
        for f in dataclasses.fields(cls):
            tp = hints[f.name]
            inner = typing.get_args(tp)[0] if typing.get_origin(tp) is tuple else tp
            if dataclasses.is_dataclass(inner):
                yield from walk(inner, prefix + f.name + ".")
            yield prefix + f.name, f.metadata
    doubled = [name for name, meta in walk(Config)
               if meta.get("source") == "paper" and "paper" in meta.get("doc", "")]
    assert doubled == []


def test_load_yaml_gives_safe_loads_data_and_errors():
    from pathlib import Path

    import yaml

    from toc_ros.core.config import load_yaml, yaml_error

    configs = sorted((Path(__file__).resolve().parents[2] / "config").glob("*.yaml"))
    assert len(configs) >= 3
    for path in configs:
        text = path.read_text(encoding="utf-8")
        assert load_yaml(text) == yaml.safe_load(text), path.name
    for bad in ("a: [1, 2\nb: 3", "a: 1\n  b: 2\n", "- a\n b: 1", "a: !!python/object:os.system x"):
        with pytest.raises(yaml.YAMLError) as want:
            yaml.safe_load(bad)
        with pytest.raises(yaml.YAMLError) as got:
            load_yaml(bad)
        assert yaml_error(got.value) == yaml_error(want.value)
