"""Path shapes that break parameterisers (`core/studies/hard_paths.py`), on the UR5.

Each shape is planned by each method of METHODS and its trajectory sampled at 1 kHz; at every
sample the torque of an independent `pinocchio.rnea` on (θ, θ̇, θ̈) and the joint velocity θ̇
must keep the limits the shape is planned under, and the motion must run rest to rest from
the path's first waypoint to its last.

Tolerance: 1e-3 of each limit for ni, which checks the torque inside its cells; 2e-3 for
toppra, which enforces the limits at its grid nodes only (N >= 1000 intervals): between two
nodes its first-order scheme may overshoot by O(h), and 2/N at N = 1000 is the allowance. A
shape on which a method exceeds it is marked xfail (strict) with the
measured excess, so that the mark goes once the method keeps the limit.
"""

from types import SimpleNamespace

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")
pytest.importorskip("toppra")

from toc_ros.core.model.serial_arm import SerialArm  # noqa: E402
from toc_ros.core.studies.hard_paths import HARD_PATHS  # noqa: E402
from toc_ros.core.studies.planners import planner  # noqa: E402

TOL = {"ni": 1e-3, "toppra": 2e-3}  # relative to each limit (module docstring)
METHODS = ("ni", "toppra")
# (method, shape): the measured excess at the 1 kHz samples that makes the case fail
BROKEN = {
    ("toppra", "returns_near_start"): "toppra's torque reaches 1.0101 x the limit (joint 1, t = 25 ms): "
                                      "its collocation keeps the limits at the start of each piece only",
    ("toppra", "u_turn"): "toppra's torque reaches 1.0082 x the limit (joint 1) at the turn, where its "
                          "constant-s̈ pieces switch from -780 to +581 rad/s² between two nodes",
    ("toppra", "near_stop"): "toppra's torque reaches 1.815 x the limit (joint 1) where |f'| falls to "
                             "1.1e-3; at a piece's end node the excess is 3.17 x",
}


def cases():
    for method in METHODS:
        for name in HARD_PATHS:
            reason = BROKEN.get((method, name))
            marks = [pytest.mark.xfail(reason=reason, strict=True)] if reason else []
            yield pytest.param(method, name, marks=marks, id=f"{method}-{name}")


@pytest.fixture(scope="module")
def ur5():
    return SerialArm.from_robot("ur5")


@pytest.mark.parametrize("method,name", list(cases()))
def test_limits_hold_at_every_1khz_sample(ur5, method, name):
    hard = HARD_PATHS[name](ur5)
    model = SimpleNamespace(config=None, arm=ur5, path=hard.path)
    traj = planner(method)(model, hard.limits, hard.grid_points).trajectory
    assert np.allclose(np.diff(traj.t), 1e-3, rtol=0, atol=1e-12)
    # rest to rest, from the first waypoint to the last
    np.testing.assert_allclose(traj.theta[0], hard.path.waypoints[0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(traj.theta[-1], hard.path.waypoints[-1], rtol=0, atol=1e-9)
    assert np.all(traj.theta_dot[[0, -1]] == 0.0)
    tau = np.array([pin.rnea(ur5.model, ur5.data, q, qd, qdd)
                    for q, qd, qdd in zip(traj.theta, traj.theta_dot, traj.theta_ddot)])
    tmin, tmax = np.asarray(hard.limits.torque_min), np.asarray(hard.limits.torque_max)
    ratio = np.maximum(tau / tmax, tau / tmin)
    k, j = np.unravel_index(np.argmax(ratio), ratio.shape)
    assert ratio[k, j] <= 1.0 + TOL[method], (f"torque {ratio[k, j]:.5f} x the limit on joint {j + 1} at "
                                      f"t = {traj.t[k]:.3f} s")
    vmax = np.asarray(hard.limits.velocity_max)
    v = np.abs(traj.theta_dot) / vmax
    k, j = np.unravel_index(np.argmax(v), v.shape)
    assert v[k, j] <= 1.0 + TOL[method], (f"velocity {v[k, j]:.5f} x the limit on joint {j + 1} at "
                                  f"t = {traj.t[k]:.3f} s")
