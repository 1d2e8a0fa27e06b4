"""Node plumbing shared by the five nodes: `main()`, the executor thread, and the direct path.

The 1 kHz path (state -> command -> state) cannot afford to share the node's executor with
its services, parameters and timers: on a 2-core host a round trip through two
`SingleThreadedExecutor`s holding whole nodes costs about 0.75 ms. So the looping nodes
(plant, controller, evaluator, recorder) put their hot subscriptions in a `Bypass` callback
group, which the node's executor never waits on or takes from, and read them with
`DirectReader` in the node's own loop on the main thread; everything else (parameters,
services, trajectories, diagnostics) runs in an ordinary executor on a background thread,
which sleeps in rcl_wait (without the GIL) while nothing happens.

`DirectReader` is one of two readers, chosen per process by the environment variable
TOC_ROS_READER (read at import):

- `private` (the default): `rclpy_private.WaitSetReader`, rclpy's own rcl wait set object and
  `take_message`, which only that module uses (checked against the rclpy version it was
  written for).
- `events` or `single`: `ExecutorReader`, public rclpy API only. Each Bypass subscription is
  mirrored, the moment it is created, by a raw subscription with the same topic, type and QoS
  on a hidden node of the process (`_toc_ros_loop_<pid>`, no parameters, services or rosout),
  whose callback appends the bytes to a queue, and the original is destroyed; the reader
  spins that node alone in an `rclpy.experimental.EventsExecutor` (`events`) or a
  `SingleThreadedExecutor` (`single`) on the loop thread. Its known limit: the evaluator
  sometimes misses the plant's first plant_state message (the motion is then not scored),
  most likely because the plant, gated on its subscription count (`wait_for_subscribers`),
  counted the original before it was destroyed and published before the mirror was matched.
  Subscriptions created on the hidden node by the looping nodes themselves would not have it.

`toc-ros bench ros` measures them in the same run.
"""

from __future__ import annotations

import collections
import gc
import os
import queue
import re
import signal
import sys
import tempfile
import threading
import time

import rclpy
from rclpy.callback_groups import CallbackGroup
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from ..core.errors import TocError

READERS = ("events", "single", "private")
LOOKED_S = 0.0002  # s: a take this soon after a wait does not poll the executor again
READER = os.environ.get("TOC_ROS_READER", "private") or "private"
if READER not in READERS:
    raise ImportError(f"TOC_ROS_READER={READER!r}: expected one of {', '.join(READERS)}")


class _Loop:
    """The hidden node that holds the mirrors of this process's Bypass subscriptions, and the
    executor (events or single) that the loop thread spins it with."""

    def __init__(self, kind: str):
        self.node = Node(f"_toc_ros_loop_{os.getpid()}", use_global_arguments=False, enable_rosout=False,
                         start_parameter_services=False,
                         parameter_overrides=[Parameter("start_type_description_service", value=False)])
        if kind == "events":
            from rclpy.experimental import EventsExecutor

            self.executor = EventsExecutor(context=self.node.context)
        else:
            self.executor = SingleThreadedExecutor(context=self.node.context)
        self.executor.add_node(self.node)
        if kind == "events":  # (it takes no guard conditions: a zero-period timer, cancelled
            # until a wake-up resets it, and cancelled again when it fires)
            timer = self.node.create_timer(0.0, lambda: timer.cancel())
            timer.cancel()
            self.wake = timer.reset
        else:
            self.wake = self.node.create_guard_condition(lambda: None).trigger
        self.boxes = {}  # original subscription -> (mirror, queue of its messages)
        self.lock = threading.Lock()

    def mirror(self, sub) -> None:
        box = collections.deque()
        append = box.append
        mine = self.node.create_subscription(sub.msg_type, sub.topic_name, lambda m: append(m),
                                             sub.qos_profile, raw=sub.raw)
        with self.lock:
            self.boxes[sub] = (mine, box)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()


_loop: _Loop | None = None
_loop_lock = threading.Lock()


def _the_loop() -> _Loop:
    global _loop
    with _loop_lock:
        if _loop is None:
            _loop = _Loop(READER)
        return _loop


def close_loop() -> None:
    """Destroy the hidden node and its executor (before the context is shut down)."""
    global _loop
    with _loop_lock:
        if _loop is not None:
            _loop.close()
            _loop = None


class Bypass(CallbackGroup):
    """A callback group the executor never runs: its subscriptions are read with DirectReader.

    With a public reader, each subscription added to it is mirrored on the hidden loop node
    at once (on the thread that creates it), so that no message is missed between its creation
    and the first `DirectReader` over it."""

    def add_entity(self, entity) -> None:
        super().add_entity(entity)
        if READER != "private" and hasattr(entity, "msg_type"):
            _the_loop().mirror(entity)
            # its DDS reader goes at once, so that no publisher counts it (a gate on the
            # subscription count, e.g. wait_for_subscribers) in place of the mirror
            entity.destroy()

    def can_execute(self, entity) -> bool:
        return False

    def beginning_execution(self, entity) -> bool:
        return False

    def ending_execution(self, entity) -> None:
        pass


class ExecutorReader:
    """Block on a few Bypass subscriptions (and a wake-up) with the public rclpy API: the
    hidden loop node spun by its executor on this thread, one callback at a time.

    Examples
    --------
    >>> reader = ExecutorReader(node, [sub])         # doctest: +SKIP
    >>> if reader.wait(0.1)[0]:                       # doctest: +SKIP
    ...     msg = reader.take(sub)
    """

    def __init__(self, node: Node, subscriptions):
        self._loop = loop = _the_loop()
        with loop.lock:
            self._boxes = {s: loop.boxes[s][1] for s in subscriptions}
        self._queues = list(self._boxes.values())
        self._spin = loop.executor.spin_once
        self._looked = set()  # subscriptions the last wait found ready, not yet drained
        self._waited = 0.0  # time.monotonic() at the end of the last wait
        for s in subscriptions:
            node.destroy_subscription(s)  # (its handle is gone already: off the node's list)

    def wait(self, timeout_s: float) -> list[bool]:
        """Wait up to `timeout_s` for a message or a wake-up; readiness of each subscription."""
        queues = self._queues
        if not any(queues):
            self._poll(timeout_s)
        self._waited = time.monotonic()
        ready = [bool(q) for q in queues]
        self._looked = {s for s, r in zip(self._boxes, ready) if r}
        return ready

    def take(self, sub):
        """The next message of `sub`, or None.

        The messages come from the queue the waits fill; when it is empty, the executor is
        polled for newer ones, unless the last wait found `sub` ready and no take has found its
        queue empty since (a drain after a wait costs no extra poll), or the last wait ended less
        than LOOKED_S ago (a real-time loop's wait to its deadline has just looked)."""
        box = self._boxes[sub]
        if not box:
            if sub in self._looked:
                self._looked.discard(sub)
                return None
            if time.monotonic() - self._waited < LOOKED_S:
                return None
            self._poll(0.0)
            if not box:
                return None
        return box.popleft()

    def _poll(self, timeout_s: float) -> None:
        try:
            self._spin(timeout_sec=max(0.0, timeout_s))
        except Exception:  # the context shut down during the wait (SIGINT, SIGTERM): the
            if self._loop.node.context.ok():  # loop sees it in `ok()`
                raise

    def wake(self) -> None:
        """Make a `wait` in progress (on the loop thread) return now."""
        self._loop.wake()

    def destroy(self) -> None:
        pass


def use_reader(kind: str) -> None:
    """Read with `kind` (a READERS name) from now on in this process (the benchmark compares
    them in one run); subscriptions already mirrored keep their mirrors until `close_loop`."""
    global READER
    if kind not in READERS:
        raise ValueError(f"reader {kind!r}: expected one of {', '.join(READERS)}")
    close_loop()
    READER = kind


def DirectReader(node: Node, subscriptions):
    """The reader TOC_ROS_READER selects (see the module docstring), over `subscriptions` of
    `node` (created in a `Bypass` group): `wait(timeout_s)` -> readiness per subscription,
    `take(sub)` -> bytes or None, `wake()`, `destroy()`."""
    if READER == "private":
        from .rclpy_private import WaitSetReader

        return WaitSetReader(node, subscriptions)
    return ExecutorReader(node, subscriptions)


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


class LoopLog:
    """Log lines from a node's loop thread, written by its executor thread.

    An rclpy log call inspects its caller's frame and source file: about 0.6 ms here, and its
    first call in a process scans every loaded module (30-190 ms; measured with the UR5's
    controller, whose first line, the start of a motion, stalled its loop 71 ms and so started
    the reference 71 samples ahead of the arm). A loop at 1 kHz queues its lines instead; the
    executor writes them, and a line at construction pays the first call's scan up front.
    """

    def __init__(self, node: Node, ready: str):
        self._logger = node.get_logger()
        self._lines = queue.SimpleQueue()
        self._wake = node.create_guard_condition(self._write)
        self._logger.info(ready)

    def info(self, text: str) -> None:
        self._put("info", text)

    def warning(self, text: str) -> None:
        self._put("warning", text)

    def error(self, text: str) -> None:
        self._put("error", text)

    def _put(self, level: str, text: str) -> None:
        self._lines.put((level, text))
        self._wake.trigger()

    def _write(self) -> None:
        while True:
            try:
                level, text = self._lines.get_nowait()
            except queue.Empty:
                return
            if level == "error":  # (rclpy wants one severity per call site)
                self._logger.error(text)
            elif level == "warning":
                self._logger.warning(text)
            else:
                self._logger.info(text)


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
        close_loop()
        if self._executor is None:
            return
        # the executor's spin ends with the context (which wakes it); shutting the executor
        # down while its thread still waits would free the guard conditions that wait uses
        rclpy.try_shutdown(context=self.context)
        # the shutdown's wake-up of the executor is sometimes lost (rclpy 7.1: about 1 stop in 10
        # of a whole graph found its executor still in rcl_wait a second later): wake it again
        end = time.monotonic() + 1.0
        while self._thread.is_alive() and time.monotonic() < end:
            try:
                self._executor.wake()
            except Exception:  # (its guard condition went with the context)
                pass
            self._thread.join(timeout=0.05)
        if not self._thread.is_alive():  # (one still in a long callback ends with the process)
            self._executor.shutdown(timeout_sec=0)


def _ignore_unraisable(unraisable) -> None:
    """sys.unraisablehook once a signal ends the node: nothing to report."""


class NodeInterrupt(KeyboardInterrupt):
    """The interrupt `SignalExit` raises. A subclass, because CPython 3.11 marks the process
    for an exit by SIGINT (code -2, after a clean end) when a KeyboardInterrupt itself passes
    through `exec` of a string on its way up, even one caught later; libraries exec strings
    while they load (scipy's array API shim does, under numba's first kernel load)."""


class SignalExit:
    """SIGINT and SIGTERM as a KeyboardInterrupt (`NodeInterrupt`) on the main thread, from
    `rclpy.init` to the node's clean-up.

    The Python handlers are installed before `rclpy.init`, whose own handlers (which shut the
    context down and wake every wait set) call them in turn. Python runs a handler on the main
    thread between two bytecodes, so a node interrupted anywhere (its constructor, a callback
    shaping a long plan, the evaluator scoring a long motion) leaves that code at once, also on
    SIGTERM, for which Python has no handler of its own. Every signal raises until `disarm`
    (main's clean-up); one that comes during the clean-up (a second Ctrl-C, launch.sh's
    SIGTERM) is noted and ignored.

    Python code that C calls back (a ctypes callback: numba's object cache, as it loads a
    kernel) reports an exception raised in it as unraisable and carries on, so the interrupt
    can be lost there: after the first signal a thread sends it to the main thread again
    every `REPEAT_S` until `disarm`.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)
    REPEAT_S = 0.05

    def __init__(self):
        self.received = None  # the first signal's number
        self.armed = True
        for sig in self.SIGNALS:
            signal.signal(sig, self._handle)

    def _handle(self, signum, frame) -> None:
        if self.received is None:
            self.received = signum
            # the process ends: an object the interrupt left half-built (an executor stopped in
            # its constructor) complains from its __del__ ("Exception ignored ..."), not a fault
            sys.unraisablehook = _ignore_unraisable
            threading.Thread(target=self._repeat, name="toc_ros_interrupt", daemon=True).start()
        if self.armed:
            raise NodeInterrupt

    def _repeat(self) -> None:
        main = threading.main_thread().ident
        while True:
            time.sleep(self.REPEAT_S)
            if not self.armed:
                return
            signal.pthread_kill(main, self.received)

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
        except Exception as exc:
            if type(exc).__name__ != "RCLError":  # rcl's refusal: a type rclpy's public API does not name
                raise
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
    node, code = None, 0
    name = node_cls.__name__.removesuffix("Node").lower()
    signals = SignalExit()  # (the last statement before the try: a signal raises inside it)
    try:
        try:
            refused = init(sys.argv if args is None else args, name)
            if refused is not None:
                print(refused, file=sys.stderr, flush=True)
                return 2
            node = node_cls()
            gc.enable()  # (off while a node process loads and builds: toc_ros/nodes/__init__.py)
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
    except NodeInterrupt:  # a repeat of the signal that came while main was catching it
        pass
    return code
