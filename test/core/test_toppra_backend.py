"""toppra on n joints: torque, joint velocity and joint acceleration limits on the UR5.

The solution is checked at the grid nodes, where toppra enforces its constraints: the torque by
Pinocchio's RNEA called here on q = f(s_k), q̇ = f′ṡ_k, q̈ = f′u_k + f″ṡ_k² (not through the
planner's coefficients), the velocity and acceleration from the same q̇, q̈. toppra's own
tolerance: it backs ṡ² off by 1e-8 per node and its Seidel solver keeps each row to ~1e-9
(measured violations on this path: below 1e-7 relative), so the limits must hold to 1e-6 of
each limit.
"""

from types import SimpleNamespace

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")
pytest.importorskip("toppra")

from toc_ros.core.errors import InputError  # noqa: E402
from toc_ros.core.model.joint_path import JointPath  # noqa: E402
from toc_ros.core.model.serial_arm import SerialArm  # noqa: E402
from toc_ros.core.planner.grid import path_grid  # noqa: E402
from toc_ros.core.planner.toppra_backend import solve_toppra  # noqa: E402

TOL = 1e-6  # relative to each limit: toppra's tolerance (module docstring)
N = 1000
# five waypoints well inside the UR5's joint limits (rad)
WAYPOINTS = np.array([[0.0, -1.5, 1.2, -1.0, -1.5, 0.0],
                      [0.6, -1.2, 0.8, -1.3, -1.2, 0.5],
                      [1.2, -0.9, 0.4, -1.6, -0.9, 1.0],
                      [1.6, -1.3, 0.9, -1.2, -1.4, 0.6],
                      [2.0, -1.8, 1.5, -0.8, -1.8, 0.2]])


@pytest.fixture(scope="module")
def ur5():
    arm = SerialArm.from_robot("ur5")
    path = JointPath(WAYPOINTS, arm.position_lower, arm.position_upper, arm.joint_names)
    model = SimpleNamespace(config=None, arm=arm, path=path)
    return model, path_grid(model, N)


def node_states(model, grid, x, u):
    """q̇, q̈ and the RNEA torque at the nodes 0..M-2, each the start of a constant-u piece."""
    q, d1, d2 = grid.theta[:-1], grid.dtheta[:-1], grid.ddtheta[:-1]
    xk = x[:-1]
    qd = d1 * np.sqrt(xk)[:, None]
    qdd = d1 * u[:, None] + d2 * xk[:, None]
    arm = model.arm
    tau = np.array([pin.rnea(arm.model, arm.data, a, b, c) for a, b, c in zip(q, qd, qdd)])
    return qd, qdd, tau


def test_torque_velocity_and_acceleration_limits_hold_at_the_nodes(ur5):
    model, grid = ur5
    arm = model.arm
    tmax, vmax, amax = arm.effort_limit, arm.velocity_limit, np.full(6, 8.0)
    x, cols = solve_toppra(model, grid, -tmax, tmax, velocity_max=vmax, acceleration_max=amax)
    qd, qdd, tau = node_states(model, grid, x, cols[4])
    assert np.max(np.abs(tau) / tmax) <= 1.0 + TOL
    assert np.max(np.abs(qd) / vmax) <= 1.0 + TOL
    assert np.max(np.abs(qdd) / amax) <= 1.0 + TOL
    # 8 rad/s² is below what the torques allow on this path: the acceleration limit binds
    assert np.max(np.abs(qdd) / amax) == pytest.approx(1.0, abs=1e-3)


def test_low_velocity_limit_binds(ur5):
    """At 0.5 rad/s on every joint (a sixth of the UR5's) the cruise is velocity-limited: the
    fastest joint reaches the limit and the motion time is at least the slowest joint's
    distance over 0.5 rad/s."""
    model, grid = ur5
    tmax, v = model.arm.effort_limit, 0.5
    x, cols = solve_toppra(model, grid, -tmax, tmax, velocity_max=np.full(6, v))
    qd, _, tau = node_states(model, grid, x, cols[4])
    assert np.max(np.abs(qd)) / v == pytest.approx(1.0, abs=1e-3)
    assert np.max(np.abs(tau) / tmax) <= 1.0 + TOL
    t = np.sum(2.0 * grid.h / (np.sqrt(x[:-1]) + np.sqrt(x[1:])))
    travel = np.sum(np.abs(np.diff(grid.theta, axis=0)), axis=0)
    assert t >= travel.max() / v * (1.0 - TOL)


def test_no_velocity_limit_is_faster_than_any(ur5):
    """Leaving out a constraint can only shorten the motion; the torque alone then binds."""
    model, grid = ur5
    tmax = model.arm.effort_limit
    times = {}
    for key, vmax in (("free", None), ("inf", np.full(6, np.inf)), ("urdf", model.arm.velocity_limit)):
        x, cols = solve_toppra(model, grid, -tmax, tmax, velocity_max=vmax)
        times[key] = np.sum(2.0 * grid.h / (np.sqrt(x[:-1]) + np.sqrt(x[1:])))
        if key == "free":
            _, _, tau = node_states(model, grid, x, cols[4])
            assert np.max(np.abs(tau) / tmax) == pytest.approx(1.0, abs=1e-3)
    assert times["inf"] == pytest.approx(times["free"], rel=1e-9)
    assert times["urdf"] >= times["free"] * (1.0 - 1e-9)


@pytest.mark.parametrize("field,value,match", [
    ("velocity_max", [1.0] * 5, r"limits.velocity_max: expected 6 values"),
    ("velocity_max", [1.0, 1.0, 0.0, 1.0, 1.0, 1.0], r"limits.velocity_max\[2\]: expected a number > 0"),
    ("acceleration_max", [1.0, np.nan, 1.0, 1.0, 1.0, 1.0], r"limits.acceleration_max\[1\]: .* got nan"),
    ("acceleration_max", [-1.0] * 6, r"limits.acceleration_max\[0\]: expected a number > 0"),
])
def test_bad_joint_limits_are_refused_naming_the_field(ur5, field, value, match):
    model, grid = ur5
    tmax = model.arm.effort_limit
    with pytest.raises(InputError, match=match):
        solve_toppra(model, grid, -tmax, tmax, **{field: value})
