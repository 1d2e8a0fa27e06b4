"""Nodes forked from the fork server (`nodes.forker`) behave as nodes started by `python -m`.

The same lock-step run scores as the offline runner (as in test_lockstep), a refusal and a
signal end a forked node with the codes of a node started by hand, and a node does not
outlive the server it was forked from.
"""

import os
import signal
import time

import pytest

from toc_ros.core.sim.metrics import evaluate
from toc_ros.core.sim.runner import simulate
from toc_ros.nodes.forker import NodeForker
from toc_ros.nodes.graph import NodeGraph
from toc_ros.nodes.launch_tools import params


@pytest.fixture
def forked(graph):
    assert graph.forker is not None  # (conftest's graph forks its nodes)
    return graph


def gone(pid: int, timeout: float) -> bool:
    """Whether process `pid` has ended (and been reaped) within `timeout` s."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.02)
    return False


def test_a_forked_lockstep_graph_scores_the_motion_as_the_offline_runner(forked, model):
    p = params("preshape-friction", None, "full", "lockstep", str(forked.out))["/**"]["ros__parameters"]
    forked.start_all(forked.write_params(p))
    got = forked.summary(timeout=90)
    sim = simulate(model, "preshape-friction", "full")
    want = evaluate(model, sim.trajectory, sim.run, sim.reference)
    # the same calls in the same order as offline (test_lockstep): within 1 µm
    assert got["mean_tracking_error_mm"] == pytest.approx(want["mean_tracking_error_mm"], abs=1e-3)
    assert got["max_tracking_error_mm"] == pytest.approx(want["max_tracking_error_mm"], abs=1e-3)
    codes = forked.stop_all()
    assert codes == dict.fromkeys(codes, 0), codes


def test_a_forked_node_refusing_a_parameter_exits_with_2_and_says_why(forked):
    forked.start("controller", ros_args=["-p", "controller.kpp:=[1.0, 1.0]"])
    assert forked.procs["controller"].wait(timeout=60) == 2
    lines = [line for line in forked.log("controller").splitlines() if line.strip()]
    assert len(lines) == 1 and "unknown parameter 'controller.kpp' on the command line" in lines[0], lines


def test_sigterm_ends_a_forked_node_with_0(forked):
    forked.start("controller")
    forked.wait_for_log("controller", "waiting for a reference_trajectory", timeout=60)
    t = time.monotonic()
    assert forked.stop("controller", signal.SIGTERM, grace=5.0) == 0
    assert time.monotonic() - t < 2.0


def test_a_forked_node_ends_with_its_server(domain_id, tmp_path):
    forker = NodeForker()
    with NodeGraph(tmp_path, domain_id, forker=forker) as g:
        g.start("evaluator")
        g.wait_for_log("evaluator", "waiting for a plan", timeout=60)
        pid = g.procs["evaluator"].pid
        forker.close()  # the server ends: the kernel sends its nodes SIGTERM
        assert gone(pid, 5.0)
        assert g.procs["evaluator"].poll() is not None  # the handle knows it ended


def test_the_forker_starts_only_toc_ros_nodes(forker):
    with pytest.raises(ValueError, match="node: 'bash'"):
        forker.start("bash", [], {}, os.devnull)


def test_a_node_forked_with_other_import_time_variables_imports_with_them(forked, forker):
    # TOC_ROS_READER is read as runtime is imported: a server of its own, whose import fails
    # as that of `python -m` would, in the node's log and with code 1
    forked.env["TOC_ROS_READER"] = "bogus"
    forked.start("controller")
    assert forked.procs["controller"].wait(timeout=60) == 1
    assert "TOC_ROS_READER='bogus': expected one of" in forked.log("controller")
    del forked.env["TOC_ROS_READER"]
    forked.start("controller", key="controller2")  # the first server, unchanged
    forked.wait_for_log("controller2", "waiting for a reference_trajectory", timeout=60)
