"""Bad input to `toc-ros`: exit status 2 and one line on stderr naming the input, never a
traceback, and no value a user types or writes in a config makes a command allocate past
the memory budget (`core.config.MAX_SAMPLES`): those are refused before the arrays exist."""

import subprocess
import sys
import warnings

import pytest
import yaml

from toc_ros.cli.main import main
from toc_ros.core.config import MAX_SAMPLES, default_config_path

BUDGET = f"over the budget of {MAX_SAMPLES:,} per array"


def refused(argv, capsys) -> str:
    """Run `toc-ros argv` in this process with numpy warnings as errors; assert exit 2 and
    exactly one line on stderr; return that line."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        status = main(argv)
    err = capsys.readouterr().err
    assert status == 2, err
    assert err.endswith("\n") and err.count("\n") == 1, err
    assert "Traceback" not in err
    return err.strip()


def config_file(tmp_path, edit, name="edited.yaml"):
    data = yaml.safe_load(default_config_path().read_text())
    edit(data)
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return str(path)


def setter(section, key, value):
    return lambda d: d.setdefault(section, {}).__setitem__(key, value)


def both_periods(value):
    def edit(d):
        d["controller"]["period"] = value
        d.setdefault("driver", {})["loop_period"] = value
    return edit


# --------------------------------------------------------------------------------------
# values that size an array


@pytest.mark.parametrize("command, edit, names", [
    # 1.17 s / 1 ns: 1.2e9 samples
    ("plan", setter("planner", "sample_period", 1e-9), ["planner.sample_period", BUDGET]),
    ("simulate", both_periods(1e-9), ["controller.period", BUDGET]),
    ("simulate", setter("runner", "settle_time", 1e9), ["runner.settle_time", "<= 300"]),
    # 200 s at 10 kHz: 2e6 samples, each field within its own bound
    ("simulate", lambda d: (setter("runner", "settle_time", 200.0)(d), both_periods(1e-4)(d)),
     ["runner.settle_time / controller.period", BUDGET]),
    ("simulate", setter("driver", "pwm_frequency", 1e12), ["driver.pwm_frequency", "<= 1000000"]),
    # 1 MHz x 1 ms x 10^4 substeps: 10^7 plant steps per control period
    ("simulate", lambda d: (setter("driver", "pwm_frequency", 1e6)(d), setter("plant", "substeps", 10**4)(d)),
     ["driver.pwm_frequency x driver.loop_period x plant.substeps", BUDGET]),
    ("simulate", setter("plant", "friction_substeps", 10**9), ["plant.friction_substeps", BUDGET]),
    ("path", setter("path", "check_samples", 10**9), ["path.check_samples", f"<= {MAX_SAMPLES}"]),
])
def test_config_values_that_size_arrays_are_refused(tmp_path, capsys, command, edit, names):
    line = refused([command, "--config", config_file(tmp_path, edit)], capsys)
    for name in names:
        assert name in line, line


@pytest.mark.parametrize("argv, names", [
    (["simulate", "--settle", "1e9"], ["--settle", "<= 300"]),
    # time-optimal time scales as 1/sqrt(limit): 1.17 s x sqrt(10 / 1e-6) = 3.7e3 s, 3.7e6 samples
    (["plan", "--torque-limit", "1e-6"], ["torque limits", BUDGET]),
    (["simulate", "--torque-limit", "1e-6", "--plant", "ideal"], ["torque limits", BUDGET]),
    (["trapezoid", "--motion-time", "1e6"], ["motion_time", BUDGET]),
    (["trapezoid", "--max-speed", "1e-9"], ["max_speed", BUDGET]),
    (["simulate", "--mode", "trapezoid", "--motion-time", "1e6", "--plant", "ideal"],
     ["motion_time", BUDGET]),
])
def test_options_that_size_arrays_are_refused(capsys, argv, names):
    line = refused(argv, capsys)
    for name in names:
        assert name in line, line


# --------------------------------------------------------------------------------------
# one line, exit 2


@pytest.mark.parametrize("value, reason", [("nan", "expected a finite number, got nan"),
                                           ("-1", "expected a number >= 0.0, got -1.0")])
def test_settle_option_gets_the_config_check(capsys, value, reason):
    line = refused(["simulate", "--settle", value, "--plant", "ideal"], capsys)
    assert line == f"toc-ros simulate: error: --settle: {reason}"


def test_bench_needs_a_repeat(capsys):
    assert "--repeats: expected a positive integer, got 0" in refused(["bench", "planner", "--repeats", "0"],
                                                                      capsys)


def test_bench_grid_sizes_get_the_config_check(capsys):
    assert "--grids 5: expected a number >= 10" in refused(["bench", "planner", "--grids", "5"], capsys)


def run_cli(*argv):
    return subprocess.run([sys.executable, "-m", "toc_ros.cli.main", *argv], capture_output=True,
                          text=True, timeout=120)


def test_config_file_that_is_not_utf8(tmp_path):
    text = default_config_path().read_bytes()
    bad = tmp_path / "latin1.yaml"
    bad.write_bytes(b"# r\xe9glages\n" + text)  # 'é' in Latin-1 at offset 3
    out = run_cli("path", "--config", str(bad))
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert out.stderr.count("\n") == 1, out.stderr
    assert f"config file {str(bad)!r}: not UTF-8 text (byte 0xe9 at offset 3)" in out.stderr


def test_yaml_syntax_error_is_one_line_with_line_and_column(tmp_path):
    bad = tmp_path / "tab.yaml"
    bad.write_text("arm:\n  links: []\nplanner:\n\tmethod: ni\n")  # the tab: line 4, column 1
    out = run_cli("plan", "--config", str(bad))
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert out.stderr.count("\n") == 1, out.stderr
    assert f"config file {str(bad)!r}: line 4, column 1: not valid YAML" in out.stderr


# --------------------------------------------------------------------------------------
# absurd physical values, and the field that was changed is the one blamed


def all_link_masses(value):
    def edit(d):
        for link in d["arm"]["links"]:
            link["mass"] = value
    return edit


@pytest.mark.parametrize("edit, name", [
    (setter("arm", "rotor_inertia", [1e300, 1e300]), "arm.rotor_inertia[0]: expected a number <= "),
    (all_link_masses(1e308), "arm.links[0].mass: expected a number <= "),
    (setter("arm", "payload_mass", 1e308), "arm.payload_mass: expected a number <= "),
])
def test_absurd_physical_values_are_refused_by_the_config(tmp_path, capsys, edit, name):
    line = refused(["plan", "--config", config_file(tmp_path, edit)], capsys)
    assert name in line and "path" not in line.split("error: ")[1], line


def test_torque_max_below_torque_min_names_both(tmp_path, capsys):
    line = refused(["plan", "--config", config_file(tmp_path, setter("limits", "torque_max", [-20.0, 10.0]))],
                   capsys)
    assert line.endswith("limits: torque_max [-20.0, 10.0] must exceed torque_min [-10.0, -10.0] per joint")
