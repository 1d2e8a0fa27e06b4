"""Arc-length path and its joint-space image, checked by finite differences and geometry."""

import re

import numpy as np
import pytest

from toc_ros.core.config import config_from_dict, load_config, to_dict
from toc_ros.core.errors import PathError
from toc_ros.core.model.model import build_model


def test_default_path_length_is_paper_length(model):
    assert abs(model.path.length - 1.1) <= 0.011  # paper Fig 12: 1.1 m, ±1 %


def test_arc_length_matches_dense_polyline(model):
    path = model.path
    u = np.linspace(0, path._u_knots[-1], 400001)
    pts = path._spline(u)
    poly = np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1))
    assert abs(poly - path.length) < 1e-8


def test_unit_speed_and_tip_derivatives(model):
    path = model.path
    s = np.linspace(0.001, path.length - 0.001, 300)
    p, d1, d2 = path.tip_derivatives(s)
    assert np.allclose(np.linalg.norm(d1, axis=-1), 1.0, atol=1e-9)
    h = 1e-5
    fd1 = (path.tip(s + h) - path.tip(s - h)) / (2 * h)
    fd2 = (path.tip(s + h) - 2 * p + path.tip(s - h)) / h**2
    assert np.max(np.abs(d1 - fd1)) < 1e-7
    assert np.max(np.abs(d2 - fd2)) < 1e-3  # second difference: roundoff ~ eps/h² ≈ 1e-6 m/m² scale


def test_joint_derivatives_match_finite_differences(model):
    path = model.path
    s = np.linspace(0.01, path.length - 0.01, 200)
    h = 1e-4
    smp, plus, minus = path.sample(s), path.sample(s + h), path.sample(s - h)
    fd1 = (plus.theta - minus.theta) / (2 * h)
    fd2 = (plus.theta - 2 * smp.theta + minus.theta) / h**2
    assert np.max(np.abs(smp.dtheta - fd1)) < 1e-6 * np.max(np.abs(smp.dtheta))
    assert np.max(np.abs(smp.ddtheta - fd2)) < 1e-4 * np.max(np.abs(smp.ddtheta))
    # the joint path really is the inverse kinematics of the tip path
    assert np.max(np.abs(model.arm.forward_kinematics(smp.theta) - smp.tip)) < 1e-12


def test_curvature_is_continuous_at_knots_and_not_straight(model):
    path = model.path
    inner = path.knots_s[1:-1]
    jump = np.abs(path.curvature(inner + 1e-7) - path.curvature(inner - 1e-7))
    assert np.max(jump) < 1e-4
    kappa = path.curvature(np.linspace(0, path.length, 500))
    assert np.max(np.abs(kappa)) > 1.0  # a curved path, with a sign change (an S)
    assert kappa.min() < 0 < kappa.max()
    assert abs(kappa[0]) < 1e-9 and abs(kappa[-1]) < 1e-9  # natural ends


def test_closest_point_distance(model):
    path = model.path
    s = np.linspace(0.05, path.length - 0.05, 40)
    p, d1, _ = path.tip_derivatives(s)
    normal = np.stack([-d1[:, 1], d1[:, 0]], axis=-1)
    offset = 1e-3 * np.sin(np.arange(len(s)))  # ±1 mm, both sides
    pts = p + offset[:, None] * normal
    assert np.allclose(path.distance_to_path(pts), np.abs(offset), atol=1e-9)
    assert np.allclose(path.closest_s(pts), s, atol=1e-6)


def _with_waypoints(waypoints, **extra):
    data = to_dict(load_config())
    data["path"]["waypoints"] = waypoints
    data["path"].update(extra)
    return build_model(config_from_dict(data))


def test_path_out_of_workspace_is_refused_with_where():
    with pytest.raises(PathError, match=r"leaves the workspace at s=(\S+) m \(tip \[(\S+), (\S+)\]") as err:
        _with_waypoints([[-0.3, 0.5], [0.0, 0.6], [0.3, 1.2], [0.4, 0.5]])
    s, x, y = map(float, re.search(r"s=(\S+) m \(tip \[(\S+), (\S+)\]", str(err.value)).groups())
    assert 0.0 < s < 1.0 and x**2 + y**2 > 0.8**2  # the named place is really out of reach


def test_path_near_singularity_is_refused_with_where():
    # the tip dips towards the base line, where the distal links fold onto each other
    # (0.25 rad from the parallel singularity at (0, 0.12) m); ask for a 0.5 rad margin
    with pytest.raises(PathError, match=r"within 0\.2\d\d rad of a singular configuration at s="):
        _with_waypoints([[-0.3, 0.5], [0.0, 0.12], [0.3, 0.5]], min_singularity_margin=0.5)


def test_coincident_waypoints_are_refused():
    with pytest.raises(PathError, match=r"waypoints\[2\]: coincides with waypoint 1"):
        _with_waypoints([[-0.3, 0.5], [0.0, 0.55], [0.0, 0.55], [0.3, 0.5]])


def test_joint_angles_are_continuous_where_the_ik_angle_wraps():
    # the tip passes left of motor 1 across the base line: atan2 wraps there by 2π
    model = _with_waypoints([[-0.5, 0.15], [-0.55, 0.0], [-0.5, -0.15]])
    s = np.linspace(0.0, model.path.length, 400)
    smp = model.path.sample(s)
    step = np.abs(np.diff(smp.theta, axis=0)).max()
    assert step < 5 * np.abs(smp.dtheta).max() * (s[1] - s[0])  # no 2π jump, only the slope
    assert np.max(np.abs(model.arm.forward_kinematics(smp.theta) - smp.tip)) < 1e-12
    # any s, sampled alone, lands on the same branch as in the dense sweep
    assert np.allclose(model.path.sample(s[::37]).theta, smp.theta[::37], atol=1e-12)
