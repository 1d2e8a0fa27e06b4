"""A service call that is answered: send, wait a while, send again.

With Fast DDS a service can take a request before it has matched the client's response
reader; its answer is then dropped and the client waits forever (rmw_fastrtps#842, open for
Humble and Jazzy; `wait_for_service` sees only the request side). The request is therefore
sent again every `resend_after` seconds until one is answered. Use it for requests that may
be applied twice (parameter gets and sets, a replan).
"""

from __future__ import annotations

import time
from collections.abc import Callable

from rclpy.executors import Executor
from rclpy.task import Future


def call_until_answered(executor: Executor, send: Callable[[], Future], timeout: float,
                        what: str, resend_after: float = 2.0):
    """The result of the first answered `send()` within `timeout` s; TimeoutError otherwise."""
    end = time.monotonic() + timeout
    while True:
        future = send()
        wait = min(resend_after, end - time.monotonic())
        executor.spin_until_future_complete(future, timeout_sec=max(wait, 0.0))
        if future.done():
            return future.result()
        future.cancel()
        if time.monotonic() >= end:
            raise TimeoutError(f"no answer to {what} within {timeout} s")
