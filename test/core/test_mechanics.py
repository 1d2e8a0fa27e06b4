"""The integrator's inlined friction steps against its general segmented step."""

import numpy as np
import pytest

from toc_ros.core.plant.mechanics import ArmIntegrator
from toc_ros.core.plant.plant import Plant


def _commands(n):
    """Torques (N m): both joints driven and reversing; then torques inside both break-away
    bands until friction has stopped and holds both; then one joint driven while the other's
    torque stays inside its band, either way round."""
    t = np.arange(n) * 1e-3
    c = np.stack([6.0 * np.sin(2 * np.pi * 3.0 * t), 5.0 * np.cos(2 * np.pi * 2.0 * t) - 1.0], 1)
    c[(t > 0.15) & (t < 0.50)] = (-1.0, 0.5)
    c[(t > 0.50) & (t < 0.65), 1] = 0.2
    c[(t > 0.65) & (t < 0.90), 0] = 1.0
    return c


@pytest.mark.parametrize("level", ["friction", "full"])
def test_fast_paths_equal_the_general_step(model, level, monkeypatch):
    theta0 = model.path.joint([0.5 * model.path.length])[0]
    calls = {"n": 0}
    general = ArmIntegrator._segments

    def counted(self, *args):
        calls["n"] += 1
        return general(self, *args)

    monkeypatch.setattr(ArmIntegrator, "_segments", counted)
    runs = {}
    for fast in (False, True):
        p = Plant(model, level=level, mode="torque")
        p.mech.fast_paths = fast
        p.reset(theta0, (0.4, -0.3))
        calls["n"] = 0
        rows, directions = [], set()
        for c in _commands(900):
            m = p.step(c)
            rows.append(np.r_[m.theta, m.theta_dot, m.torque])
            directions.add(tuple(p.mech.direction))
        runs[fast] = (np.array(rows), p.energy(), calls["n"])
    (slow, e_slow, n_slow), (quick, e_quick, n_quick) = runs[False], runs[True]
    # every case met: both moving, one held either way, both held
    assert {(0, 0)} < directions and any(d[0] == 0 < abs(d[1]) for d in directions) \
        and any(d[1] == 0 < abs(d[0]) for d in directions)
    assert np.array_equal(slow, quick)
    assert e_slow == e_quick
    assert n_slow == 9000 and n_quick < 0.05 * n_slow  # the fast paths did the work


def test_fast_paths_equal_the_general_step_under_the_current_limiter(model):
    """Bang-bang commands of twice the rated torque (full level, the limiter acting in a
    quarter of the periods or more): the inlined steps still give the general step's
    trajectory exactly."""
    theta0 = model.path.joint([0.5 * model.path.length])[0]
    runs = []
    for fast in (False, True):
        p = Plant(model, level="full", mode="torque")
        p.mech.fast_paths = fast
        p.reset(theta0)
        rows = []
        for k in range(300):
            s = 60.0 if (k // 30) % 2 == 0 else -60.0
            m = p.step((s, -s))
            rows.append(np.r_[m.theta, m.theta_dot, m.torque])
        runs.append((np.array(rows), p.energy(), m.limited.copy()))
    assert np.array_equal(runs[0][0], runs[1][0]) and runs[0][1] == runs[1][1]
    assert np.array_equal(runs[0][2], runs[1][2]) and np.all(runs[1][2] > 300 // 4)
