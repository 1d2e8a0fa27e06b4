"""The paths' piecewise cubics (core/model/spline.py) against scipy.interpolate's, an independent
implementation of the same interpolants, and against the conditions that define them."""

import numpy as np
import pytest
from scipy.interpolate import CubicHermiteSpline, CubicSpline

from toc_ros.core.model.spline import hermite, natural_spline

RTOL = 1e-12  # of the largest value of each derivative over the points


def _knots(rng, k):
    return np.cumsum(rng.uniform(0.01, 1.0, k))


@pytest.mark.parametrize("k", [2, 3, 5, 50, 5000])
@pytest.mark.parametrize("shape", [(), (6,)])
def test_natural_spline_equals_scipy_inside_and_beyond_the_knots(k, shape):
    rng = np.random.default_rng(k)
    x = _knots(rng, k)
    y = rng.normal(size=(k, *shape))
    ours, ref = natural_spline(x, y), CubicSpline(x, y, bc_type="natural")
    at = rng.uniform(x[0] - 0.5, x[-1] + 0.5, size=(200, 3))  # any shape of points
    for nu in (0, 1, 2):
        want = ref(at, nu)
        got = ours.derivative(nu)(at) if nu else ours(at)
        assert got.shape == want.shape
        assert np.max(np.abs(got - want)) <= RTOL * max(np.max(np.abs(want)), 1.0)


def test_natural_spline_interpolates_is_c2_and_has_zero_curvature_at_both_ends():
    rng = np.random.default_rng(7)
    x = _knots(rng, 9)
    y = rng.normal(size=(9, 2))
    sp = natural_spline(x, y)
    d2 = sp.derivative(2)
    assert np.allclose(sp(x), y, rtol=0, atol=1e-13)
    # each inner knot: the end of the piece before it and the start of the one after it
    # (from the coefficients c3..c0 of x - x_i) agree in value, slope and curvature
    c3, c2, c1, c0 = sp.c[:, :-1]  # the pieces before the inner knots
    n2, n1, n0 = sp.c[1:, 1:]  # the pieces after them
    h = np.diff(x)[:-1, None]
    assert np.allclose(((c3 * h + c2) * h + c1) * h + c0, n0, rtol=0, atol=1e-12)
    assert np.allclose((3 * c3 * h + 2 * c2) * h + c1, n1, rtol=0, atol=1e-11)
    assert np.allclose(6 * c3 * h + 2 * c2, 2 * n2, rtol=0, atol=1e-10)
    assert np.allclose(d2(x[[0, -1]]), 0.0, atol=1e-12)


def test_hermite_equals_scipy_and_takes_the_given_slopes():
    rng = np.random.default_rng(3)
    x = _knots(rng, 40)
    y, m = rng.normal(size=40), rng.normal(size=40)
    ours, ref = hermite(x, y, m), CubicHermiteSpline(x, y, m)
    at = rng.uniform(x[0], x[-1], 500)
    for nu in (0, 1, 2):
        want = ref(at, nu)
        got = ours.derivative(nu)(at) if nu else ours(at)
        assert np.max(np.abs(got - want)) <= RTOL * max(np.max(np.abs(want)), 1.0)
    assert np.allclose(ours.derivative(1)(x), m, rtol=0, atol=1e-12)


@pytest.mark.parametrize("x, y", [([0.0], [1.0]), ([0.0, 1.0, 1.0], [1.0, 2.0, 3.0]), ([0.0, 1.0], [1.0])])
def test_natural_spline_refuses_fewer_than_two_or_unordered_knots(x, y):
    with pytest.raises(ValueError, match="natural_spline: expected k >= 2 increasing knots"):
        natural_spline(x, y)
