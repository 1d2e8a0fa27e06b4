"""The five nodes in separate processes, lock-step: the run's metrics equal the offline runner's.

Both sides make the same calls in the same order (plan -> preshape -> reset the PD and the
plant -> update/step per tick), so the numbers agree to rounding: the mean tracking error
within 1 µm, and the other metrics to comparable tolerances.

Restarts: the simulation is frozen (SIGSTOP to the plant; lock-step time stops with it)
while a node is restarted, so that the restart falls inside the motion however slowly the
new process starts. A restarted preshaper republishes the same reference and the run is
undisturbed; a restarted controller rejoins the moving arm and the graph reaches the same
final state.
"""

import math
import signal

import pytest

from toc_ros.core.planner import plan
from toc_ros.core.sim.metrics import evaluate
from toc_ros.core.sim.runner import simulate
from toc_ros.nodes.launch_tools import params

KEYS_MM = ("mean_tracking_error_mm", "max_tracking_error_mm", "mean_geometric_error_mm",
           "max_geometric_error_mm", "final_tracking_error_mm")


def run_params(out, level="full", **extra):
    p = params("preshape-friction", None, level, "lockstep", str(out))["/**"]["ros__parameters"]
    p.update(extra)
    return p


@pytest.fixture(scope="module")
def offline(model):
    out = {}
    for level in ("full", "friction"):
        sim = simulate(model, "preshape-friction", level)
        out[level] = evaluate(model, sim.trajectory, sim.run, sim.reference)
    return out


def reference_ticks(model) -> int:
    """Controller ticks of the default motion: one per reference sample. The plan is sampled
    every period from t = 0 to the first sample at or after its motion time T (the end point),
    and the reference adds the settle time at rest."""
    period = model.config.controller.period
    moving = math.ceil(plan(model).motion_time / period) + 1
    return moving + round(model.config.runner.settle_time / period)


@pytest.mark.parametrize("reader", ["events", "private"])
def test_lockstep_metrics_equal_the_offline_runner(graph, offline, model, reader):
    graph.env["TOC_ROS_READER"] = reader  # the private reader (default) and the public one
    # the summary carries the plant's counts as of its last /diagnostics report, and a lock-step
    # run of the default motion lasts well under a second of wall time: report every 0.1 s
    graph.start_all(graph.write_params(run_params(graph.out, diagnostics_period=0.1)))
    got = graph.summary(timeout=90)
    want = offline["full"]
    ticks = reference_ticks(model)
    # a plant sample before the first tick and one after each tick: every one is recorded
    assert got["samples"] == ticks + 1 and got["timing"] == "lockstep"
    assert abs(got["mean_tracking_error_mm"] - want["mean_tracking_error_mm"]) < 1e-3  # 1 µm
    for k in KEYS_MM:
        assert got[k] == pytest.approx(want[k], abs=1e-6), k
    for k in ("max_abs_motor_torque_nm", "rms_torque_difference_nm", "mean_joint_error_mrad"):
        assert got[k] == pytest.approx(want[k], rel=1e-9, abs=1e-9), k
    assert got["saturated_fraction"] == want["saturated_fraction"]
    assert got["motion_time_s"] == pytest.approx(want["motion_time_s"], abs=1e-12)
    assert got["refused_commands"] == 0
    assert (graph.out / "run.csv").read_text().count("\n") == 1 + ticks  # the header, a row per tick


def _freeze_mid_motion(graph, probe):
    """SIGSTOP the plant once the simulation is some steps into the motion."""
    from sensor_msgs.msg import JointState

    from toc_ros.nodes import topics
    from toc_ros.nodes.convert import to_ns

    states = probe.listen(JointState, topics.JOINT_STATES, topics.LOOP)
    probe.spin_until(lambda: states and to_ns(states[-1].header.stamp) >= 20_000_000, 60,
                     "the motion under way")
    graph.send_signal("plant", signal.SIGSTOP)


def test_restarted_preshaper_leaves_the_run_undisturbed(graph, probe, offline):
    # while the plant is frozen, joint_states are silent: keep the watchdog out of the way
    graph.start_all(graph.write_params(run_params(graph.out, "friction", lockstep_timeout=60.0)))
    _freeze_mid_motion(graph, probe)
    try:
        graph.stop("preshaper", signal.SIGTERM)
        graph.start("preshaper", graph.out / "params.yaml", key="preshaper2")
        graph.wait_for_log("preshaper2", "published reference_trajectory", 60)
        graph.wait_for_log("controller", "received again, unchanged", 30)
    finally:
        graph.send_signal("plant", signal.SIGCONT)
    got = graph.summary(timeout=90)
    assert got["mean_tracking_error_mm"] == pytest.approx(offline["friction"]["mean_tracking_error_mm"],
                                                          abs=1e-9)
    assert graph.log("controller").count("started reference_trajectory") == 1


def test_restarted_controller_rejoins_and_reaches_the_same_final_state(graph, probe, offline):
    graph.start_all(graph.write_params(run_params(graph.out, "friction")))
    _freeze_mid_motion(graph, probe)
    try:
        graph.stop("controller", signal.SIGKILL)  # no goodbye: the plant waits on its step
        graph.start("controller", graph.out / "params.yaml", key="controller2")
    finally:
        graph.send_signal("plant", signal.SIGCONT)  # it resends its state; the new controller rejoins
    got = graph.summary(timeout=90)
    log = graph.log("controller2")
    assert "rejoined a moving arm" in log, log
    # rejoined at the right sample: the run is as good as an undisturbed one (the PD's memory
    # of the last error is lost, a transient of well under 10 µm), and ends at the same point
    assert got["mean_tracking_error_mm"] < offline["friction"]["mean_tracking_error_mm"] + 0.01
    assert got["final_tracking_error_mm"] < offline["friction"]["final_tracking_error_mm"] + 0.01


def test_nodes_honour_use_sim_time(graph, probe):
    from diagnostic_msgs.msg import DiagnosticArray

    from toc_ros.nodes import topics

    diags = probe.listen(DiagnosticArray, topics.DIAGNOSTICS, topics.STATUS)
    graph.start_all(graph.write_params(run_params(graph.out, "ideal", use_sim_time=True)))
    got = graph.summary(timeout=90)
    summary = probe.spin_until(lambda: [m for m in diags for s in m.status if s.name == "toc_ros/evaluator"],
                               20, "the evaluator's summary on /diagnostics")[-1]
    # stamped with the plant's simulated time (/clock), not the wall clock (~1.8e9 s)
    t = summary.header.stamp.sec + summary.header.stamp.nanosec * 1e-9
    assert got["simulated_time_s"] - 0.01 <= t < 100.0
