"""The plant node's safety, against a real plant process in lock-step:

- a joint_commands message with a non-finite value in any field (the one the drive mode
  uses or another) is refused, the last valid command held, counted and logged at a
  limited rate;
- stale commands (stamped other than the step the plant waits for) are ignored, counted
  and logged at a limited rate;
- commands far beyond the driver's limits on the full plant never make a motor deliver more
  than its rated peak torque, and the periods the current limiter acted in are counted;
- every count reaches /diagnostics.
"""

import math

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from toc_ros.nodes import convert, topics
from toc_ros.nodes.plant_node import LOG_FIRST

NAMES = ["joint1", "joint2"]
INF, NAN = math.inf, math.nan


def plant_status(box):
    return [{kv.key: kv.value for kv in s.values} for m in box for s in m.status if s.name == "toc_ros/plant"]


def answered(states, k):
    """Whether the plant has published the state of step k + 1 (it took the answer to step k)."""
    return lambda: any(convert.to_ns(s.header.stamp) == (k + 1) * 1_000_000 for s in states)


def test_non_finite_and_stale_commands_are_refused_counted_and_logged(graph, probe, model):
    graph.start("plant", graph.write_params({"plant.level": "full", "diagnostics_period": 0.2}))
    states = probe.listen(JointState, topics.JOINT_STATES, topics.LOOP)
    truth = probe.listen(Float64MultiArray, topics.PLANT_STATE, topics.RECORD)
    diags = probe.listen(DiagnosticArray, topics.DIAGNOSTICS, topics.STATUS)
    cmd = probe.publisher(JointState, topics.JOINT_COMMANDS, topics.LOOP)
    probe.spin_until(lambda: states, 60, "state 0")

    def send(k, **fields):
        msg = JointState(name=NAMES, **fields)
        msg.header.stamp = convert.stamp(k * 1_000_000)
        cmd.publish(msg)

    def answer(k, **fields):
        send(k, **fields)
        probe.spin_until(answered(states, k), 20, f"state {k + 1}")

    # the plant is in velocity mode: only `velocity` drives it, yet every field is checked
    answer(0, velocity=[0.1, -0.1])                                         # fine
    bad = [dict(velocity=[0.0, 0.0], effort=[INF, 0.0]),                    # unused field, inf
           dict(velocity=[0.0, 0.0], position=[0.0, NAN]),                  # unused field, nan
           dict(velocity=[0.0, -INF]),                                      # the used field
           dict(velocity=[0.0, 0.0], effort=[0.0, 0.0], position=[-INF, 1.0])]
    bad += [dict(velocity=[0.0, 0.0], effort=[NAN, NAN])] * (LOG_FIRST + 2 - len(bad))
    for k, fields in enumerate(bad, start=1):
        answer(k, **fields)
    n_bad = len(bad)
    for j in range(LOG_FIRST + 3):  # stale: an old step's stamp and one from the future
        send(0 if j % 2 else 10_000 + j, velocity=[0.0, 0.0])
    answer(n_bad + 1, velocity=[0.0, 0.0])                                  # fine again

    ok = probe.spin_until(lambda: [v for v in plant_status(diags)
                                   if v.get("stale_commands") == str(LOG_FIRST + 3)], 20, "stale count")
    v = ok[-1]
    assert v["non_finite_commands"] == str(n_bad) and v["refused_commands"] == str(n_bad)
    assert v["malformed_commands"] == "0"

    # each refused step held the last valid command (the first one), stamped as the answer it was
    def records():
        return {int(r[0]) // 1_000_000: r for m in truth for r in convert.read_record(m, NAMES)}

    rec = probe.spin_until(lambda: (r := records()) and set(range(2, n_bad + 3)) <= set(r) and r, 10,
                           "the records")
    for k in range(2, n_bad + 2):
        assert rec[k][10:12].tolist() == [0.1, -0.1] and int(rec[k][1]) == (k - 1) * 1_000_000
    assert rec[n_bad + 2][10:12].tolist() == [0.0, 0.0]

    # the log lines reach the file after the counts reach /diagnostics on a loaded machine
    graph.wait_for_log("plant", f"({LOG_FIRST} stale commands so far)", timeout=10)
    log = graph.log("plant")
    for field in ("effort", "position", "velocity"):
        assert f"refused joint_commands: {field}: non-finite value" in log
    # rate-limited: the first LOG_FIRST of each kind, the count in each line
    assert log.count("refused joint_commands") == LOG_FIRST < n_bad
    assert log.count("ignored a stale joint_commands") == LOG_FIRST
    assert f"({LOG_FIRST} stale commands so far)" in log and "(the plant waits for the answer to" in log
    assert "Traceback" not in log and graph.alive("plant")


def test_commands_beyond_the_limits_never_exceed_the_rated_peak_torque(graph, probe, model):
    graph.start("plant", graph.write_params({"plant.level": "full", "plant.mode": "torque",
                                             "diagnostics_period": 0.2}))
    states = probe.listen(JointState, topics.JOINT_STATES, topics.LOOP)
    truth = probe.listen(Float64MultiArray, topics.PLANT_STATE, topics.RECORD)
    diags = probe.listen(DiagnosticArray, topics.DIAGNOSTICS, topics.STATUS)
    cmd = probe.publisher(JointState, topics.JOINT_COMMANDS, topics.LOOP)
    probe.spin_until(lambda: states, 60, "state 0")
    n = 120
    for k in range(n):  # ±60 N m (twice the rating), reversing every 20 ms
        s = 60.0 if (k // 20) % 2 == 0 else -60.0
        msg = JointState(name=NAMES, effort=[s, -s])
        msg.header.stamp = convert.stamp(k * 1_000_000)
        cmd.publish(msg)
        probe.spin_until(answered(states, k), 20, f"state {k + 1}")
    probe.spin_until(lambda: sum(len(convert.read_record(m, NAMES)) for m in truth) >= n, 10, "the records")
    rows = np.array([r for m in truth for r in convert.read_record(m, NAMES)])
    peak = np.array(model.config.motor.peak_torque)
    torque = rows[:, 6:8]
    assert np.all(np.abs(torque) <= peak)                       # the period means on plant_state
    states_torque = np.array([s.effort for s in states])
    assert np.all(np.abs(states_torque) <= peak)                # and on joint_states
    assert np.abs(torque).max() > 0.999 * peak.min()            # the motors did reach the rating
    ok = probe.spin_until(lambda: [v for v in plant_status(diags) if v.get("steps") == str(n)], 20,
                          "diagnostics after the run")
    limited = [int(ok[-1][f"current_limited_steps.{name}"]) for name in NAMES]
    assert all(10 < c <= n for c in limited)


def test_each_motion_plan_starts_a_new_friction_trial_and_other_plans_do_not(graph, probe, model):
    """The full plant counts the plans on planned_trajectory that start at the path's start
    (a return along the reversed path, an empty or a malformed plan does not count) and, at its
    next step, applies the friction drift of the next trial."""
    from rclpy.serialization import serialize_message
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    graph.start("plant", graph.write_params({"plant.level": "full", "wait_for_subscribers": 0}))
    states = probe.listen(JointState, topics.JOINT_STATES, topics.LOOP)
    cmd = probe.publisher(JointState, topics.JOINT_COMMANDS, topics.LOOP)
    plans = probe.publisher(JointTrajectory, topics.PLANNED, topics.LATCHED)
    probe.spin_until(lambda: states and plans.get_subscription_count() > 0, 60, "state 0, the plans' reader")
    start = model.path.joint([0.0])[0]

    def plan_from(first):
        return JointTrajectory(joint_names=NAMES, points=[JointTrajectoryPoint(positions=list(first)),
                                                          JointTrajectoryPoint(positions=list(first + 0.1))])

    for k, msg in enumerate([plan_from(start),                               # motion 1: trial 0
                             plan_from(start + 0.5),                          # the return: not a motion
                             JointTrajectory(joint_names=NAMES),              # no points
                             serialize_message(JointState(name=NAMES))[:9],   # not a trajectory
                             plan_from(start)]):                              # motion 2: trial 1
        plans.publish(msg)
        probe.spin_for(0.2)
        step = JointState(name=NAMES, velocity=[0.0, 0.0])
        step.header.stamp = convert.stamp(k * 1_000_000)
        cmd.publish(step)
        probe.spin_until(answered(states, k), 20, f"state {k + 1}")
    graph.wait_for_log("plant", "motion 2: the friction drift of trial 1", 10)
    log = graph.log("plant")
    assert log.count("the friction drift of trial") == 1 and "Traceback" not in log and graph.alive("plant")
