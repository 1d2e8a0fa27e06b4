"""The integrator's compiled kernel against its interpreted form, through every stick/slip
case and under the current limiter."""

import numpy as np
import pytest

from toc_ros.core.plant.mechanics import TH1, TH2, W1, W2, ArmIntegrator, advance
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


def _twin_run(p, theta0, theta_dot0, commands):
    """The plant stepped on `commands` beside a twin `ArmIntegrator` advanced by the
    interpreted `advance` (its sub-kernels compiled) on the torques the plant's arm received;
    returns both trajectories (θ, θ̇), the directions seen and the twins' friction work."""
    twin = ArmIntegrator(p.arm, p.friction)
    p.reset(theta0, theta_dot0)
    twin.reset(theta0, theta_dot0)
    compiled, interpreted, directions = [], [], set()
    for c in commands:
        p.step(c)
        advance.py_func(twin.state, twin.directions, p.step_torques.copy(), p.period, twin.fast.params,
                        twin.friction_params, twin.friction is not None)
        compiled.append(p.mech.state[[TH1, TH2, W1, W2]].copy())
        interpreted.append(twin.state[[TH1, TH2, W1, W2]].copy())
        assert p.mech.direction == twin.direction
        directions.add(tuple(p.mech.direction))
    return np.array(compiled), np.array(interpreted), directions, (p.mech.friction_work, twin.friction_work)


@pytest.mark.parametrize("level", ["friction", "full"])
def test_the_compiled_step_is_the_interpreted_step_in_every_stick_slip_case(model, level):
    theta0 = model.path.joint([0.5 * model.path.length])[0]
    p = Plant(model, level=level, mode="torque")
    compiled, interpreted, directions, (wf, wf_twin) = _twin_run(p, theta0, (0.4, -0.3), _commands(900))
    # every case met: both moving, one held either way, both held
    assert {(0, 0)} < directions and any(d[0] == 0 < abs(d[1]) for d in directions) \
        and any(d[1] == 0 < abs(d[0]) for d in directions)
    np.testing.assert_allclose(compiled, interpreted, rtol=1e-12, atol=0.0)
    assert wf == pytest.approx(wf_twin, rel=1e-12)


def test_the_compiled_step_is_the_interpreted_step_under_the_current_limiter(model):
    """Bang-bang commands of twice the rated torque (full level, the limiter acting in a
    quarter of the periods or more)."""
    theta0 = model.path.joint([0.5 * model.path.length])[0]
    p = Plant(model, level="full", mode="torque")
    commands = [(60.0, -60.0) if (k // 30) % 2 == 0 else (-60.0, 60.0) for k in range(300)]
    compiled, interpreted, _, _ = _twin_run(p, theta0, (0.0, 0.0), commands)
    np.testing.assert_allclose(compiled, interpreted, rtol=1e-12, atol=0.0)
    assert np.all(np.array(p.limited) > 300 // 4)
