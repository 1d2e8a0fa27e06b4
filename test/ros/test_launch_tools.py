"""launch.sh's helpers: the modes table read from runner.py's source, the Fast DDS profile."""

import subprocess
import sys
from pathlib import Path

import yaml

from toc_ros.core.sim.runner import MODES
from toc_ros.nodes import graph, launch_tools

REPO = Path(__file__).resolve().parents[2]


def test_modes_read_from_the_source_are_the_runners():
    assert launch_tools.modes() == MODES
    assert launch_tools.MODES == MODES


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
