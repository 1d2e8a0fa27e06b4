"""The five nodes started by hand: plain processes, no arguments, in any order.

The evaluator must score the motion from its first sample: every one of the n + 1 samples of
an n-tick reference (the plan extended at rest by the settle time, one tick per control
period), counted here from the core's own plan, not from the nodes. A plant restarted after
a scored motion starts a new simulation at the path start, and the motion run on it (by a
restarted controller, which takes the latched reference again) is scored too.
"""

from __future__ import annotations

import json

import pytest
from diagnostic_msgs.msg import DiagnosticArray

from toc_ros.core.control.preshaper import extend_at_rest
from toc_ros.core.planner import plan
from toc_ros.nodes import topics

ORDERS = {"evaluator first": ("evaluator", "plant", "controller", "preshaper", "planner"),
          "evaluator last": ("planner", "preshaper", "controller", "plant", "evaluator")}
RUN_TIMEOUT = 180.0  # s: five interpreters starting on 2 shared cores, then the 1.5 s run


@pytest.fixture
def graph(spawned_graph):
    """Each node a new interpreter here: plain processes, as a user starts them."""
    return spawned_graph


@pytest.fixture(scope="module")
def expected_samples(model):
    traj = plan(model).trajectory  # the planner node's defaults are the config's
    return len(extend_at_rest(traj, model.config.runner.settle_time)) + 1


def summaries(box) -> list[dict]:
    out = []
    for msg in box:
        for s in msg.status:
            values = {kv.key: kv.value for kv in s.values}
            if s.name == "toc_ros/evaluator" and values.get("motion_complete") == "true":
                out.append(json.loads(values["json"]))
    return out


@pytest.mark.parametrize("order", list(ORDERS))
def test_five_plain_nodes_in_any_order_give_a_scored_run(graph, probe, expected_samples, order):
    box = probe.listen(DiagnosticArray, topics.DIAGNOSTICS, topics.STATUS)
    for node in ORDERS[order]:
        graph.start(node)  # no arguments at all
    got = probe.spin_until(lambda: summaries(box), RUN_TIMEOUT, "the evaluator's summary")
    assert got[0]["samples"] == expected_samples
    assert "motion not scored" not in graph.log("evaluator")


def test_a_motion_after_a_plant_restart_is_scored(graph, probe, expected_samples):
    box = probe.listen(DiagnosticArray, topics.DIAGNOSTICS, topics.STATUS)
    graph.start_all()
    first = probe.spin_until(lambda: summaries(box), RUN_TIMEOUT, "the first summary")[0]
    # a new simulation at the path start, and a controller that runs the reference on it
    graph.stop("plant")
    graph.stop("controller")
    graph.start("plant", key="plant2")
    graph.start("controller", key="controller2")
    got = probe.spin_until(lambda: len(summaries(box)) >= 2 and summaries(box), RUN_TIMEOUT,
                           "the second summary")
    second = got[1]
    assert first["samples"] == second["samples"] == expected_samples
    # the same deterministic lock-step run twice: the same errors (to rounding in the JSON)
    for key in ("mean_tracking_error_mm", "max_tracking_error_mm", "motion_time_s"):
        assert second[key] == pytest.approx(first[key], rel=1e-9, abs=1e-12), key
    assert "motion not scored" not in graph.log("evaluator")
