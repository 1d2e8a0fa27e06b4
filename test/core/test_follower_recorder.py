"""The node graph's core helpers against the offline runner they split up.

- `ReferenceFollower` driven tick by tick gives exactly the commands and states of
  `run_closed_loop` on the same plant (same calls, same order);
- `RunRecorder` fed those records out of order rebuilds the same RunResult, hence the same
  metrics; a missing sample is named;
- `PeriodStats` on tick times with known errors.
"""

import numpy as np
import pytest
from linear_loop_plant import LinearPlant, bang_bang

from toc_ros.core.config import PreshaperConfig
from toc_ros.core.control.controller import PDController, PDGains
from toc_ros.core.control.follower import ReferenceFollower
from toc_ros.core.control.preshaper import DriverGains, Preshaper
from toc_ros.core.errors import ConfigError, InputError
from toc_ros.core.sim.recorder import RunRecorder
from toc_ros.core.sim.runner import run_closed_loop
from toc_ros.core.sim.timing import PeriodStats

T = 1e-3
GAINS = PDGains([150.0, 120.0], [0.2, 0.3], [np.inf, np.inf])


@pytest.fixture(scope="module")
def reference():
    traj = bang_bang(300)
    shaper = Preshaper(PreshaperConfig(), DriverGains([2.0, 2.0], [1.0, 1.0], [10.0, 10.0]), GAINS, T)
    return traj, shaper.shape(traj, 0.05)


def follow(reference, plant):
    """The distributed loop's order on one process: reset, then per state tick and step."""
    f = ReferenceFollower(PDController(GAINS, T), start_tolerance=0.01)  # y_0 = θ_d,0 + z_0
    m = plant.reset(reference.theta_d[0])
    f.start(reference.y, f.start_index(reference.y, m.position, m.velocity))
    states, commands = [m], []
    while not f.finished:
        commands.append(f.tick(m.position))
        m = plant.step(commands[-1])
        states.append(m)
    return states, np.array(commands)


def test_follower_reproduces_the_offline_runner_exactly(reference):
    traj, ref = reference
    run = run_closed_loop(None, traj, ref, LinearPlant(period=T), PDController(GAINS, T))
    states, commands = follow(ref, LinearPlant(period=T))
    assert np.array_equal(commands, run.command)
    assert np.array_equal(np.array([s.theta for s in states]), run.theta)


def test_follower_start_rejoin_and_reasons(reference):
    _, ref = reference
    f = ReferenceFollower(PDController(GAINS, T), start_tolerance=1e-3, rejoin_speed=0.05)
    away = ref.y[0] + [0.01, 0.0]
    with pytest.raises(InputError, match=r"first point .* rad is \[0\.01, 0\.0\] rad from the arm .*"
                                         r"start tolerance 0\.001 rad"):
        f.start_index(ref.y, away, [0.0, 0.0])
    # a moving arm rejoins at the sample whose nominal position it is at, not the nearest y
    k = 150
    moving = ref.theta_dot_d[k]
    assert f.start_index(ref.y, ref.theta_d[k], moving, nominal=ref.theta_d) == k
    with pytest.raises(InputError):
        f.start_index(ref.y, ref.theta_d[k], moving, rejoin=False)
    f.start(ref.y, k)
    f.tick(ref.theta_d[k])
    assert f.index == k + 1 and np.array_equal(f.current, ref.y[k])
    f.tick(ref.theta_d[k], index=len(ref.y) + 5)  # real time: the sample due now; held past the end
    assert f.finished and np.array_equal(f.current, ref.y[-1])
    with pytest.raises(ConfigError, match="start_tolerance"):
        ReferenceFollower(PDController(GAINS, T), start_tolerance=0.0)


def test_recorder_rebuilds_the_run_from_records_in_any_order(reference):
    traj, ref = reference
    run = run_closed_loop(None, traj, ref, LinearPlant(period=T), PDController(GAINS, T))
    start = 5_000_000_000  # the motion starts 5 s into the simulation
    rec = RunRecorder(len(ref), T, start)
    records = []
    for k in range(len(run.t)):
        ns = start + k * 1_000_000
        torque = run.torque[k - 1] if k else np.zeros(2)
        sat = run.saturated[k - 1] if k else np.zeros(2, bool)
        records.append(("s", ns, run.theta[k], run.theta_dot[k], torque, sat))
        if k < len(run.command):
            records.append(("t", k, ns, run.reference[k], run.command[k], np.zeros(2, bool), run.position[k],
                            run.velocity[k]))
    last = records.pop()  # the final sample: the motion is not complete without it
    rng = np.random.default_rng(3)
    for i in rng.permutation(len(records)):
        r = records[i]
        (rec.add_sample if r[0] == "s" else rec.add_tick)(*r[1:])
    assert not rec.complete
    rec.add_sample(*last[1:])
    assert rec.complete and rec.progress() == 1.0
    got = rec.result(None, traj.duration)
    np.testing.assert_allclose(got.t, run.t, atol=1e-12)
    for name in ("theta", "theta_dot", "torque", "command", "saturated"):
        assert np.array_equal(getattr(got, name), getattr(run, name)), name
    # the last sample answers no tick: it repeats the last tick's reference and encoder reading
    assert np.array_equal(got.reference[:-1], run.reference[:-1])
    assert np.array_equal(got.position[:-1], run.position[:-1])


def test_recorder_names_a_missing_sample(reference):
    _, ref = reference
    rec = RunRecorder(len(ref), T, 0)
    for k in range(len(ref) + 1):
        if k != 17:
            rec.add_sample(k * 1_000_000, np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2, bool))
        if k < len(ref):
            rec.add_tick(k, k * 1_000_000, np.zeros(2), np.zeros(2), np.zeros(2, bool))
    assert rec.complete
    with pytest.raises(InputError, match=r"1 of \d+ samples missing, first at t = 0\.0170 s"):
        rec.result(None, 0.1)
    assert len(rec.result(None, 0.1, lockstep=False).t) == len(ref)  # real time: as they came


def test_period_stats_median_p99_max_and_overruns():
    s = PeriodStats(1e-3)
    t = np.arange(1001) * 1e-3
    t[500] += 0.4e-3           # one tick 400 µs late: intervals +400 µs and -400 µs
    for k, tk in enumerate(t):
        s.tick(tk, lateness=tk - k * 1e-3)
    s.tick(t[-1] + 3e-3, lateness=2e-3)  # two slots missed: an overrun
    out = s.summary()
    assert out["ticks"] == 1002 and out["overruns"] == 1
    assert out["median_period_error_us"] == pytest.approx(0.0, abs=1e-6)
    assert out["max_period_error_us"] == pytest.approx(2000.0, abs=1e-6)
    assert out["p99_period_error_us"] < 1.0  # 3 of 1001 intervals are off
