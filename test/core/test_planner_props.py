"""Property tests over random smooth joint-space paths of a vertical two-link arm.

For each path: the samples respect the limits (inverse dynamics recomputed), some joint is
at a limit almost everywhere, ni agrees with toppra (a different algorithm: reachability
analysis, first order), and the time does not change when the path is run backwards
(without friction the reversed motion is the time-reversed optimum).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from planner_toys import PolyPath, Serial2R, ToyModel, limits

from toc_ros.core.planner import limit_usage, plan

LIMITS = limits((-30.0, -12.0), (30.0, 12.0))  # the arm needs up to 19.6 and 4.9 N m to hold still

paths = st.builds(
    lambda q0, c1, c2, c3: (q0, np.array([c1, c2, c3])),
    st.tuples(st.floats(-1.5, 1.5), st.floats(-1.5, 1.5)),
    st.tuples(st.floats(0.5, 2.0), st.floats(-2.0, 2.0)),
    st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0)),
    st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5)),
)

SETTINGS = settings(max_examples=12, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow])


def make(q0, coef, reverse=False):
    if reverse:  # θ_r(s) = θ(1 - s) = Σ c_k (1 - s)^k, again a polynomial in s
        full = np.vstack([q0, coef])
        rev = sum(np.outer(np.polynomial.polynomial.polypow([1.0, -1.0], k, maxpower=3).tolist()
                           + [0.0] * (3 - k), ck) for k, ck in enumerate(full))
        q0, coef = rev[0], rev[1:]
    return ToyModel(Serial2R(), PolyPath(q0, coef, 1.0))


def moving(q0, coef):
    """Keep paths on which some joint moves everywhere (|θ′| >= 0.3 rad/m): no joint-space cusp."""
    s = np.linspace(0.0, 1.0, 201)[:, None]
    fp = coef[0] + 2 * coef[1] * s + 3 * coef[2] * s**2
    return np.min(np.max(np.abs(fp), axis=1)) >= 0.3


@SETTINGS
@given(paths.filter(lambda p: moving(*p)))
def test_random_paths_limits_saturation_and_toppra(path):
    model = make(*path)
    res = plan(model, limits=LIMITS, grid_points=400)
    tr = res.trajectory
    tau = model.arm.inverse_dynamics(tr.theta, tr.theta_dot, tr.theta_ddot)
    usage = limit_usage(tr, LIMITS, torque=tau)
    assert usage["max_torque_ratio"] <= 1.001
    assert usage["saturated_fraction"] >= 0.97
    assert tr.meta["interior_max_torque_ratio"] <= 1.001  # between the samples too
    ref = plan(model, limits=LIMITS, grid_points=1600, method="toppra")
    assert res.motion_time == pytest.approx(ref.motion_time, rel=2e-3)


@SETTINGS
@given(paths.filter(lambda p: moving(*p)))
def test_random_paths_time_is_reversible(path):
    forward = plan(make(*path), limits=LIMITS, grid_points=400).motion_time
    backward = plan(make(*path, reverse=True), limits=LIMITS, grid_points=400).motion_time
    assert forward == pytest.approx(backward, rel=2e-4)
