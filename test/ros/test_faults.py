"""Faults and bad input, each against real node processes.

- malformed reference trajectories are rejected with the field named, the controller keeps
  its last valid one and keeps running; a first point away from the arm is rejected;
- joint_states silent for more than the limit: safe stop (zero command, reported), and the
  controller resumes only on a new trajectory (real time: 10 periods; lock-step: wall time);
- non-finite, malformed and out-of-range commands at the plant: refused or saturated as the
  driver would, and counted;
- SIGINT and SIGTERM end every node cleanly, within the README's 2 s (plus the margin a
  loaded 2-core machine needs, see `STOP_MARGIN`).

Wall-clock bounds are asserted only where the time is the behaviour (the stop); elsewhere
the tests wait for counts of messages, which do not depend on how loaded the machine is.
"""

import copy
import re
import signal
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from toc_ros.core.control.preshaper import Reference, extend_at_rest
from toc_ros.core.planner import plan
from toc_ros.core.sim.runner import make_preshaper
from toc_ros.nodes import convert, topics

NAMES = ["joint1", "joint2"]
# a node ends within 2 s of SIGINT/SIGTERM (the README); on a loaded 2-core machine the
# interpreter's exit and the scheduler may add up to 1 s to that
STOP_LIMIT, STOP_MARGIN = 2.0, 1.0


@pytest.fixture(scope="module")
def reference_msg(model):
    traj = plan(model).trajectory
    settle = model.config.runner.settle_time
    ref = make_preshaper(model, "preshape-friction").shape(traj, settle)
    return convert.reference_to_msg(ref, extend_at_rest(traj, settle).theta_ddot, NAMES)


def hold_msg(position, n=3000, period=1e-3):
    """A reference holding `position` for n samples (a trajectory that starts where the arm is)."""
    y = np.repeat(np.asarray(position, float)[None], n, axis=0)
    z = np.zeros_like(y)
    ref = Reference(np.arange(n) * period, y, y, z, z, z, z, "velocity", n * period)
    return convert.reference_to_msg(ref, z, NAMES)


def statuses(box, name):
    return [s for m in box for s in m.status if s.name == name]


def values(status) -> dict:
    return {kv.key: kv.value for kv in status.values}


def test_bad_references_are_rejected_naming_the_field_and_the_run_goes_on(graph, probe, reference_msg):
    params = graph.write_params({"plant.level": "ideal", "lockstep_timeout": 0.5, "wait_for_subscribers": 0})
    graph.start("plant", params)
    graph.start("controller", params)
    pub = probe.publisher(JointTrajectory, topics.REFERENCE, topics.LATCHED)
    states = probe.listen(JointState, topics.JOINT_STATES, topics.LOOP)
    probe.spin_until(lambda: states, 60, "the plant's first state")

    def bad(edit):
        msg = copy.deepcopy(reference_msg)
        edit(msg)
        return msg

    def set_time(m, k, sec):
        m.points[k].time_from_start = convert.duration(sec)

    pub.publish(reference_msg)
    graph.wait_for_log("controller", "started reference_trajectory", 30)
    cases = [
        (lambda m: setattr(m, "joint_names", ["joint1", "shoulder"]), "joint_names: expected the joints"),
        (lambda m: setattr(m, "points", []), "points: expected at least 2 points, got 0"),
        (lambda m: setattr(m.points[3], "positions", [1.0]), "points[3].positions: expected 2 values"),
        (lambda m: setattr(m.points[4], "effort", [float("nan"), 0.0]), "points[4].effort: non-finite"),
        (lambda m: set_time(m, 9, 0.002), "points[9].time_from_start: expected a time after points[8]"),
        (lambda m: set_time(m, 9, 0.0095), "points[9].time_from_start: expected samples every 0.001 s"),
    ]
    for edit, reason in cases:
        pub.publish(bad(edit))
        graph.wait_for_log("controller", reason, 20)
    # the valid one ran on: one tick per reference point
    graph.wait_for_log("controller", f"reference done after {len(reference_msg.points)} ticks", 60)
    assert graph.log("controller").count("keeping the last valid one") >= len(cases)

    # the arm is now at the end of the path: a (new) trajectory starting at its beginning is refused
    def nudge(m):
        p = m.points[5]
        p.positions = [p.positions[0] + 1e-6, p.positions[1]]

    pub.publish(bad(nudge))
    graph.wait_for_log("controller", "rejected reference_trajectory: first point", 20)

    # lock-step watchdog: a motion runs (a long hold where the arm is), then the plant freezes
    probe.spin_for(0.3)
    pos = convert.read_joint_state(states[-1], NAMES, ("position",), "joint_states")[0]
    pub.publish(hold_msg(pos, n=20000))
    graph.wait_for_log("controller", "started reference_trajectory of 20000 points", 20)
    graph.send_signal("plant", signal.SIGSTOP)
    try:
        graph.wait_for_log("controller", "safe stop: joint_states silent", 10)
    finally:
        graph.send_signal("plant", signal.SIGCONT)
    assert graph.alive("controller") and graph.alive("plant")


def test_a_reference_waiting_for_a_controller_state_listener_says_so_and_then_starts(graph, probe):
    # the controller waits for one controller_state subscription (its default; the evaluator's),
    # and none is there: after WAIT_SAY (2 s) it says why the reference has not started
    params = graph.write_params({"plant.level": "ideal", "wait_for_subscribers": 0})
    graph.start("plant", params)
    graph.start("controller", graph.write_params({}, "controller.yaml"))
    states = probe.listen(JointState, topics.JOINT_STATES, topics.LOOP)
    probe.spin_until(lambda: states, 60, "state 0")
    pos = convert.read_joint_state(states[-1], NAMES, ("position",), "joint_states")[0]
    probe.publisher(JointTrajectory, topics.REFERENCE, topics.LATCHED).publish(hold_msg(pos, n=200))
    graph.wait_for_log("controller", "not started yet: controller_state has 0 of the 1 matched "
                       "subscriptions it waits for (wait_for_subscribers)", 20)
    assert "started reference_trajectory" not in graph.log("controller")
    probe.listen(JointTrajectory, topics.CONTROLLER_STATE, topics.RECORD)
    graph.wait_for_log("controller", "started reference_trajectory of 200 points", 20)


def test_silent_joint_states_stop_the_arm_until_a_new_trajectory(graph, probe, reference_msg):
    params = graph.write_params({"plant.level": "friction", "timing": "realtime", "diagnostics_period": 0.2,
                                 "wait_for_subscribers": 0})
    graph.start("plant", params)
    graph.start("controller", params)
    cmds = probe.listen(JointState, topics.JOINT_COMMANDS, topics.LOOP)
    states = probe.listen(JointState, topics.JOINT_STATES, topics.LOOP)
    diags = probe.listen(DiagnosticArray, topics.DIAGNOSTICS, topics.STATUS)
    probe.spin_until(lambda: len(cmds) > 100 and len(states) > 100, 60, "the real-time loop running")
    pub = probe.publisher(JointTrajectory, topics.REFERENCE, topics.LATCHED)
    pub.publish(reference_msg)
    graph.wait_for_log("controller", "started reference_trajectory", 30)
    n = len(cmds)
    probe.spin_until(lambda: any(abs(v) > 0.1 for m in cmds[n:] for v in m.velocity), 20,
                     "the controller driving the arm")
    graph.send_signal("plant", signal.SIGSTOP)
    try:
        graph.wait_for_log("controller", "safe stop: joint_states silent", 10)
    finally:
        graph.send_signal("plant", signal.SIGCONT)
    silent_ms = float(re.search(r"joint_states silent for ([0-9.]+) ms", graph.log("controller")).group(1))
    # never before the 10-period limit (the controller stops once silent > 10 ms); how much
    # later its next tick sees it depends on the load, so no upper bound: the stop is the behaviour.
    # The log rounds to 0.1 ms, so a stop at 10.04 ms reads "10.0"
    assert silent_ms >= 10.0
    # the plant runs again; the controller must not resume on its own. Counted, not timed: the
    # commands published before the stop are at most the two depth-10 queues (writer, reader)
    n, m = len(cmds), len(states)
    probe.spin_until(lambda: len(cmds) > n + 20 + 100 and len(states) > m + 100, 30,
                     "the loop running again")
    after = cmds[n + 20:]
    assert all(v == 0.0 for msg in after for v in msg.velocity)
    err = [s for s in statuses(diags, "toc_ros/controller") if s.level == DiagnosticStatus.ERROR]
    assert err and "joint_states silent" in err[-1].message
    assert values(err[-1])["state"] == "stopped"
    # real time: jitter and overruns are reported
    v = values(statuses(diags, "toc_ros/controller")[-1])
    for key in ("median_period_error_us", "p99_period_error_us", "max_period_error_us", "overruns"):
        assert np.isfinite(float(v[key])), key

    # only a new trajectory resumes: one starting where the arm now is
    probe.spin_for(0.2)
    pos = convert.read_joint_state(states[-1], NAMES, ("position",), "joint_states")[0]
    pub.publish(hold_msg(pos))
    graph.wait_for_log("controller", "started reference_trajectory of 3000 points", 20)
    probe.spin_until(lambda: [s for s in statuses(diags, "toc_ros/controller")[-1:]
                              if values(s)["state"] == "running"], 10, "controller running again")


def test_plant_refuses_bad_commands_and_saturates_large_ones(graph, probe, model):
    params = graph.write_params({"plant.level": "friction", "diagnostics_period": 0.2,
                                 "wait_for_subscribers": 0})
    graph.start("plant", params)
    states = probe.listen(JointState, topics.JOINT_STATES, topics.LOOP)
    truth = probe.listen(Float64MultiArray, topics.PLANT_STATE, topics.RECORD)
    diags = probe.listen(DiagnosticArray, topics.DIAGNOSTICS, topics.STATUS)
    cmd = probe.publisher(JointState, topics.JOINT_COMMANDS, topics.LOOP)
    probe.spin_until(lambda: states, 60, "state 0")

    def answer(k, msg):
        msg.header.stamp = convert.stamp(k * 1_000_000)
        cmd.publish(msg)
        probe.spin_until(lambda: any(convert.to_ns(s.header.stamp) == (k + 1) * 1_000_000 for s in states),
                         10, f"state {k + 1}")

    answer(0, JointState(name=NAMES, velocity=[float("nan"), 0.0]))      # non-finite: refused
    answer(1, JointState(name=NAMES, velocity=[1e3, -1e3]))              # far beyond the driver limits
    answer(2, JointState(name=["a", "b"], velocity=[0.0, 0.0]))           # unknown joints: refused
    answer(3, JointState(name=NAMES, effort=[1.0, 1.0]))                  # velocity missing: refused
    answer(4, JointState(name=NAMES, velocity=[0.0, 0.0]))                # fine
    probe.spin_for(0.1)

    rec = {int(r[0]) // 1_000_000: r for m in truth for r in convert.read_record(m, NAMES)}
    def torque(k):
        return rec[k][6:8]

    def limit(k):
        return rec[k][8:10] > 0.5

    def command(k):
        return rec[k][10:12]

    # step 0 -> 1 held the last valid command (none yet: zero), the arm stayed at rest
    assert np.all(torque(1) == 0.0) and not limit(1).any() and np.all(command(1) == 0.0)
    # step 1 -> 2: the driver's current limit caps the torque, and the limit is flagged
    cap = np.array(model.config.driver.current_limit) * np.array(model.config.motor.torque_constant)
    assert limit(2).all() and command(2).tolist() == [1e3, -1e3]
    assert np.all(np.abs(torque(2)) <= cap + 1e-9) and np.allclose(np.abs(torque(2)), cap)
    # steps 2 -> 3 and 3 -> 4: refused commands hold the last valid one (the saturating one)
    assert limit(3).all() and limit(4).all() and command(4).tolist() == [1e3, -1e3]
    assert [int(rec[k][1]) for k in (1, 2, 3, 4)] == [0, 1_000_000, 2_000_000, 3_000_000]
    ok = probe.spin_until(lambda: [s for s in statuses(diags, "toc_ros/plant")
                                   if values(s).get("refused_commands") == "3"], 10, "refusal count")
    v = values(ok[-1])
    assert v["malformed_commands"] == "2" and ok[-1].level == DiagnosticStatus.WARN
    assert "holding the last valid command" in graph.log("plant")


def test_sigint_and_sigterm_end_every_node_cleanly(spawned_graph):
    spawned_graph.start_all(spawned_graph.write_params({"plant.level": "ideal"}))
    spawned_graph.wait_for_log("plant", "arm at the path start", 60)
    spawned_graph.wait_for_log("preshaper", "published reference_trajectory", 60)
    spawned_graph.wait_for_log("controller", "reference done", 60)
    for node, sig in (("evaluator", signal.SIGINT), ("plant", signal.SIGINT), ("planner", signal.SIGINT),
                      ("controller", signal.SIGTERM), ("preshaper", signal.SIGTERM)):
        t0 = time.monotonic()
        code = spawned_graph.stop(node, sig, grace=STOP_LIMIT + STOP_MARGIN)  # SIGKILL after that: code -9
        took = time.monotonic() - t0
        assert code == 0, f"{node} after {sig.name}: exit {code}\n{spawned_graph.log(node)}"
        assert took < STOP_LIMIT + STOP_MARGIN, f"{node} stopped after {took:.2f} s"
        assert "Traceback" not in spawned_graph.log(node), spawned_graph.log(node)
