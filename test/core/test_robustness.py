"""The robustness study's random paths and its bookkeeping (with stand-in planners: no planning)."""

from types import SimpleNamespace

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

pytest.importorskip("pinocchio")

from toc_ros.core.errors import InputError, PlanningError  # noqa: E402
from toc_ros.core.model.serial_arm import SerialArm  # noqa: E402
from toc_ros.core.studies.robustness import failure_key, random_path, robustness  # noqa: E402


@pytest.fixture(scope="module")
def panda():
    return SerialArm.from_robot("panda")


def leaves_limits(w, lo, hi):
    """Whether the natural spline through w (chord-length parameter) leaves [lo, hi] (200 samples
    per piece)."""
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(w, axis=0), axis=1))])
    ss = np.concatenate([np.linspace(a, b, 200, endpoint=False) for a, b in zip(s[:-1], s[1:])])
    q = CubicSpline(s, w, bc_type="natural")(ss)
    return bool(np.any((q < lo) | (q > hi)))


def test_paths_are_reproducible_and_redraws_counted(panda):
    """Path i comes from default_rng([seed, robot, i]); each redraw was a spline leaving the
    limits, and the path kept is the next draw, inside the shrunk box with 3 to 8 waypoints."""
    lo, hi, margin = panda.position_lower, panda.position_upper, 0.02
    span = hi - lo
    redrawn = 0
    for i in range(40):
        path, redraws = random_path(panda, 7, 1, i, margin)
        rng = np.random.default_rng([7, 1, i])
        for d in range(redraws + 1):
            k = int(rng.integers(3, 9))
            w = rng.uniform(lo + margin * span, hi - margin * span, size=(k, 7))
            if d < redraws:
                assert leaves_limits(w, lo, hi)
        np.testing.assert_array_equal(path.waypoints, w)
        assert 3 <= len(w) <= 8
        assert np.all(w >= lo + margin * span) and np.all(w <= hi - margin * span)
        redrawn += redraws
    assert redrawn > 0  # the Panda's narrow limits make some splines overshoot at this margin


def test_failures_times_and_relative_difference():
    """Stand-ins: the method fails on 3-waypoint paths (PlanningError naming s) and takes
    T = 2.2 L otherwise, the reference T = 2 L: the relative difference is 0.1 on every path
    where both succeed, and the failures count as one kind. Its trajectory exceeds the torque
    limit by 1 % on the 4-waypoint paths."""
    arm = SerialArm.from_robot("ur5")

    def method(model, limits, grid_points):
        if len(model.path.waypoints) == 3:
            raise PlanningError(f"no way at s={model.path.length / 3:.4f} m on joint 2")
        over = 1.01 if len(model.path.waypoints) == 4 else 0.5  # x the torque limit, on joint 1
        torque = np.array([[over * limits.torque_max[0]] + [0.0] * 5])
        traj = SimpleNamespace(torque=torque, theta_dot=np.zeros((1, 6)))
        return SimpleNamespace(motion_time=2.2 * model.path.length, trajectory=traj)

    def reference(model, limits, grid_points):
        return SimpleNamespace(motion_time=2.0 * model.path.length)

    out = robustness(("ur5",), paths=30, method=method, reference=(reference, 500), progress=None,
                     arms={"ur5": arm})["ur5"]
    threes = sum(len(random_path(arm, 0, 0, i)[0].waypoints) == 3 for i in range(30))
    assert 0 < threes < 30
    assert out["succeeded"] == 30 - threes
    assert out["failures"] == {"PlanningError": {"no way at s=# m on joint #": threes}}
    assert out["reference"]["succeeded"] == 30
    d = out["relative_difference"]
    assert d["count"] == 30 - threes
    assert d["median"] == pytest.approx(0.1, abs=1e-12) and d["max_abs"] == pytest.approx(0.1, abs=1e-12)
    lengths = [random_path(arm, 0, 0, i)[0].length for i in range(30)]
    times = [2.2 * length for length, row in zip(lengths, out["per_path"]) if "failure" not in row]
    assert out["motion_time_s"]["max"] == pytest.approx(max(times), rel=1e-12)
    fours = sum(len(random_path(arm, 0, 0, i)[0].waypoints) == 4 for i in range(30))
    assert fours > 0
    torque = out["limits"]["max_torque_ratio"]
    assert torque["max"] == pytest.approx(1.01, rel=1e-12)
    assert (torque["paths_over"], torque["paths"]) == (fours, 30 - threes)
    assert out["per_path"][torque["path"]]["waypoints"] == 4
    assert out["limits"]["max_velocity_ratio"]["max"] == 0.0


def test_failure_key_masks_numbers():
    assert failure_key(ValueError("x at s=1.25e-3 m, joint 4")) == ("ValueError", "x at s=# m, joint #")


@pytest.mark.parametrize("kwargs,match", [({"paths": 0}, "paths: expected an integer >= 1"),
                                          ({"method": "rk4"}, "method: expected one of ni, toppra"),
                                          ({"margin": 0.5}, r"margin: expected a fraction in \[0, 0.5\)")])
def test_bad_arguments(kwargs, match):
    with pytest.raises(InputError, match=match):
        robustness(("ur5",), **{"paths": 1, "progress": None, **kwargs})
