"""`runtime.LoopLog`: lines from a loop thread reach the node's log through its executor, in order,
each at its level, and the loop thread does not wait for them to be written."""

from __future__ import annotations

import threading

from rclpy.executors import SingleThreadedExecutor

from toc_ros.nodes import runtime


def test_lines_from_the_loop_thread_are_written_by_the_executor_in_order(bare_node):
    node = bare_node
    written = []

    class Recorder:  # stands for rclpy's logger: which thread wrote what, at which level
        def __getattr__(self, level):
            return lambda text: written.append((level, text, threading.current_thread().name))

    node.get_logger = Recorder  # (LoopLog takes the node's logger once, at construction)
    log = runtime.LoopLog(node, "ready")
    assert written == [("info", "ready", threading.current_thread().name)]  # at once, up front
    written.clear()
    loop = threading.Thread(target=lambda: (log.info("a"), log.warning("b"), log.error("c")), name="loop")
    loop.start()
    loop.join()
    assert written == []  # queued: nothing written on the loop thread
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    executor.spin_once(timeout_sec=2.0)
    me = threading.current_thread().name
    assert written == [("info", "a", me), ("warning", "b", me), ("error", "c", me)]
    executor.shutdown()
