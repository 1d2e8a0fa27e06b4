"""`ControlSupervisor`: the controller's start, rejoin, hold, watchdog and safe-stop decisions.

The PD has K_v = 0 and no limit, so each command is K_p (y_k - p) and can be checked by hand.
Times (`now`, s) and stamps (ns) are made up by the test: the supervisor reads no clock.
"""

import numpy as np
import pytest

from toc_ros.core.control.controller import PDController, PDGains
from toc_ros.core.control.supervisor import (
    PLAN_WAIT,
    WAIT_SAY,
    ControllerSettings,
    ControlSupervisor,
    check_sample_times,
    integrate_velocities,
)
from toc_ros.core.errors import InputError

T = 1e-3
KP = np.array([10.0, 20.0])
REST = np.zeros(2)
T0 = 5_000_000_000  # the stamp of the first state, ns


def ns(k: int) -> int:
    return T0 + k * 1_000_000


def pd() -> PDController:
    return PDController(PDGains(KP, [0.0, 0.0], [np.inf, np.inf]), T)


def supervisor(timing="lockstep", may_start=None, **settings) -> ControlSupervisor:
    return ControlSupervisor(ControllerSettings(timing=timing, **settings), T, pd, may_start)


def ramp(n, start=(0.1, -0.2), step=(0.001, 0.0)):
    """Reference positions y (n, 2) moving `step` rad per sample, with zero velocity and effort."""
    y = np.asarray(start) + np.arange(n)[:, None] * np.asarray(step)
    return y, np.zeros_like(y), np.zeros_like(y)


def texts(out):
    return [text for _, text in out.logs]


# a plan of M samples at constant joint speeds W and a reference of N samples shaped from it:
# y starts at θ_d and runs ahead of it by a lead that grows to LEAD samples over RAMP samples
# (as the preshaper's correction does from rest), then the settle time holds the end
M, N, LEAD, RAMP = 400, 450, 4, 50
W = np.array([0.5, -0.25])  # rad/s: moving (rejoin_speed 0.05)
THETA0 = np.array([0.3, 0.8])


@pytest.fixture(scope="module")
def shaped():
    theta_d = THETA0 + np.arange(M)[:, None] * T * W
    plan_vel = np.repeat(W[None], M, axis=0)
    nominal = np.concatenate([theta_d, np.repeat(theta_d[-1:], N - M, axis=0)])
    lead = LEAD * T * np.clip(np.arange(N) / RAMP, 0.0, 1.0)[:, None] * W * (np.arange(N) < M)[:, None]
    y = nominal + lead
    ref_vel = np.concatenate([plan_vel, np.zeros((N - M, 2))])
    effort = np.zeros((N, 2))
    return dict(theta_d=theta_d, plan_vel=plan_vel, y=y, ref_vel=ref_vel, effort=effort)


def test_starts_at_the_first_point_and_follows_sample_by_sample():
    sup = supervisor()
    y, v, e = ramp(50)
    assert sup.on_state(ns(0), y[0], REST, 0.0).commands == []  # lock-step, idle: no answer
    assert sup.on_reference(y, v, e, 0.001).commands[0].stamp_ns == ns(0)  # the waiting state
    sup = supervisor()
    assert sup.on_reference(y, v, e, 0.0).commands == []  # no state yet
    out = sup.on_state(ns(0), y[0], REST, 0.001)
    assert texts(out) == ["started reference_trajectory of 50 points at its first point"]
    assert out.started == 0 and sup.state == "running"
    (c,) = out.commands
    assert c.stamp_ns == ns(0) and np.array_equal(c.value, [0.0, 0.0])
    (s,) = out.samples
    assert s.stamp_ns == ns(0) and s.time == 0.0 and np.array_equal(s.reference, y[0])
    p = y[0] + [0.0005, -0.0002]
    (c,) = sup.on_state(ns(1), p, REST, 0.002).commands
    assert c.stamp_ns == ns(1)
    np.testing.assert_allclose(c.value, KP * (y[1] - p), rtol=1e-12)  # [5.0, 4.0] rad/s
    # the same stamp again (the plant resends): the same command, the reference does not advance
    (again,) = sup.on_state(ns(1), p, REST, 0.3).commands
    assert np.array_equal(again.value, c.value) and sup.index == 2


def test_arm_away_from_the_first_point_is_refused_with_the_reason():
    sup = supervisor(start_tolerance=0.005)
    y, v, e = ramp(50)
    sup.on_reference(y, v, e, 0.0)
    out = sup.on_state(ns(0), y[0] + [0.01, 0.0], REST, 0.001)
    assert out.commands == [] and out.started is None and sup.state == "idle"
    ((level, text),) = out.logs
    assert level == "error" and out.reported
    assert text.startswith("rejected reference_trajectory: first point [0.1, -0.2] rad is [0.01, 0.0] rad "
                           "from the arm at [0.11, -0.2] rad (start tolerance 0.005 rad)")
    assert text.endswith("keeping the last valid one") and sup.last_reason == text
    assert sup.counts["rejected"] == 1


def test_a_refused_reference_leaves_the_running_one_going():
    sup = supervisor()
    y, v, e = ramp(50)
    sup.on_reference(y, v, e, 0.0)
    for k in range(3):
        sup.on_state(ns(k), y[k], REST, k * T)
    far = ramp(50, start=(1.0, 1.0))
    sup.on_reference(*far, 0.01)
    p = y[3] - [0.001, 0.0]
    out = sup.on_state(ns(3), p, REST, 0.011)
    assert "rejected reference_trajectory: first point" in out.logs[0][1]
    # the state it was refused on is answered all the same (lock-step: the plant waits on it),
    # from the running reference's sample 3, and the next from sample 4
    (c,) = out.commands
    np.testing.assert_allclose(c.value, KP * (y[3] - p), rtol=1e-12)
    (c,) = sup.on_state(ns(4), p, REST, 0.012).commands
    np.testing.assert_allclose(c.value, KP * (y[4] - p), rtol=1e-12)
    assert sup.counts["started"] == 1


def test_unreadable_reference_is_reported_and_kept_out():
    sup = supervisor()
    out = sup.reject("reference_trajectory: points[3].positions: expected 2 values")
    assert out.logs == [("error", "rejected reference_trajectory: points[3].positions: expected 2 values; "
                                  "keeping the last valid one")]
    assert sup.counts["rejected"] == 1 and sup.state == "idle"


def test_sample_times_must_be_the_control_period_from_zero():
    check_sample_times(np.arange(10) * T, T)
    t = np.arange(10) * T
    t[9] = 0.0095
    with pytest.raises(InputError, match=r"points\[9\]\.time_from_start: expected samples every 0\.001 s"):
        check_sample_times(t, T)
    with pytest.raises(InputError, match=r"points\[0\]\.time_from_start"):
        check_sample_times(np.arange(10) * T + 0.5, T)


def test_moving_arm_rejoins_at_the_sample_nearest_by_the_nominal_positions(shaped):
    k0 = 200
    p = shaped["theta_d"][k0]  # the arm is where the plan puts it at sample k0
    # y is LEAD samples ahead: nearest by y would be k0 - LEAD
    assert int(np.argmin(np.max(np.abs(shaped["y"] - p), axis=1))) == k0 - LEAD
    sup = supervisor()
    sup.on_plan(shaped["theta_d"], shaped["plan_vel"], 0.0)
    sup.on_reference(shaped["y"], shaped["ref_vel"], shaped["effort"], 0.001)
    out = sup.on_state(ns(0), p, W, 0.002)
    assert out.started == k0
    assert texts(out) == [f"started reference_trajectory of {N} points at sample {k0} "
                          "(rejoined a moving arm)"]
    (c,) = out.commands
    np.testing.assert_allclose(c.value, KP * W * LEAD * T, rtol=1e-9)  # the lead of y over θ_d
    # a plan that is not the reference's (other velocities) does not time the rejoin: the
    # reference's own velocities do, integrated from its first point (here exactly θ_d)
    sup = supervisor()
    sup.on_plan(shaped["theta_d"] + 0.1, shaped["plan_vel"] * 2, 0.0)
    sup.on_reference(shaped["y"], shaped["ref_vel"], shaped["effort"], 0.001)
    assert sup.on_state(ns(0), p, W, 0.002).started == k0


def test_reference_before_the_plan_waits_for_the_plan_then_rejoins(shaped):
    k0 = 120
    p = shaped["theta_d"][k0]
    sup = supervisor()
    assert sup.on_reference(shaped["y"], shaped["ref_vel"], shaped["effort"], 10.0).commands == []
    out = sup.on_state(ns(0), p, W, 10.01)
    assert out.commands == [] and out.started is None and out.logs == [] and sup.state == "idle"
    out = sup.on_state(ns(0), p, W, 10.5)  # the plant resends: still waiting
    assert out.commands == [] and out.started is None
    out = sup.on_plan(shaped["theta_d"], shaped["plan_vel"], 10.6)
    assert out.started == k0  # the waiting state is answered as soon as the plan comes
    (c,) = out.commands
    assert c.stamp_ns == ns(0)
    np.testing.assert_allclose(c.value, KP * W * LEAD * T, rtol=1e-9)


def test_without_a_plan_by_the_deadline_it_decides_without_it(shaped):
    k0 = 120
    p = shaped["theta_d"][k0]
    sup = supervisor()
    sup.on_reference(shaped["y"], shaped["ref_vel"], shaped["effort"], 10.0)
    assert sup.on_state(ns(0), p, W, 10.0 + PLAN_WAIT - 0.01).commands == []
    out = sup.on_state(ns(0), p, W, 10.0 + PLAN_WAIT + 0.01)  # the resend after the deadline
    assert out.started == k0  # by the reference's velocities integrated from its first point
    (c,) = out.commands
    np.testing.assert_allclose(c.value, KP * W * LEAD * T, rtol=1e-9)


def test_arm_at_rest_does_not_wait_for_a_plan():
    sup = supervisor()
    y, v, e = ramp(20)
    sup.on_reference(y, v, e, 0.0)
    assert sup.on_state(ns(0), y[0], REST, 0.001).started == 0


def test_unchanged_repeat_is_ignored_while_running_and_after_the_end():
    sup = supervisor()
    y, v, e = ramp(5)
    sup.on_reference(y, v, e, 0.0)
    for k in range(3):
        sup.on_state(ns(k), y[k], REST, k * T)
    out = sup.on_reference(y.copy(), v, e, 0.01)
    assert out.logs == [("info", "reference_trajectory received again, unchanged: ignored")]
    p = y[2]
    (c,) = sup.on_state(ns(3), p, REST, 0.011).commands
    np.testing.assert_allclose(c.value, KP * (y[3] - p), rtol=1e-12)  # it went on at sample 3
    sup.on_state(ns(4), y[3], REST, 0.012)  # the last sample: done
    assert sup.state == "idle"
    assert texts(sup.on_reference(y.copy(), v, e, 0.02)) == [
        "reference_trajectory received again, unchanged: ignored"]
    assert sup.on_state(ns(5), y[4], REST, 0.021).commands == []
    assert sup.counts["started"] == 1
    # a changed one starts (the arm is at its first point)
    y2, v2, e2 = ramp(5, start=y[4], step=(-0.001, 0.0))
    out = sup.on_reference(y2, v2, e2, 0.03)  # the state waiting since the end is answered
    assert out.started == 0 and out.commands[0].stamp_ns == ns(5)


def test_lockstep_holds_the_final_state_after_the_end():
    sup = supervisor()
    y, v, e = ramp(5)
    sup.on_reference(y, v, e, 0.0)
    outs = [sup.on_state(ns(k), y[k], REST, k * T) for k in range(5)]
    assert all(len(o.commands) == 1 for o in outs)
    assert texts(outs[-1]) == ["reference done after 5 ticks; holding the final state "
                               "(lock-step: simulated time stops)"]
    assert [o.completed for o in outs] == [False] * 4 + [True]  # the controller reports it
    assert sup.counts["completed"] == 1 and sup.state == "idle"
    assert sup.on_state(ns(5), y[4], REST, 0.01).commands == []  # no answer: the arm stays put


def test_realtime_follows_the_stamps_and_holds_the_last_sample():
    sup = supervisor("realtime", start_after_periods=0)
    y, v, e = ramp(20)
    sup.on_reference(y, v, e, 0.0)
    assert sup.on_state(ns(0), y[0], REST, 0.0).commands == []  # real time: answered by the tick
    out = sup.tick(0.0005, ns(0) + 500_000)
    assert out.started == 0 and len(out.commands) == 1
    # ticks missed: the sample due is the one at the state's stamp
    p = y[7] - [0.002, 0.0]
    sup.on_state(ns(7), p, REST, 0.007)
    (c,) = sup.tick(0.0071, ns(7) + 100_000).commands
    np.testing.assert_allclose(c.value, KP * (y[7] - p), rtol=1e-12)
    # past the end: the last sample is held
    p = y[-1] + [0.0, 0.003]
    sup.on_state(ns(30), p, REST, 0.030)
    out = sup.tick(0.0301, ns(30) + 100_000)
    (c,) = out.commands
    np.testing.assert_allclose(c.value, KP * (y[-1] - p), rtol=1e-12)  # [0, -0.06] rad/s
    assert sup.state == "holding"
    # the end is counted once, at the first tick past it
    assert out.completed and sup.counts["completed"] == 1
    sup.on_state(ns(31), p, REST, 0.031)
    assert not sup.tick(0.0311, ns(31) + 100_000).completed and sup.counts["completed"] == 1


def test_realtime_sends_zero_while_idle_and_starts_only_on_a_fresh_state():
    sup = supervisor("realtime", state_timeout_periods=10, start_after_periods=0)
    y, v, e = ramp(20)
    assert sup.tick(0.0, ns(0)).commands == []  # no state yet: nothing to stamp a command with
    sup.on_state(ns(0), y[0] + [0.001, 0.0], REST, 0.0)
    (c,) = sup.tick(0.0005, ns(0)).commands
    assert c.stamp_ns == ns(0) and np.array_equal(c.value, [0.0, 0.0])
    sup.on_reference(y, v, e, 0.001)
    out = sup.tick(0.011, ns(10))  # the state is 10 periods old by the stamps' clock
    assert out.started is None and np.array_equal(out.commands[0].value, [0.0, 0.0])
    sup.on_state(ns(11), y[0], REST, 0.011)
    assert sup.tick(0.0115, ns(11) + 500_000).started == 0


def test_realtime_torque_mode_sends_nothing_while_idle():
    """Zero torque would drop an arm under gravity: idle, the drive keeps its last command."""
    settings = ControllerSettings(timing="realtime", state_timeout_periods=10, start_after_periods=0)
    sup = ControlSupervisor(settings, T, pd, idle_zero=False)
    y, v, e = ramp(20)
    sup.on_state(ns(0), y[0] + [0.001, 0.0], REST, 0.0)
    assert sup.tick(0.0005, ns(0)).commands == []
    sup.on_reference(y, v, e, 0.001)
    sup.on_state(ns(1), y[0], REST, 0.001)
    out = sup.tick(0.0015, ns(1) + 500_000)
    assert out.started == 0 and len(out.commands) == 1  # running, it commands every tick


def test_realtime_starts_only_once_the_states_span_the_start_up_periods():
    """A plant's first states (its start-up, in bursts) do not start a reference: with
    start_after_periods=5 the first state that is 5 periods after the first one received does,
    whatever the gaps before it (a loaded plant that catches up sends only its last state)."""
    sup = supervisor("realtime", state_timeout_periods=10, start_after_periods=5)
    y, v, e = ramp(20, step=(0.0, 0.0))
    sup.on_reference(y, v, e, 0.0)
    started = []
    for k in (0, 1, 2, 4, 6, 7, 9):
        sup.on_state(ns(k), y[0], REST, k * T)
        if sup.tick(k * T, ns(k)).started is not None:
            started.append(k)
    assert started == [6]


def test_start_waits_until_allowed_and_says_why_once_after_the_wait_limit():
    allowed = [False]
    sup = supervisor(may_start=lambda: None if allowed[0] else "no evaluator")
    y, v, e = ramp(20)
    sup.on_reference(y, v, e, 0.0)
    out = sup.on_state(ns(0), y[0], REST, 0.001)
    assert out.commands == [] and out.logs == []  # not waited long enough to say
    said = texts(sup.on_state(ns(0), y[0], REST, WAIT_SAY + 0.001))
    assert len(said) == 1 and "not started yet: no evaluator" in said[0]
    assert texts(sup.on_state(ns(0), y[0], REST, 2 * WAIT_SAY)) == []  # once
    allowed[0] = True
    assert sup.on_state(ns(0), y[0], REST, 2 * WAIT_SAY + 0.3).started == 0  # the resent state


def test_a_reference_without_any_state_says_so_after_the_wait_limit():
    sup = supervisor()
    y, v, e = ramp(20)
    sup.on_reference(y, v, e, 10.0)
    assert sup.check(10.0 + 0.9 * WAIT_SAY).logs == []
    said = texts(sup.check(10.0 + WAIT_SAY))
    assert len(said) == 1 and "no joint_states received yet" in said[0]


def test_realtime_start_on_stale_states_says_their_age():
    sup = supervisor("realtime", start_after_periods=0, state_timeout_periods=10)
    y, v, e = ramp(20)
    sup.on_reference(y, v, e, 0.0)
    sup.on_state(ns(0), y[0], REST, 0.0)
    # the clock of the stamps is 50 periods past the newest state: too old to start on
    out = sup.tick(WAIT_SAY, ns(50))
    assert out.started is None
    assert any("the newest state is 50.0 ms old (limit 10.0 ms)" in t for t in texts(out))


def test_controller_state_every_publish_period_and_the_last_tick():
    sup = supervisor(state_publish_period=0.01)  # every 10 ticks
    y, v, e = ramp(25)
    sup.on_reference(y, v, e, 0.0)
    samples = [s for k in range(25) for s in sup.on_state(ns(k), y[k], REST, k * T).samples]
    assert [s.stamp_ns for s in samples] == [ns(0), ns(10), ns(20), ns(24)]
    assert [round(s.time / T) for s in samples] == [0, 10, 20, 24]
    assert np.array_equal(samples[-1].reference, y[24])


@pytest.mark.parametrize("timing, limit", [("lockstep", 0.5), ("realtime", 10 * T)])
def test_watchdog_silence_is_a_safe_stop_until_a_new_reference(timing, limit):
    sup = supervisor(timing, lockstep_timeout=0.5, state_timeout_periods=10, start_after_periods=0)
    y, v, e = ramp(3000, step=(0.0, 0.0))  # a hold where the arm is
    sup.on_reference(y, v, e, 0.0)
    sup.on_state(ns(0), y[0], REST, 1.0)
    sup.tick(1.0, ns(0))  # (lock-step ignores it)
    assert sup.check(1.0 + 0.9 * limit).commands == [] and sup.state == "running"
    out = sup.check(1.0 + 1.5 * limit)
    (c,) = out.commands
    assert c.stamp_ns == ns(0) and np.array_equal(c.value, [0.0, 0.0])
    reason = f"joint_states silent for {1.5e3 * limit:.1f} ms (limit {1e3 * limit:.1f} ms)"
    assert out.stop == reason == sup.stop_reason and sup.state == "stopped"
    assert out.logs == [("error", f"safe stop: {reason}; zero command sent, waiting for a new "
                                  "reference_trajectory")]
    assert sup.counts["safe_stops"] == 1
    # the states come back: no motion resumes on its own
    sup.on_state(ns(1), y[0], REST, 2.0)
    later = sup.tick(2.0, ns(1)).commands + sup.on_state(ns(2), y[0], REST, 2.001).commands
    assert all(np.array_equal(c.value, [0.0, 0.0]) for c in later)
    assert sup.check(5.0).commands == [] and sup.state == "stopped"
    # only a new reference starts again (the same trajectory, sent anew, counts as new)
    out = sup.on_reference(y, v, e, 5.0)
    if timing == "lockstep":  # the unanswered state is answered at once
        assert out.commands[0].stamp_ns == ns(2)
    else:  # at the next tick
        assert out.started is None
        sup.on_state(ns(3), y[0], REST, 5.001)
        out = sup.tick(5.001, ns(3))
    assert out.started == 0 and sup.state == "running" and sup.stop_reason is None


def test_bad_states_are_counted_and_said_now_and_then():
    sup = supervisor()
    said = [len(sup.on_bad_state("joint_states: position: expected 2 values").logs) for _ in range(2000)]
    assert sum(said) == 5 + 2  # the first five, the 1000th and the 2000th
    assert sup.counts["bad_states"] == 2000
    assert sup.last_reason == "dropped joint_states: position: expected 2 values (2000 so far)"


def test_integrated_velocities_are_exact_for_piecewise_linear_speed():
    t = np.arange(101) * T
    v = np.column_stack([3.0 * t, np.full_like(t, -0.5)])  # θ = 1.5 t², -0.5 t
    theta = integrate_velocities([0.2, 0.1], v, T)
    np.testing.assert_allclose(theta[:, 0], 0.2 + 1.5 * t**2, rtol=0, atol=1e-15)
    np.testing.assert_allclose(theta[:, 1], 0.1 - 0.5 * t, rtol=0, atol=1e-15)
