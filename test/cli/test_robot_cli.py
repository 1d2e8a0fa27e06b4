"""`toc-ros plan` for serial arms (--robot, --urdf, a serial-arm config): the planned torques
recomputed by Pinocchio's RNEA from the CSV's q, q̇, q̈ keep the limits; the options that only
the five-bar has are refused."""

import csv
import json
from pathlib import Path

import numpy as np
import pytest
import yaml

pin = pytest.importorskip("pinocchio")

from arm2_urdf import ARM2  # noqa: E402

from toc_ros.cli.main import main  # noqa: E402
from toc_ros.core.model.serial_arm import robot_urdf  # noqa: E402

CONFIG = Path(__file__).resolve().parents[2] / "config"
FIVE_BAR_ONLY = "needs a five-bar config (only the five-bar has a plant model and a tip path)"
REL = 1e-3  # the planner's limits hold at its nodes and, checked inside each cell, between them


def run_json(capsys, argv):
    assert main(argv) == 0, capsys.readouterr().err
    return json.loads(capsys.readouterr().out)


def read_csv(path, joints):
    with open(path) as fh:
        rows = list(csv.DictReader(fh))
    col = {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}
    q, qd, qdd, tau = (np.column_stack([col[f"{j}_{suffix}"] for j in joints])
                       for suffix in ("theta_rad", "theta_dot_rad_s", "theta_ddot_rad_s2", "torque_nm"))
    return col, q, qd, qdd, tau


def rnea(urdf, q, qd, qdd, joints=None):
    """pinocchio's rnea on the URDF, the joints not in `joints` locked at zero (the Panda's fingers)."""
    model = pin.buildModelFromUrdf(str(urdf))
    if joints is not None:
        lock = [model.getJointId(n) for n in model.names[1:] if n not in joints]
        model = pin.buildReducedModel(model, lock, pin.neutral(model)) if lock else model
    data = model.createData()
    return np.array([pin.rnea(model, data, *x) for x in zip(q, qd, qdd)])


def assert_within(tau, tmin, tmax):
    assert np.all(tau <= np.asarray(tmax) * (1 + REL)) and np.all(tau >= np.asarray(tmin) * (1 + REL))


def test_plan_double_pendulum_keeps_the_limits_by_rnea(capsys, tmp_path):
    cfg = yaml.safe_load((CONFIG / "double_pendulum.yaml").read_text())
    joints, limits = cfg["arm"]["joint_names"], cfg["limits"]
    out = run_json(capsys, ["plan", "--robot", "double_pendulum", "--json", "--grid", "400",
                            "--csv", str(tmp_path / "p.csv")])
    col, q, qd, qdd, tau_csv = read_csv(tmp_path / "p.csv", joints)
    tau = rnea(robot_urdf("double_pendulum"), q, qd, qdd)
    np.testing.assert_allclose(tau_csv, tau, rtol=0, atol=1e-9)  # the CSV's torque is the rigid body's
    assert_within(tau, limits["torque_min"], limits["torque_max"])
    assert np.max(tau / np.asarray(limits["torque_max"])) > 1 - REL  # time-optimal: some joint saturates
    # rest to rest from the first waypoint to the last
    np.testing.assert_allclose(q[[0, -1]], np.array(cfg["path"]["waypoints"])[[0, -1]], atol=1e-9)
    assert np.all(qd[[0, -1]] == 0.0)
    assert col["t_s"][-1] == pytest.approx(out["motion_time_s"], abs=1e-3)
    assert col["s_rad"][-1] == pytest.approx(out["path_length_rad"], rel=1e-9)
    assert "peak_tip_speed_m_s" not in out and "path_length_m" not in out
    assert list(out["joints"]) == joints
    for i, j in enumerate(joints):
        got = out["joints"][j]
        assert got["max_abs_torque_nm"] == pytest.approx(np.abs(tau[:, i]).max(), rel=1e-9)
        assert got["peak_speed_rad_s"] == pytest.approx(np.abs(qd[:, i]).max(), rel=1e-9)
        assert got["velocity_max_rad_s"] is None and got["speed_ratio"] is None  # the URDF gives none


def test_plan_urdf_file_with_torque_limit_options(capsys, tmp_path):
    """A 2-joint URDF alone: its effort limits and the default path; --torque-limit and
    --torque-limits replace the limits on every joint."""
    urdf = tmp_path / "arm2.urdf"
    urdf.write_text(ARM2)
    csv_path = str(tmp_path / "p.csv")
    out = run_json(capsys, ["plan", "--urdf", str(urdf), "--json", "--grid", "300", "--csv", csv_path])
    assert out["torque_max_nm"] == [40.0, 20.0] and out["torque_min_nm"] == [-40.0, -20.0]
    _, q, qd, qdd, _ = read_csv(csv_path, ["shoulder", "elbow"])
    assert_within(rnea(urdf, q, qd, qdd), [-40.0, -20.0], [40.0, 20.0])

    out = run_json(capsys, ["plan", "--urdf", str(urdf), "--json", "--grid", "300", "--csv", csv_path,
                            "--torque-limit", "30"])
    assert out["torque_max_nm"] == [30.0, 30.0] and out["torque_min_nm"] == [-30.0, -30.0]
    _, q, qd, qdd, _ = read_csv(csv_path, ["shoulder", "elbow"])
    assert_within(rnea(urdf, q, qd, qdd), [-30.0, -30.0], [30.0, 30.0])

    lim = tmp_path / "lim.yaml"
    lim.write_text("torque_max: [35.0, 15.0]\n")
    out = run_json(capsys, ["plan", "--urdf", str(urdf), "--json", "--grid", "300",
                            "--torque-limits", str(lim)])
    assert out["torque_max_nm"] == [35.0, 15.0] and out["torque_min_nm"] == [-35.0, -15.0]
    assert out["joints"]["elbow"]["velocity_max_rad_s"] == 6.0  # the URDF's, kept

    lim.write_text("torque_max: [35.0, 15.0, 5.0]\n")
    assert main(["plan", "--urdf", str(urdf), "--torque-limits", str(lim)]) == 2
    assert ("limits.torque_max: expected 2 values (one per joint: shoulder, elbow), got 3"
            in capsys.readouterr().err)


def test_plan_friction_aware_keeps_rigid_body_plus_friction_within_the_limits(capsys, tmp_path):
    """With the friction lines of eq. 19-20 (one pair per joint) inside the limits, RNEA plus the
    lines evaluated here at the CSV's q̇ is the CSV's torque and keeps the limits."""
    cfg = yaml.safe_load((CONFIG / "double_pendulum.yaml").read_text())
    lines = [((0.05, 0.01), (-0.04, 0.012)), ((0.02, 0.005), (-0.03, 0.004))]  # (offset, slope) +, -
    cfg["friction"] = {"motors": [{"positive": {"offset": p[0], "slope": p[1]},
                                   "negative": {"offset": n[0], "slope": n[1]}} for p, n in lines]}
    path = tmp_path / "dp.yaml"
    path.write_text(yaml.safe_dump(cfg))
    out = run_json(capsys, ["plan", "--config", str(path), "--json", "--grid", "400", "--friction-aware",
                            "--csv", str(tmp_path / "p.csv")])
    assert out["friction_aware"] is True  # (friction can shorten the motion too: it helps braking)
    _, q, qd, qdd, tau_csv = read_csv(tmp_path / "p.csv", cfg["arm"]["joint_names"])
    pos = np.array([p for p, _ in lines]).T  # rows: offset, slope
    neg = np.array([n for _, n in lines]).T
    friction = np.where(qd > 0, pos[0] + pos[1] * qd, np.where(qd < 0, neg[0] + neg[1] * qd, 0.0))
    tau = rnea(robot_urdf("double_pendulum"), q, qd, qdd) + friction
    np.testing.assert_allclose(tau_csv, tau, rtol=0, atol=1e-9)
    assert_within(tau, cfg["limits"]["torque_min"], cfg["limits"]["torque_max"])


@pytest.mark.parametrize("robot", ["ur5", "panda"])
def test_plan_robot_keeps_the_urdfs_torque_and_speed_limits(capsys, tmp_path, robot):
    """Six and seven joints with the URDF's limits, by an independent rnea on the CSV."""
    cfg = yaml.safe_load((CONFIG / f"{robot}.yaml").read_text())
    joints, limits = cfg["arm"]["joint_names"], cfg["limits"]
    out = run_json(capsys, ["plan", "--robot", robot, "--json", "--csv", str(tmp_path / "p.csv")])
    assert list(out["joints"]) == joints and len(joints) == {"ur5": 6, "panda": 7}[robot]
    _, q, qd, qdd, _ = read_csv(tmp_path / "p.csv", joints)
    tau = rnea(robot_urdf(robot), q, qd, qdd, joints)
    assert_within(tau, limits["torque_min"], limits["torque_max"])
    speed = np.max(np.abs(qd) / np.asarray(limits["velocity_max"]))
    assert speed <= 1 + REL
    torque = np.max(tau / np.asarray(limits["torque_max"]))
    assert max(speed, torque) >= 1 - REL  # time-optimal: some limit is reached


@pytest.mark.parametrize("argv, message", [
    (["open-loop", "--config", str(CONFIG / "ur5.yaml")], FIVE_BAR_ONLY),
    (["learn", "--config", str(CONFIG / "panda.yaml")], FIVE_BAR_ONLY),
    (["path", "--config", str(CONFIG / "double_pendulum.yaml")], FIVE_BAR_ONLY),
    (["plan", "--robot", "double_pendulum", "--trapezoid", "--plot", "x.png"],
     "--trapezoid: the equivalent trapezoid is a tip-speed profile of the five-bar"),
    (["plan", "--robot", "nao"], "--robot: unknown robot 'nao'"),
    (["plan", "--urdf", "/no/such.urdf"], "arm.urdf: no file '/no/such.urdf'"),
    (["bench", "plant", "--robot", "ur5"], "--robot: only for the planner, loop and ros targets"),
    (["bench", "ros", "--urdf", "x.urdf"], "--urdf: the ros target runs a packaged robot's graph"),
])
def test_what_only_the_five_bar_has_is_refused(capsys, argv, message):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_five_bar_commands_do_not_take_robot_options(capsys):
    with pytest.raises(SystemExit):
        main(["learn", "--robot", "ur5"])
    assert "unrecognized arguments: --robot" in capsys.readouterr().err
