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
