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


EPS = np.finfo(float).eps


def away_from_knots(path, s, gap):
    """The s farther than `gap` from every inner spline knot: the path is C2, so P‴ and f‴ jump
    at the knots and a difference quotient straddling one loses its smooth error expansion."""
    return s[np.min(np.abs(s[:, None] - path.knots_s[None, 1:-1]), axis=1) > gap]


def higher_derivatives(second, s, d=1e-4):
    """Third and fourth derivatives (sup norms) from central differences of an analytic second
    derivative `second(s)`, on points s away from the knots by more than d."""
    lo, mid, hi = second(s - d), second(s), second(s + d)
    return np.abs((hi - lo) / (2 * d)).max(), np.abs((hi - 2 * mid + lo) / d**2).max()


def fd_errors(value, first, second, s, h):
    """Max errors of the central first and second differences of value(s) at step h."""
    v0, vp, vm = value(s), value(s + h), value(s - h)
    return (np.abs(first - (vp - vm) / (2 * h)).max(),
            np.abs(second - (vp - 2 * v0 + vm) / h**2).max())


def test_unit_speed_and_tip_derivatives(model):
    path = model.path
    s = np.linspace(0.001, path.length - 0.001, 300)
    _, d1, _ = path.tip_derivatives(s)
    assert np.allclose(np.linalg.norm(d1, axis=-1), 1.0, atol=1e-9)
    # Away from the knots P is smooth, and the central differences of tip(s) err by
    # h²/6 |P‴| and h²/12 |P⁗| (+ roundoff 2 eps |P|/h and 4 eps |P|/h²), with P‴, P⁗ taken
    # from the analytic d²P/ds² on a dense grid; the errors must also fall as h² (ratio 4 per
    # halving), which they do not if tip() and tip_derivatives() disagree by a slope error.
    h = 1e-4
    s = away_from_knots(path, s, 10 * h)
    dense = away_from_knots(path, np.linspace(0.001, path.length - 0.001, 20001), 2e-4)
    p3, p4 = higher_derivatives(lambda x: path.tip_derivatives(x)[2], dense)
    p, d1, d2 = path.tip_derivatives(s)
    scale = np.abs(p).max()
    e1, e2 = fd_errors(path.tip, d1, d2, s, h)
    e1_half, e2_half = fd_errors(path.tip, d1, d2, s, h / 2)
    assert e1 <= 1.01 * h**2 / 6 * p3 + 2 * EPS * scale / h
    assert e2 <= 1.01 * h**2 / 12 * p4 + 4 * EPS * scale / h**2
    assert 3.8 < e1 / e1_half < 4.2 and 3.8 < e2 / e2_half < 4.2


def test_joint_derivatives_match_finite_differences(model):
    path = model.path
    # f = IK∘P is smooth between the knots; the same bounds as for the tip, with f‴, f⁗ from
    # the analytic f″ on a dense grid, and second order under halving h
    h = 1e-4
    s = away_from_knots(path, np.linspace(0.01, path.length - 0.01, 200), 10 * h)
    dense = away_from_knots(path, np.linspace(0.01, path.length - 0.01, 20001), 2e-4)
    f3, f4 = higher_derivatives(lambda x: path.sample(x).ddtheta, dense)
    smp = path.sample(s)
    scale = np.abs(smp.theta).max()
    e1, e2 = fd_errors(path.joint, smp.dtheta, smp.ddtheta, s, h)
    e1_half, e2_half = fd_errors(path.joint, smp.dtheta, smp.ddtheta, s, h / 2)
    assert e1 <= 1.01 * h**2 / 6 * f3 + 2 * EPS * scale / h
    assert e2 <= 1.01 * h**2 / 12 * f4 + 4 * EPS * scale / h**2
    assert 3.8 < e1 / e1_half < 4.2 and 3.8 < e2 / e2_half < 4.2
    # the joint path really is the inverse kinematics of the tip path
    assert np.max(np.abs(model.arm.forward_kinematics(smp.theta) - smp.tip)) < 1e-12


def test_curvature_is_continuous_at_knots_and_not_straight(model):
    path = model.path
    inner = path.knots_s[1:-1]
    # a continuous κ differs across a knot by at most 2δ |κ′|max at offsets ±δ, so the jump
    # shrinks tenfold with δ; a discontinuity would keep its size. |κ′| is bounded by one-sided
    # differences of κ next to each knot (one side's κ′ may jump there: the path is C2).
    d = 1e-7

    def jump(delta):
        return np.abs(path.curvature(inner + delta) - path.curvature(inner - delta))

    slope = np.max([np.abs(path.curvature(inner + side * 2e-6) - path.curvature(inner + side * 1e-6)) / 1e-6
                    for side in (-1, 1)], axis=0)
    assert np.all(jump(d) <= 1.01 * 2 * d * slope + 1e-9)
    assert np.all(np.abs(jump(d) / jump(d / 10) - 10) < 0.5)
    kappa = path.curvature(np.linspace(0, path.length, 500))
    assert np.max(np.abs(kappa)) > 1.0  # a curved path, bending both ways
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
