"""`runtime.GraphNode.close`: the background executor thread ends even when the context's
shutdown does not wake its wait (rclpy sometimes loses that wake-up)."""

from __future__ import annotations

import threading
import time

import rclpy
from rclpy.context import Context

from toc_ros.nodes import runtime


class _DeafExecutor:
    """Spins until woken twice: the shutdown's wake-up is lost, as rclpy's sometimes is."""

    def __init__(self):
        self.wakes = 0
        self.woken = threading.Event()

    def spin(self):
        self.woken.wait(10.0)

    def wake(self):
        self.wakes += 1
        if self.wakes >= 2:
            self.woken.set()

    def shutdown(self, timeout_sec=None):
        pass


def test_close_wakes_an_executor_that_missed_the_shutdown(domain_id):
    ctx = Context()
    rclpy.init(context=ctx)
    node = runtime.GraphNode("deaf_executor_probe", context=ctx)
    try:
        deaf = _DeafExecutor()
        node._executor = deaf
        ctx.on_shutdown(deaf.wake)  # the first wake-up: the one the shutdown sends
        node._thread = threading.Thread(target=deaf.spin, daemon=True)
        node._thread.start()
        t0 = time.monotonic()
        node.close()
        assert not node._thread.is_alive()
        assert time.monotonic() - t0 < 0.5  # woken again within one 50 ms join, not after 1 s
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
