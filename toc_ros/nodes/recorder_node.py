"""recorder: records every topic of a run to an MCAP file (rosbag2's storage format in Jazzy).

Topics are discovered as they appear (every `discovery_period` s) and subscribed raw, with
the durability and reliability of their publishers (so the transient-local plans are caught
even when they were published first); messages are written as received, CDR bytes, stamped
with the time the recorder took them; each channel's metadata holds the QoS profiles its
publishers offered (`offered_qos_profiles`, as rosbag2 writes it), so that `ros2 bag play`
republishes the trajectories transient local. The file is finished when the node ends (SIGINT/SIGTERM),
and readable by `ros2 bag`, Foxglove and PlotJuggler.

The subscriptions are read on the node's main thread through `runtime.DirectReader` (the
executor only runs discovery and parameters): taking some 3,000 messages a second through
executor callbacks cost about a third of a core, taken from the lock-step pair. The loop takes
what has come, then sleeps `batch_period` s: a wake-up per message (some 3,000 a second in a
lock-step run) cost the recorder about twice the CPU and the lock-step pair some 12 % of its
rate on 2 cores (docs/ros.md). Messages are stamped when taken, so a stamp can be up to
`batch_period` later than the message's arrival (0: each message taken as it comes). A topic found
by discovery is handed to the main thread, which registers it with the writer and rebuilds its
wait set; its first messages wait in the subscription's queue until then (at most `WAIT` s).

Parameters: `output` (file path), `topics` (names to record; empty: all but /rosout and
/parameter_events), `discovery_period` (s), `batch_period` (s).
"""

from __future__ import annotations

import importlib
import queue
import sys
import time

from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..core.errors import ConfigError
from . import runtime
from .mcap_writer import McapWriter

IGNORED = {"/rosout", "/parameter_events"}
WAIT = 0.02  # s: longest wait of the main loop (new topics are picked up then)


def message_class(ros_type: str):
    """The Python class of "pkg/msg/Type"."""
    pkg, kind, name = ros_type.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


class RecorderNode(runtime.GraphNode):
    def __init__(self):
        super().__init__("recorder")
        self.declare_parameter("output", "record.mcap", ParameterDescriptor(
            description="MCAP file to write (directories are created)", read_only=True))
        self.declare_parameter("topics", [""], ParameterDescriptor(
            description="topics to record; empty: every topic but /rosout and /parameter_events",
            read_only=True))
        self.declare_parameter("discovery_period", 0.05, ParameterDescriptor(
            description="s between looks for new topics (0.001 to 10)", read_only=True))
        self.declare_parameter("batch_period", 0.005, ParameterDescriptor(
            description="s the loop sleeps after taking what had come (0 to 0.1; 0: each message "
            "as it comes; a message's log time is up to this late)", read_only=True))
        self.add_on_set_parameters_callback(
            lambda params: SetParametersResult(successful=False, reason="recorder parameters are "
                                               "read-only; restart the node to change them"))
        output = self.get_parameter("output").value
        period = self.get_parameter("discovery_period").value
        self.batch_period = self.get_parameter("batch_period").value
        if not output:
            raise ConfigError("recorder: parameter output: expected a file path, got ''")
        if not 0.001 <= period <= 10.0:
            raise ConfigError(f"recorder: parameter discovery_period: expected 0.001 to 10 s, "
                                   f"got {period}")
        if not 0.0 <= self.batch_period <= 0.1:
            raise ConfigError(f"recorder: parameter batch_period: expected 0 to 0.1 s, "
                              f"got {self.batch_period}")
        self.wanted = {t for t in self.get_parameter("topics").value if t}
        self.writer = McapWriter(output)
        self._subs = {}                  # topic -> subscription (executor thread)
        self._found = queue.SimpleQueue()  # (topic, type, subscription) for the main thread
        self._bypass = runtime.Bypass()
        self.create_timer(period, self.discover)
        self.get_logger().info(f"recording {'all topics' if not self.wanted else sorted(self.wanted)} "
                               f"to {output}")

    def discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self._subs or topic in IGNORED or (self.wanted and topic not in self.wanted):
                continue
            pubs = self.get_publishers_info_by_topic(topic)
            if not pubs:
                continue
            latched = any(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in pubs)
            reliable = all(p.qos_profile.reliability == ReliabilityPolicy.RELIABLE for p in pubs)
            qos = QoSProfile(
                depth=10000, history=HistoryPolicy.KEEP_LAST,
                reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
            ros_type = types[0]
            sub = self.create_subscription(message_class(ros_type), topic, lambda data: None, qos,
                                           raw=True, callback_group=self._bypass)
            self._subs[topic] = sub
            self._found.put((topic, ros_type, sub, [p.qos_profile for p in pubs]))

    def run(self) -> None:
        self.start_background_executor()
        reading = []  # (topic, subscription), in the reader's order
        reader = runtime.DirectReader(self, [])
        try:
            while self.ok():
                ready = reader.wait(WAIT)
                for (topic, sub), got in zip(reading, ready):
                    if got:
                        while (data := reader.take(sub)) is not None:
                            self.writer.write(topic, data, time.time_ns())
                if self.batch_period and any(ready):
                    time.sleep(self.batch_period)
                if not self._found.empty():
                    while not self._found.empty():
                        topic, ros_type, sub, offered = self._found.get()
                        self.writer.add_topic(topic, ros_type, offered)
                        reading.append((topic, sub))
                    reader.destroy()
                    reader = runtime.DirectReader(self, [sub for _, sub in reading])
        finally:
            reader.destroy()

    def close(self) -> None:
        super().close()
        self.writer.close()
        counts = ", ".join(f"{t}: {n}" for t, n in sorted(self.writer.counts.items()))
        # the context is already shut down here (rosout is gone): plain stderr
        print(f"[recorder] wrote {self.writer.path} ({counts})", file=sys.stderr)


def main(args=None) -> int:
    return runtime.main(RecorderNode, args)


if __name__ == "__main__":
    sys.exit(main())
