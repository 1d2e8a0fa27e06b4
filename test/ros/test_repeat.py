"""Repetitions through the node graph in lock-step: motion, return, motion, ... with the preshaper
learning its reference; each repetition's metrics equal the offline `repeat`'s within 1 µm.

Both sides run one plant through the whole sequence, switch its friction trial at each motion,
start each reference on the state the last one left, and update the correction from the same
encoder positions, so the numbers agree to rounding."""

import json
import time

import pytest

from toc_ros.core.sim.repeat import repeat
from toc_ros.nodes.launch_tools import params

REPETITIONS = 3


def summaries(graph, n: int, timeout: float) -> list[dict]:
    """The first `n` lines of the evaluator's summaries.jsonl (one per motion scored)."""
    path = graph.out / "summaries.jsonl"
    end = time.monotonic() + timeout
    while True:
        lines = path.read_text().splitlines() if path.exists() else []
        if len(lines) >= n:
            return [json.loads(x) for x in lines[:n]]
        for k, p in graph.procs.items():
            assert p.poll() is None, f"node {k} ended:\n{graph.log(k)[-3000:]}"
        assert time.monotonic() < end, "".join(f"\n--- {k}\n{graph.log(k)[-1500:]}" for k in graph.procs)
        time.sleep(0.1)


def test_repetitions_with_learning_equal_the_offline_repeat(graph, model):
    p = params("preshape-friction", None, "full", "lockstep", str(graph.out))["/**"]["ros__parameters"]
    p.update(repetitions=REPETITIONS, learn=True, state_publish_period=0.0, diagnostics_period=0.1)
    graph.start_all(graph.write_params(p))
    got = summaries(graph, REPETITIONS, timeout=90)
    want = repeat(model, REPETITIONS).repetitions
    assert [g["repetition"] for g in got] == list(range(1, REPETITIONS + 1))
    for g, w in zip(got, want):
        assert abs(g["mean_tracking_error_mm"] - w.metrics["mean_tracking_error_mm"]) < 1e-3  # 1 µm
        assert g["mean_geometric_error_mm"] == pytest.approx(w.metrics["mean_geometric_error_mm"], abs=1e-3)
    # the learning worked in the graph as offline: the third motion well below the first
    assert got[2]["mean_tracking_error_mm"] < 0.5 * got[0]["mean_tracking_error_mm"]
