"""The tool point's tracking and geometric errors of a serial arm, against closed forms and a brute
force: the tool frame from the URDF, the distance to a polyline, a base rotation's chord, a run
late along its own path, and the refusals naming arm.tool_frame."""

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

from toc_ros.core.errors import ConfigError
from toc_ros.core.model.model import load_model
from toc_ros.core.model.serial_arm import SerialArm
from toc_ros.core.model.serial_model import build_serial_model
from toc_ros.core.planner import plan
from toc_ros.core.sim.metrics import TOOL_CURVE_SAMPLES, distance_to_polyline, nominal_at, tool_metrics
from toc_ros.core.sim.result import RunResult

T = 1e-3


@pytest.fixture(scope="module")
def ur5():
    model = load_model(robot="ur5")
    return model, plan(model, grid_points=300).trajectory


def run_of(theta, motion_time):
    t = T * np.arange(len(theta))
    z = np.zeros((len(theta) - 1, theta.shape[1]))
    return RunResult(t, theta, theta * 0, theta, theta * 0, theta, None, z, z, z.astype(bool), motion_time)


def largest_sagitta_mm(model) -> float:
    """How far the tool path's polyline (`TOOL_CURVE_SAMPLES` points) strays from the curve: a
    chord h of a curve of radius R bows h² / (8 R) from it (R by the circumradius of each three
    consecutive points); 3 nm on the UR5's default path (chords of 81 µm, R down to 0.26 m)."""
    path = model.path
    c = model.arm.tool_positions(path.joint(np.linspace(0.0, path.length, TOOL_CURVE_SAMPLES)))
    a, b, d = c[:-2], c[1:-1], c[2:]
    ab, bd, ad = (np.linalg.norm(x, axis=1) for x in (b - a, d - b, d - a))
    radius = ab * bd * ad / (2.0 * np.linalg.norm(np.cross(b - a, d - a), axis=1))
    return 1e3 * float(np.max(np.maximum(ab, bd) ** 2 / (8.0 * radius)))


def test_default_tool_frames_are_the_last_bodies_of_the_chains():
    assert SerialArm.from_robot("ur5").tool_frame == "tool0"
    assert SerialArm.from_robot("panda").tool_frame == "panda_hand_tcp"


def test_distance_to_a_polyline_equals_the_brute_force_over_every_segment():
    rng = np.random.default_rng(3)
    s = np.linspace(0.0, 2.0 * np.pi, 400)
    curve = np.stack([np.cos(s), np.sin(s), 0.1 * s], axis=1)  # a helix
    points = curve[rng.integers(0, 400, 200)] + rng.normal(0.0, 0.02, (200, 3))
    a, b = curve[:-1], curve[1:]
    u = np.clip(np.einsum("mkj,kj->mk", points[:, None] - a, b - a) / np.sum((b - a) ** 2, axis=1), 0, 1)
    brute = np.linalg.norm(points[:, None] - (a + u[..., None] * (b - a)), axis=-1).min(axis=1)
    np.testing.assert_allclose(distance_to_polyline(points, curve), brute, rtol=0, atol=1e-12)


def test_the_nominal_run_has_no_error(ur5):
    model, traj = ur5
    m = tool_metrics(model.arm, model.path, traj, run_of(traj.theta, traj.duration))
    assert m["tool_frame"] == "tool0"
    assert m["max_tool_tracking_error_mm"] == 0.0
    # the nominal tool points lie on the curve, the polyline strays from it by its chords' sagitta
    assert m["max_tool_geometric_error_mm"] <= 1.05 * largest_sagitta_mm(model)


def test_a_base_rotation_moves_the_tool_on_its_chord(ur5):
    """Joint 1 turns the whole arm about the base's z axis: the tool's tracking error is the chord
    2 r sin(ε/2), r its distance from the axis; the geometric error is at most that."""
    model, traj = ur5
    eps = 0.01
    theta = traj.theta + [eps, 0, 0, 0, 0, 0]
    m = tool_metrics(model.arm, model.path, traj, run_of(theta, traj.duration))
    data = model.arm.model.createData()
    frame = model.arm.model.getFrameId("tool0")
    r = []
    for q in nominal_at(traj, T * np.arange(len(theta))):
        pin.framesForwardKinematics(model.arm.model, data, q)
        r.append(np.hypot(*data.oMf[frame].translation[:2]))
    chord = 2.0 * np.array(r) * np.sin(eps / 2.0)
    assert m["mean_tool_tracking_error_mm"] == pytest.approx(1e3 * chord.mean(), rel=1e-9)
    assert m["max_tool_tracking_error_mm"] == pytest.approx(1e3 * chord.max(), rel=1e-9)
    assert 0.0 < m["max_tool_geometric_error_mm"] <= m["max_tool_tracking_error_mm"] + 1e-9


def test_a_late_run_along_the_path_has_tracking_but_no_geometric_error(ur5):
    """θ(t) = θ_d(t − δ): on the path, δ behind; the tracking error is the tool's speed times δ
    to first order (the speed from pinocchio's frame Jacobian, not from positions)."""
    model, traj = ur5
    delay = 2
    theta = np.vstack([np.repeat(traj.theta[:1], delay, axis=0), traj.theta[:-delay]])
    m = tool_metrics(model.arm, model.path, traj, run_of(theta, traj.duration))
    assert m["max_tool_geometric_error_mm"] <= 1.05 * largest_sagitta_mm(model)
    arm, data = model.arm.model, model.arm.model.createData()
    frame = arm.getFrameId("tool0")
    speed = []
    for q, v in zip(traj.theta, traj.theta_dot):
        pin.forwardKinematics(arm, data, q, v)
        speed.append(np.linalg.norm(pin.getFrameVelocity(arm, data, frame, pin.LOCAL_WORLD_ALIGNED).linear))
    expected = 1e3 * np.mean(speed) * delay * T
    assert m["mean_tool_tracking_error_mm"] == pytest.approx(expected, rel=0.01)


def test_a_tool_frame_from_the_config_and_the_refusals():
    cfg = load_model(robot="ur5").config
    model = build_serial_model(replace(cfg, arm=replace(cfg.arm, tool_frame="wrist_3_link")))
    assert model.arm.tool_frame == "wrist_3_link"
    with pytest.raises(ConfigError, match="arm.tool_frame: no frame 'gripper' in ur5_robot.urdf"):
        build_serial_model(replace(cfg, arm=replace(cfg.arm, tool_frame="gripper")))
    with pytest.raises(ConfigError, match="arm.tool_frame: expected a frame name"):
        replace(cfg.arm, tool_frame=" ").validate("arm")
