"""The private rclpy calls of toc_ros.nodes.rclpy_private, each exercised as the module makes it,
and the version check: an rclpy upgrade that renames or changes one of them fails here."""

import threading
import time

import pytest
import rclpy
from rclpy.context import Context
from sensor_msgs.msg import JointState

from toc_ros.nodes import rclpy_private, topics
from toc_ros.nodes.wire import JointStateEncoder, decode_joint_state


def test_the_installed_rclpy_is_the_one_the_private_calls_were_written_for():
    rclpy_private.check_version()  # (the import did it too)
    assert rclpy_private.installed_rclpy().items() & rclpy_private.WRITTEN_FOR.items()


@pytest.mark.parametrize("found", [{"ros-rclpy": "7.1.7", "rclpy": "7.1.5"}, {"rclpy": "8.0.0"}, {}])
def test_another_rclpy_is_refused_naming_both_versions(found):
    with pytest.raises(ImportError, match=r"written for ros-rclpy 7\.1\.6, rclpy 7\.1\.5; installed: "):
        rclpy_private.check_version(found)


def test_wait_set_take_message_and_guard_conditions_work_as_the_reader_uses_them(bare_node):
    node = bare_node
    # the exact private objects and calls of WaitSetReader
    assert callable(rclpy_private._rclpy.WaitSet) and callable(rclpy_private.SignalHandlerGuardCondition)
    sub = node.create_subscription(JointState, topics.JOINT_STATES, lambda m: None, topics.LOOP, raw=True)
    assert sub.handle.take_message(sub.msg_type, sub.raw) is None  # nothing yet: None, not an error
    pub = node.create_publisher(JointState, topics.JOINT_STATES, topics.LOOP)
    end = time.monotonic() + 10
    while pub.get_subscription_count() < 1 and time.monotonic() < end:
        time.sleep(0.01)
    reader = rclpy_private.WaitSetReader(node, [sub])
    try:
        assert reader.wait(0.0) == [False]
        data = JointStateEncoder(["joint1", "joint2"])(7_000_000, [0.1, 0.2])
        pub.publish(data)
        assert reader.wait(5.0) == [True]
        got = reader.take(sub)
        assert isinstance(got, bytes) and decode_joint_state(got).ns == 7_000_000
        assert reader.take(sub) is None
        # the wake-up guard condition ends a wait at once, from another thread
        threading.Timer(0.05, reader.wake).start()
        t0 = time.monotonic()
        assert reader.wait(5.0) == [False]
        assert time.monotonic() - t0 < 2.0
        # a message object, when the subscription is not raw
        sub2 = node.create_subscription(JointState, topics.JOINT_STATES, lambda m: None, topics.LOOP)
        r2 = rclpy_private.WaitSetReader(node, [sub2])
        end = time.monotonic() + 10
        while pub.get_subscription_count() < 2 and time.monotonic() < end:
            time.sleep(0.01)
        pub.publish(data)
        assert r2.wait(5.0) == [True]
        assert r2.take(sub2).header.stamp.nanosec == 7_000_000
        r2.destroy()
    finally:
        reader.destroy()


def test_rcl_refusing_arguments_raises_the_private_error_type(domain_id):
    ctx = Context()
    with pytest.raises(rclpy_private.RCLError) as got:
        rclpy.init(context=ctx, args=["x", "--ros-args", "--params-file", "/nonexistent/params.yaml"])
    assert type(got.value).__name__ == "RCLError"  # runtime.init recognises it by this name
