"""Write serialized ROS 2 messages to an MCAP file, as rosbag2 does (profile ``ros2``).

Each channel's schema is the message definition in ``ros2msg`` encoding, built from the
``.msg`` files the installed message packages ship in ``<prefix>/share/<pkg>/msg/``: the
type's own definition, then each type it uses, once, after a line of ``=`` and
``MSG: pkg/Type`` (the layout rosbag2, Foxglove and PlotJuggler read). Messages are stored as
received: CDR bytes, no re-serialisation. Each channel carries the QoS profiles its
publishers offered in its metadata, as rosbag2 writes them (``offered_qos_profiles``: the
YAML text of a list of profiles, policies by name, durations as sec/nsec), so that
`ros2 bag play` republishes a topic as it was offered (the trajectories transient local).
"""

from __future__ import annotations

import re
from pathlib import Path

import yaml
from ament_index_python.packages import get_package_share_directory
from mcap.writer import CompressionType, Writer

PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
              "int32", "uint32", "int64", "uint64", "string", "wstring"}
SEPARATOR = "=" * 80


def _msg_file(full_type: str) -> Path:
    pkg, _, name = full_type.partition("/")
    return Path(get_package_share_directory(pkg)) / "msg" / f"{name}.msg"


def _dependencies(text: str, pkg: str) -> list[str]:
    """Message types the fields of a .msg text use, as "pkg/Type" (constants and primitives skipped)."""
    deps = []
    for line in text.splitlines():
        tokens = line.split("#", 1)[0].split()
        if len(tokens) < 2 or "=" in tokens[1]:
            continue  # blank, comment, or a constant "TYPE NAME=VALUE"
        base = re.sub(r"(<=\d+)?(\[[^\]]*\])?$", "", tokens[0])
        if base in PRIMITIVES:
            continue
        if base == "Header":
            base = "std_msgs/Header"
        deps.append(base if "/" in base else f"{pkg}/{base}")
    return deps


def message_definition(ros_type: str) -> str:
    """The ros2msg schema text of `ros_type` ("pkg/msg/Type" or "pkg/Type")."""
    full = ros_type.replace("/msg/", "/")
    text = _msg_file(full).read_text()
    parts, seen, queue = [text.rstrip("\n")], {full}, _dependencies(text, full.split("/")[0])
    while queue:
        dep = queue.pop(0)
        if dep in seen:
            continue
        seen.add(dep)
        dep_text = _msg_file(dep).read_text()
        parts.append(f"{SEPARATOR}\nMSG: {dep}\n{dep_text.rstrip(chr(10))}")
        queue.extend(_dependencies(dep_text, dep.split("/")[0]))
    return "\n".join(parts) + "\n"


def _duration(d) -> dict:
    ns = int(d.nanoseconds)
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _policy(value) -> str:
    """A QoS policy enum as rosbag2 names it ("keep_last", "transient_local", ...)."""
    return getattr(value, "name", str(value)).lower()


def offered_qos_profiles(profiles) -> str:
    """The ``offered_qos_profiles`` metadata of a channel: rclpy QoSProfiles (those of the
    topic's publishers, `TopicEndpointInfo.qos_profile`) as rosbag2's YAML list."""
    out = [{"history": _policy(q.history), "depth": int(q.depth), "reliability": _policy(q.reliability),
            "durability": _policy(q.durability), "deadline": _duration(q.deadline),
            "lifespan": _duration(q.lifespan), "liveliness": _policy(q.liveliness),
            "liveliness_lease_duration": _duration(q.liveliness_lease_duration),
            "avoid_ros_namespace_conventions": bool(q.avoid_ros_namespace_conventions)}
           for q in profiles]
    return yaml.safe_dump(out, sort_keys=False, default_flow_style=False)


class McapWriter:
    """Append serialized messages of any number of topics to one MCAP file."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "wb")  # noqa: SIM115 - closed in close()
        self._writer = Writer(self._file, compression=CompressionType.ZSTD)
        self._writer.start(profile="ros2", library="toc_ros")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self.counts: dict[str, int] = {}

    def add_topic(self, topic: str, ros_type: str, offered_qos=()) -> None:
        """Register a topic of type "pkg/msg/Type" whose publishers offer the QoS profiles
        `offered_qos` (rclpy QoSProfiles; idempotent)."""
        if topic in self._channels:
            return
        if ros_type not in self._schemas:
            data = message_definition(ros_type).encode()
            self._schemas[ros_type] = self._writer.register_schema(ros_type, "ros2msg", data)
        metadata = {"offered_qos_profiles": offered_qos_profiles(offered_qos) if offered_qos else ""}
        self._channels[topic] = self._writer.register_channel(topic, "cdr", self._schemas[ros_type],
                                                              metadata)
        self.counts[topic] = 0

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None):
        channel = self._channels[topic]
        self._writer.add_message(channel, log_time_ns, data,
                                 log_time_ns if publish_time_ns is None else publish_time_ns,
                                 sequence=self.counts[topic])
        self.counts[topic] += 1

    def close(self) -> None:
        if self._file.closed:
            return
        self._writer.finish()
        self._file.close()
