"""Every use of rclpy's private internals in toc_ros, for one rclpy release only.

`WaitSetReader` blocks on a few subscriptions with rclpy's own rcl wait set object
(`rclpy.impl.implementation_singleton.rclpy_implementation.WaitSet`, used the way
`rclpy.wait_for_message` uses it) and takes their messages with `Subscription.handle.take_message`,
without any executor: the nodes' default reader (TOC_ROS_READER=private), measured against
the public one (`runtime.ExecutorReader`) by `toc-ros bench ros`.
`RCLError` is the error rcl raises when it refuses the start arguments.

These names are not part of rclpy's public API: importing this module with another rclpy
than `WRITTEN_FOR` raises ImportError naming both versions, and test/ros/test_rclpy_private.py
exercises each private call, so that an upgrade which changes them fails there, loudly.
"""

from __future__ import annotations

import importlib.metadata

# distribution -> version: rclpy 7.1.6 from PyPI (ros-rclpy) carries upstream rclpy 7.1.5
WRITTEN_FOR = {"ros-rclpy": "7.1.6", "rclpy": "7.1.5"}


def installed_rclpy() -> dict:
    """{distribution: version} of the distributions in WRITTEN_FOR that are installed (each
    looked up by name: scanning every installed distribution for the rclpy package took 1.9 s
    of each node's start-up)."""
    found = {}
    for dist in WRITTEN_FOR:
        try:
            found[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            pass
    return found


def check_version(found: dict | None = None) -> None:
    """ImportError unless the installed rclpy is the one this module was written for."""
    found = installed_rclpy() if found is None else found
    if not found or any(WRITTEN_FOR.get(d, v) != v for d, v in found.items()) \
            or not set(found) & set(WRITTEN_FOR):
        want = ", ".join(f"{d} {v}" for d, v in WRITTEN_FOR.items())
        have = ", ".join(f"{d} {v}" for d, v in found.items()) or "none found"
        raise ImportError(f"toc_ros.nodes.rclpy_private uses private rclpy internals written for {want}; "
                          f"installed: {have}. Run with TOC_ROS_READER=events (public API only) and check "
                          "test/ros/test_rclpy_private.py before updating WRITTEN_FOR")


check_version()

from rclpy.guard_condition import GuardCondition  # noqa: E402
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy  # noqa: E402
from rclpy.signals import SignalHandlerGuardCondition  # noqa: E402

RCLError = _rclpy.RCLError


class WaitSetReader:
    """Block on a few subscriptions (and a wake-up guard, and SIGINT) without the executor.

    The subscriptions must be in a `runtime.Bypass` callback group, which keeps the node's
    executor from waiting on them or taking from them.

    Examples
    --------
    >>> reader = WaitSetReader(node, [sub])          # doctest: +SKIP
    >>> if reader.wait(0.1)[0]:                       # doctest: +SKIP
    ...     msg = reader.take(sub)
    """

    def __init__(self, node, subscriptions):
        self._subs = list(subscriptions)
        ctx = node.context
        self._ws = _rclpy.WaitSet(len(self._subs), 2, 0, 0, 0, 0, ctx.handle)
        self._sigint = SignalHandlerGuardCondition(ctx)
        self._wake = GuardCondition(None, None, ctx)
        self._handles = [s.handle for s in self._subs]

    def wait(self, timeout_s: float) -> list[bool]:
        """Wait up to `timeout_s` for a message or a wake-up; readiness of each subscription."""
        ws = self._ws
        ws.clear_entities()
        for h in self._handles:
            ws.add_subscription(h)
        ws.add_guard_condition(self._sigint.handle)
        ws.add_guard_condition(self._wake.handle)
        ws.wait(max(0, int(timeout_s * 1e9)))
        return [ws.is_ready("subscription", i) for i in range(len(self._handles))]

    @staticmethod
    def take(sub):
        """The next message of `sub`, or None."""
        got = sub.handle.take_message(sub.msg_type, sub.raw)
        return None if got is None else got[0]

    def wake(self) -> None:
        """Make a `wait` in progress (on the loop thread) return now."""
        self._wake.trigger()

    def destroy(self) -> None:
        self._sigint.destroy()
        self._wake.destroy()
