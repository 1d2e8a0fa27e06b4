"""launch.sh's helpers: the params file without the simulator, the Fast DDS profile."""

import subprocess
import sys
from pathlib import Path

import yaml

from toc_ros.core.sim.runner import MODES
from toc_ros.nodes import graph, launch_tools

REPO = Path(__file__).resolve().parents[2]


def test_params_writes_the_dds_profile_without_importing_the_simulator(tmp_path):
    code = ("import sys; from toc_ros.nodes import launch_tools as t; "
            f"t.main(['params', '--mode', 'preshape', '--dds-profile', {str(tmp_path / 'dds.xml')!r}]); "
            "print([m for m in ('toc_ros.core.sim.runner', 'numba', 'scipy') if m in sys.modules], "
            "file=sys.stderr)")
    p = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert p.stderr.strip().splitlines()[-1] == "[]"
    assert (tmp_path / "dds.xml").read_text() == graph.DDS_PROFILE
    stages = yaml.safe_load(p.stdout)["/**"]["ros__parameters"]
    assert {k.removeprefix("preshaper."): v for k, v in stages.items() if k.startswith("preshaper.")} \
        == MODES["preshape"]


def test_isolated_env_names_the_profile_unless_one_is_set(monkeypatch):
    monkeypatch.delenv(graph.DDS_PROFILE_ENV, raising=False)
    path = graph.isolated_env(7)[graph.DDS_PROFILE_ENV]
    assert Path(path).read_text() == graph.DDS_PROFILE
    monkeypatch.setenv(graph.DDS_PROFILE_ENV, "/elsewhere/profiles.xml")
    assert graph.isolated_env(7)[graph.DDS_PROFILE_ENV] == "/elsewhere/profiles.xml"


def test_repeat_params_turn_on_the_repetitions_and_the_learning():
    one = launch_tools.params("preshape-friction", None, None, "lockstep", "")["/**"]["ros__parameters"]
    three = launch_tools.params("preshape-friction", None, None, "lockstep", "", 3)["/**"]["ros__parameters"]
    assert "repetitions" not in one and "learn" not in one
    assert (three["repetitions"], three["learn"], three["state_publish_period"]) == (3, True, 0.0)
    row = {"repetition": 2, "mean_tracking_error_mm": 0.13186, "max_tracking_error_mm": 0.4,
           "mean_geometric_error_mm": 0.08, "max_abs_motor_torque_nm": [25.7, 24.0]}
    assert launch_tools.repetition_line(row).startswith("repetition   2: mean tracking error 0.1319 mm")
    last = launch_tools.repetitions_table([row]).splitlines()[-1]
    assert last == "| 2 | 0.1319 | 0.4000 | 0.0800 | 25.70 / 24.00 |"


def test_robot_params_name_its_packaged_config_and_refuse_the_five_bars_options(capsys):
    p = launch_tools.params("pd", None, None, "lockstep", "", robot="ur5")["/**"]["ros__parameters"]
    assert Path(p["config_file"]) == REPO / "config" / "ur5.yaml" and p["mode_label"] == "pd"
    for extra, reason in ((["--mode", "trapezoid"], "--mode trapezoid: a serial arm runs pd"),
                          (["--plant", "full"],
                           "--plant (config/ur5.yaml): expected one of ideal, friction for the geared drive"),
                          (["--torque-limit", "5"], "--torque-limit: a serial arm's torque limits"),
                          (["--repeat", "2"], "--repeat: the repetitions learn the five-bar's"),
                          (["--robot", "dda"], "config/dda.yaml is the five-bar's config"),
                          (["--robot", "nosuch"], "no packaged config config/nosuch.yaml")):
        argv = ["params", "--robot", "ur5", *extra] if extra[0] != "--robot" else ["params", *extra]
        assert launch_tools.main(argv) == 2
        err = capsys.readouterr()
        assert reason in err.err and not err.out, (extra, err.err)
    assert {"ur5", "panda"} <= set(launch_tools.packaged_robots())


def test_summary_table_of_a_serial_arm_is_in_joint_space():
    s = {"robot": "ur5", "joints": ["a", "b"], "mode": "pd", "plant": "friction", "drive": "torque",
         "timing": "lockstep", "motion_time_s": 0.5, "mean_tracking_error_rad": 2e-5,
         "max_tracking_error_rad": 9e-5, "mean_joint_error_rad": [1e-6, 3e-6],
         "max_joint_error_rad": [4e-5, 5e-5], "final_tracking_error_rad": 5e-6,
         "max_abs_torque_nm": [150.0, 20.5], "saturated_fraction": 0.0}
    rows = dict(line.split("  ", 1) for line in launch_tools.summary_table(s).splitlines())
    assert rows["tracking error"].strip() == "mean 0.0200 mrad, max 0.0900 mrad (joint-space distance)"
    assert rows["joint error, max"].strip() == "0.0400 / 0.0500 mrad"
    assert "geometric error" not in rows
