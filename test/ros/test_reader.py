"""The public readers of toc_ros.nodes.runtime (EventsExecutor, SingleThreadedExecutor), in
this process: what the loops rely on (ready, take, drain, a late take, wake-up)."""

import threading
import time

import pytest
import rclpy
from rclpy.node import Node
from sensor_msgs.msg import JointState

from toc_ros.nodes import runtime, topics
from toc_ros.nodes.wire import JointStateEncoder, decode_joint_state


@pytest.fixture(params=["events", "single"])
def reader_node(request, domain_id):
    before = runtime.READER
    runtime.use_reader(request.param)
    rclpy.init()
    node = Node("reader_probe")
    yield node
    runtime.close_loop()
    node.destroy_node()
    rclpy.try_shutdown()
    runtime.use_reader(before)


def _wait_matched(pub, n=1):
    end = time.monotonic() + 10
    while pub.get_subscription_count() < n and time.monotonic() < end:
        time.sleep(0.01)
    assert pub.get_subscription_count() >= n


def test_a_bypass_subscription_is_read_through_the_public_reader(reader_node):
    node = reader_node
    pub = node.create_publisher(JointState, topics.JOINT_STATES, topics.LOOP)
    sub = node.create_subscription(JointState, topics.JOINT_STATES, lambda m: None, topics.LOOP,
                                   callback_group=runtime.Bypass(), raw=True)
    _wait_matched(pub)
    encode = JointStateEncoder(["joint1", "joint2"])
    pub.publish(encode(1_000_000, [0.1, 0.2]))  # before the reader exists: kept by the mirror
    reader = runtime.DirectReader(node, [sub])
    assert isinstance(reader, runtime.ExecutorReader)
    assert sub not in node.subscriptions  # the mirror reads, the original is gone
    assert pub.get_subscription_count() == 1
    assert reader.wait(5.0) == [True]
    assert decode_joint_state(reader.take(sub)).ns == 1_000_000
    assert reader.take(sub) is None
    for k in (2, 3, 4):
        pub.publish(encode(k * 1_000_000, [0.1, 0.2]))
    got = []
    end = time.monotonic() + 5
    while len(got) < 3 and time.monotonic() < end:
        if reader.wait(0.5)[0]:
            while (d := reader.take(sub)) is not None:
                got.append(decode_joint_state(d).ns)
    assert got == [2_000_000, 3_000_000, 4_000_000]
    # a late loop takes without waiting: the newest message is polled for
    pub.publish(encode(5_000_000, [0.1, 0.2]))
    time.sleep(0.2)
    d = None
    end = time.monotonic() + 5
    while d is None and time.monotonic() < end:
        d = reader.take(sub)
    assert decode_joint_state(d).ns == 5_000_000
    # a wake-up from another thread ends a wait at once
    threading.Timer(0.05, reader.wake).start()
    t0 = time.monotonic()
    assert reader.wait(5.0) == [False]
    assert time.monotonic() - t0 < 2.0


def test_an_unknown_reader_is_refused():
    assert runtime.READER in runtime.READERS
    with pytest.raises(ValueError, match="expected one of events, single, private"):
        runtime.use_reader("fast")
