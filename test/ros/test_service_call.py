"""A request whose answer is lost is sent again until one is answered, within the timeout."""

import pytest
from rclpy.task import Future

from toc_ros.nodes.service_call import call_until_answered


class LossyService:
    """Answers only the `answered`-th request and after; the earlier answers are lost."""

    def __init__(self, answered: int):
        self.answered, self.sent, self.waits = answered, [], []

    def send(self) -> Future:
        future = Future()
        self.sent.append(future)
        return future

    def spin_until_future_complete(self, future, timeout_sec):
        self.waits.append(timeout_sec)
        if len(self.sent) >= self.answered:
            future.set_result(f"answer to request {len(self.sent)}")


def test_the_third_request_is_answered_after_two_were_lost():
    service = LossyService(answered=3)
    assert call_until_answered(service, service.send, 10.0, "get", resend_after=0.01) == "answer to request 3"
    assert len(service.sent) == 3
    assert all(f.cancelled() for f in service.sent[:2]) and service.sent[2].done()
    assert all(w == pytest.approx(0.01, abs=1e-9) for w in service.waits)


def test_no_answer_within_the_timeout_names_the_request():
    service = LossyService(answered=10**9)
    with pytest.raises(TimeoutError, match="no answer to /planner/replan within 0.05 s"):
        call_until_answered(service, service.send, 0.05, "/planner/replan", resend_after=0.01)
    assert len(service.sent) >= 2  # sent again, not waited on once
