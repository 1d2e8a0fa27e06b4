"""Node plumbing shared by the five nodes: `main()`, the executor thread, and the direct path.

The 1 kHz path (state -> command -> state) cannot afford rclpy's executor: on a 2-core host a
round trip through two `SingleThreadedExecutor`s costs about 0.75 ms, against 0.26 ms when
each side blocks on an rcl wait set holding just its one subscription. So the looping nodes
(plant, controller, evaluator) put their hot subscriptions in a `Bypass` callback group,
which the executor never waits on or takes from, and read them with `DirectReader` in the
node's own loop on the main thread; everything else (parameters, services, trajectories,
diagnostics) runs in an ordinary executor on a background thread, which sleeps in rcl_wait
(without the GIL) while nothing happens. The wait set is rclpy's own implementation object,
used the way `rclpy.wait_for_message` uses it.
"""

from __future__ import annotations

import gc
import os
import re
import signal
import sys
import tempfile
import threading

import rclpy
from rclpy.callback_groups import CallbackGroup
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.guard_condition import GuardCondition
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerGuardCondition

from ..core.errors import TocError


class Bypass(CallbackGroup):
    """A callback group the executor never runs: its subscriptions are read with DirectReader."""

    def can_execute(self, entity) -> bool:
        return False

    def beginning_execution(self, entity) -> bool:
        return False

    def ending_execution(self, entity) -> None:
        pass


class DirectReader:
    """Block on a few subscriptions (and a wake-up guard, and SIGINT) without the executor.

    Examples
    --------
    >>> reader = DirectReader(node, [sub])           # doctest: +SKIP
    >>> if reader.wait(0.1)[0]:                       # doctest: +SKIP
    ...     msg = reader.take(sub)
    """

    def __init__(self, node: Node, subscriptions):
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


def realtime_priority(priority: int) -> str | None:
    """Put every thread of this process (the loop, the executor, the DDS threads) under
    SCHED_FIFO at `priority` (1..99); the reason when the OS refuses (no privilege), else None.
    The threads block between messages, and the kernel keeps 5 % of each core for the rest."""
    try:
        for tid in os.listdir("/proc/self/task"):
            os.sched_setscheduler(int(tid), os.SCHED_FIFO, os.sched_param(priority))
    except (OSError, AttributeError) as exc:
        return f"SCHED_FIFO {priority} refused ({exc}); running with normal scheduling"
    return None


def apply_priority(node, priority: int) -> None:
    if priority:
        refused = realtime_priority(priority)
        if refused:
            node.get_logger().warning(refused)


class GraphNode(Node):
    """Base of the toc_ros nodes: `run()` is the node's life; by default it spins the
    executor. Looping nodes start `start_background_executor()` and loop in `run()`."""

    def __init__(self, name: str, **kwargs):
        super().__init__(name, **kwargs)
        self._executor = None
        self._thread = None

    def start_background_executor(self) -> None:
        # what exists now (imports, model, config) lives as long as the node: keep it out of the
        # cyclic collector, whose full passes over it would stall the loop for milliseconds
        gc.freeze()
        self._executor = SingleThreadedExecutor(context=self.context)
        self._executor.add_node(self)
        self._thread = threading.Thread(target=self._spin, name=f"{self.get_name()}-executor", daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        try:
            self._executor.spin()
        except ExternalShutdownException:
            pass
        except Exception as exc:  # a callback failed: log it, the loop thread notices shutdown
            if self.context.ok():  # (errors while shutting down are expected: handles go away)
                self.get_logger().error(f"executor stopped: {type(exc).__name__}: {exc}")
                rclpy.try_shutdown(context=self.context)

    def ok(self) -> bool:
        return self.context.ok()

    def run(self) -> None:
        rclpy.spin(self)

    def close(self) -> None:
        """Stop the background executor (called by `main` before the node is destroyed)."""
        if self._executor is None:
            return
        # the executor's spin ends with the context (which wakes it); shutting the executor
        # down while its thread still waits would free the guard conditions that wait uses
        rclpy.try_shutdown(context=self.context)
        self._thread.join(timeout=1.0)
        if not self._thread.is_alive():  # (one still in a long callback ends with the process)
            self._executor.shutdown(timeout_sec=0)


class SignalExit:
    """SIGINT and SIGTERM as KeyboardInterrupt on the main thread, from `rclpy.init` to the
    node's clean-up.

    The Python handlers are installed before `rclpy.init`, whose own handlers (which shut the
    context down and wake every wait set) call them in turn. Python runs a handler on the main
    thread between two bytecodes, so a node interrupted anywhere (its constructor, a callback
    shaping a long plan, the evaluator scoring a long motion) leaves that code at once, also on
    SIGTERM, for which Python has no handler of its own. Only the first signal raises; one that
    comes during the clean-up (a second Ctrl-C, launch.sh's SIGTERM) is noted and ignored.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self):
        self.received = None  # the first signal's number
        self.armed = True
        for sig in self.SIGNALS:
            signal.signal(sig, self._handle)

    def _handle(self, signum, frame) -> None:
        if self.received is None:
            self.received = signum
        if self.armed:
            self.armed = False
            raise KeyboardInterrupt

    def disarm(self) -> None:
        self.armed = False


def init(args, name: str) -> str | None:
    """`rclpy.init(args)`; the reason in one line when rcl refuses the arguments (a params
    file it cannot parse, a malformed --ros-args), else None. rcl's own log lines about the
    refusal are held back, the reason says it."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as held:
        os.dup2(held.fileno(), 2)
        try:
            rclpy.init(args=args)
            refused = None
        except _rclpy.RCLError as exc:
            refused = " ".join(str(exc).split())
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        if refused is None:  # nothing refused: whatever rcl said goes out as it was
            held.seek(0)
            os.write(2, held.read())
    if refused is None:
        return None
    refused = refused.removeprefix("failed to initialize rcl: ")
    refused = re.sub(r", at /\S+:\d+", "", refused)  # rcl's source locations
    return f"{name}: refused to start: {refused}"


def main(node_cls, args=None) -> int:
    """Body of every node's main(): build, run until SIGINT/SIGTERM/shutdown, clean up.

    Returns 0 on a normal or interrupted end, 2 when the node refuses its start arguments or
    parameters (the reason is one line on stderr or in the log). SIGINT or SIGTERM at any
    moment, the node's construction included, ends it with 0 and no traceback.
    """
    signals = SignalExit()
    node, code = None, 0
    name = node_cls.__name__.removesuffix("Node").lower()
    try:
        refused = init(sys.argv if args is None else args, name)
        if refused is not None:
            print(refused, file=sys.stderr, flush=True)
            return 2
        node = node_cls()
        node.run()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except TocError as exc:
        if signals.received is None:
            name = node.get_name() if node is not None else name
            rclpy.logging.get_logger(name).error(f"refused to start: {exc}")
            code = 2
    except Exception:
        # a signal shut the context down while the node was being built or was publishing:
        # a normal end
        if signals.received is None and (node is None or node.context.ok()) and rclpy.ok():
            raise
    finally:
        signals.disarm()
        try:
            if node is not None:
                node.close()
                node.destroy_node()
        except (KeyboardInterrupt, Exception):
            if signals.received is None:
                raise
        rclpy.try_shutdown()
    return code
