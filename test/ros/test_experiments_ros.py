"""`experiments --ros`: a closed-loop case through the node graph, forked and recorded (the
default) and as `python -m` processes without the recorder, scores as the offline runner (the
same computation in processes: the mean tracking error within 1 µm, as in test_lockstep)."""

import pytest

from toc_ros.experiments.ros_loop import RosLoop


@pytest.mark.parametrize("fork, record", [(True, True), (False, False)],
                         ids=["forked-recorded", "python-m-not-recorded"])
def test_a_case_through_the_graph_scores_as_offline(tmp_path, domain_id, model, fork, record):
    loop = RosLoop(tmp_path, domain_id=domain_id, fork=fork, record=record)
    try:
        run = loop(model, "trapezoid", None, 10.0, None, 8.0)
    finally:
        if loop.forker is not None:
            loop.forker.close()
    got, want = run.metrics, run.offline_metrics
    assert set(got) == set(want)
    for key in ("mean_tracking_error_mm", "max_tracking_error_mm", "final_tracking_error_mm"):
        assert got[key] == pytest.approx(want[key], abs=1e-3), key
    mcap = tmp_path / "ros" / "01_trapezoid" / "attempt1" / "run.mcap"
    assert (mcap.stat().st_size > 0) if record else not mcap.exists()
