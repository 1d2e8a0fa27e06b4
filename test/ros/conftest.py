"""Fixtures of the ROS tests: an isolated domain per test, in-process probe nodes, node processes.

Every test gets a ROS_DOMAIN_ID of its own (claimed with a lock file, so that concurrent
pytest sessions on the same host do not share one), with
discovery limited to this machine and ROS_PYTHON_CHECK_FIELDS=1, so that a wrongly typed
message field fails at once. Node processes are started through `NodeGraph`, whose exit
stops all of them (process groups, SIGKILL after a grace period) even when the test failed:
forked from one fork server (`graph`), or each a new interpreter (`spawned_graph`) where the
process's own start and end are under test.
"""

from __future__ import annotations

import itertools
import os
import sys
import time
from pathlib import Path

import pytest

# read by each message module when it is first imported: set before any of them is
os.environ.setdefault("ROS_PYTHON_CHECK_FIELDS", "1")
rclpy = pytest.importorskip("rclpy")

from rclpy.context import Context  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402

from toc_ros.nodes.forker import NodeForker  # noqa: E402
from toc_ros.nodes.graph import DDS_PROFILE_ENV, DomainClaim, NodeGraph, dds_profile_file  # noqa: E402
from toc_ros.nodes.service_call import call_until_answered  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
# the probes announce themselves as the nodes do (`graph.DDS_PROFILE`; Fast DDS reads it once per
# process, at its first participant): with the 3 s default a node graph can be through a
# motion before its plant has heard of a probe created earlier
os.environ.setdefault(DDS_PROFILE_ENV, dds_profile_file())
_domains = itertools.count()


def pytest_collection_modifyitems(items):
    for item in items:
        if "test/ros" in str(item.fspath).replace(os.sep, "/"):
            item.add_marker(pytest.mark.ros)


@pytest.fixture
def domain_id(monkeypatch):
    """A domain of this test's own: a lock file per id keeps concurrent test sessions (and
    benchmarks) on the same host apart."""
    claim = DomainClaim(os.getpid() * 7 + next(_domains))
    d = claim.id
    monkeypatch.setenv("ROS_DOMAIN_ID", str(d))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    monkeypatch.setenv("ROS_PYTHON_CHECK_FIELDS", "1")
    if not os.environ.get("AMENT_PREFIX_PATH"):  # scripts/test.sh sets it; pytest alone may not
        monkeypatch.setenv("AMENT_PREFIX_PATH", sys.prefix)
    monkeypatch.setenv("PYTHONPATH", str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    monkeypatch.chdir(REPO)  # `python -m toc_ros.nodes...` runs the working tree's code
    yield d
    claim.release()


class Probe:
    """In-process helper node with its own context and executor: publish, collect, wait."""

    def __init__(self, name: str = "probe"):
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = Node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.inbox: dict[str, list] = {}

    def listen(self, msg_type, topic: str, qos):
        box = self.inbox.setdefault(topic, [])
        self.node.create_subscription(msg_type, topic, box.append, qos)
        return box

    def publisher(self, msg_type, topic: str, qos):
        return self.node.create_publisher(msg_type, topic, qos)

    def spin_until(self, predicate, timeout: float, what: str = "condition"):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.05)
            value = predicate()
            if value:
                return value
        raise AssertionError(f"timed out after {timeout} s waiting for {what}")

    def call(self, srv_type, service: str, request, timeout: float = 20.0):
        """The answer of `service` to `request` (sent again while unanswered, see service_call)."""
        client = self.node.create_client(srv_type, service)
        try:
            assert client.wait_for_service(timeout_sec=timeout), f"no {service}"
            return call_until_answered(self.executor, lambda: client.call_async(request), timeout, service)
        finally:
            self.node.destroy_client(client)

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)

    def add(self, node) -> None:
        self.executor.add_node(node)

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        for n in list(self.executor.get_nodes()):
            n.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def probe(domain_id):
    p = Probe()
    yield p
    p.close()


@pytest.fixture
def bare_node(domain_id):
    """A plain node in a context of its own, no executor: for tests that drive rclpy by hand."""
    ctx = Context()
    rclpy.init(context=ctx)
    node = Node("bare_probe", context=ctx)
    yield node
    node.destroy_node()
    rclpy.try_shutdown(context=ctx)


@pytest.fixture(scope="session")
def forker():
    f = NodeForker()
    yield f
    f.close()


@pytest.fixture
def graph(domain_id, tmp_path, forker):
    """Node processes forked from the session's fork server (`nodes.forker`: the same main()
    of each node as under `python -m`, without the imports of each start)."""
    with NodeGraph(tmp_path / "graph", domain_id, env={"ROS_PYTHON_CHECK_FIELDS": "1"}, forker=forker) as g:
        yield g


@pytest.fixture
def spawned_graph(domain_id, tmp_path):
    """Node processes started as `python -m toc_ros.nodes.<node>_node`, each a new interpreter:
    for the tests of a node's start-up and end as a process of its own."""
    with NodeGraph(tmp_path / "graph", domain_id, env={"ROS_PYTHON_CHECK_FIELDS": "1"}) as g:
        yield g


@pytest.fixture(scope="session")
def python():
    return sys.executable
