"""`toc-ros robustness` (its module's parser, as `cli/main.py` registers it)."""

import argparse
import json

import numpy as np
import pytest

pytest.importorskip("pinocchio")
pytest.importorskip("toppra")

from toc_ros.cli import robustness_cmd  # noqa: E402
from toc_ros.core.errors import InputError  # noqa: E402
from toc_ros.core.model.serial_arm import SerialArm  # noqa: E402
from toc_ros.core.studies.robustness import LIMIT_TOL, random_path  # noqa: E402


def run(argv):
    parser = argparse.ArgumentParser(prog="toc-ros")
    robustness_cmd.register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["robustness", *argv])
    return args.func(args)


def test_json_per_robot(capsys):
    assert run(["--robot", "ur5", "--paths", "2", "--reference-grid", "0", "--seed", "3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    r = out["robots"]["ur5"]
    assert out["seed"] == 3 and r["joints"] == 6 and r["paths"] == 2 and r["grid_points"] == 1000
    assert r["succeeded"] + sum(sum(m.values()) for m in r["failures"].values()) == 2
    assert "reference" not in r and len(r["per_path"]) == 2
    arm = SerialArm.from_robot("ur5")
    for row in r["per_path"]:
        assert row["max_velocity_ratio"] <= 1.0 + LIMIT_TOL
        # |θ̇_j| <= v_j all along: the motion takes at least each joint's travel over its v_j
        path = random_path(arm, 3, 0, row["path"])[0]
        q = path.joint(np.linspace(0.0, path.length, 20001))
        travel = np.sum(np.abs(np.diff(q, axis=0)), axis=0)
        assert row["motion_time_s"] >= np.max(travel / arm.velocity_limit) / (1.0 + LIMIT_TOL)


def test_empty_robot_list_is_refused():
    with pytest.raises(InputError, match="--robot: expected robot names"):
        run(["--robot", ",", "--paths", "1"])
