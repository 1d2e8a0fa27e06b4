"""`experiments --ros`: a closed-loop case through the node graph, forked (the default) and as
`python -m` processes, scores as the offline runner (the same computation in processes: the
mean tracking error within 1 µm, as in test_lockstep)."""

import pytest

from toc_ros.experiments.ros_loop import RosLoop


@pytest.mark.parametrize("fork", [True, False], ids=["forked", "python-m"])
def test_a_case_through_the_graph_scores_as_offline(tmp_path, domain_id, model, fork):
    loop = RosLoop(tmp_path, domain_id=domain_id, fork=fork)
    try:
        run = loop(model, "trapezoid", None, 10.0, None, 8.0)
    finally:
        if loop.forker is not None:
            loop.forker.close()
    got, want = run.metrics, run.offline_metrics
    assert set(got) == set(want)
    for key in ("mean_tracking_error_mm", "max_tracking_error_mm", "final_tracking_error_mm"):
        assert got[key] == pytest.approx(want[key], abs=1e-3), key
    assert (tmp_path / "ros" / "01_trapezoid" / "attempt1" / "run.mcap").stat().st_size > 0
