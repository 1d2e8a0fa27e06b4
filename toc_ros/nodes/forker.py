"""Node processes forked from one process that has imported the nodes once.

A node process spends most of its start-up importing numpy, scipy, numba, rclpy and the core:
about 5.6 s of CPU for the six processes of one launch on the 2-core VM (`/usr/bin/time python
-c "import toc_ros.nodes.<node>_node"`), paid again by every launch of `toc-ros experiments
--ros`. `NodeForker` runs a fork server, `python -m toc_ros.nodes.forker`, that imports every
node module once and loads the five-bar's compiled kernels (`_load_kernels`); each node is
then forked from it (the imported memory shared copy-on-write) and runs its `main()` as
`python -m toc_ros.nodes.<node>_node ARGS` would: in a session of its own, its output in a
log file, with the run's environment. The server holds no thread, no
rclpy context and no DDS participant: those exist only in the forked nodes, after `rclpy.init`.

The protocol is one JSON object per line: the client writes `{"node", "argv", "env", "log"}`
on the server's stdin, the server answers `{"started": pid}` and, when a node ends,
`{"ended": pid, "code": exit code}` (negative: the signal that killed it). A shell script
(scripts/launch.sh) writes a request as tab-separated fields instead, `node<TAB>log<TAB>arg...`,
and its node gets the server's own environment. The server's first line is `{"ready": pid,
"package": the toc_ros directory it imported}`. It ends at the end of its stdin (the client
closed it or died); each node it forked gets SIGTERM then.

The variables read while the modules are imported (`IMPORT_VARS`, numba's NUMBA_*) are fixed
in a server: a node whose environment has other values of them is forked from a server of its
own, started with that environment. The variables read later (ROS_DOMAIN_ID, the DDS profile,
AMENT_PREFIX_PATH) are each node's own.
"""

from __future__ import annotations

import gc
import importlib
import json
import os
import select
import signal
import subprocess
import sys
import threading
import time
import traceback

from .graph import NODES

NODE_NAMES = ("recorder", *NODES)  # every node of a launch
# read when the modules are imported (and so fixed in a server): the reader of runtime, the
# message classes' field checks, where Python finds toc_ros; and numba's NUMBA_* settings
IMPORT_VARS = ("TOC_ROS_READER", "ROS_PYTHON_CHECK_FIELDS", "PYTHONPATH", "PYTHONHASHSEED")
SERVER_TIMEOUT = 120.0  # s for the server to import the nodes (cold caches on a loaded host) and fork
SESSION_TIMEOUT = 5.0  # s for a forked node to enter its own session


# --- the server ---------------------------------------------------------------------------

def _request(line: bytes, env: dict) -> dict:
    """A request line: a JSON object, or tab-separated `node, log, args...` (environment `env`)."""
    if line.lstrip().startswith(b"{"):
        return json.loads(line)
    node, log, *argv = line.decode().rstrip("\r").split("\t")
    return {"node": node, "argv": argv, "env": env, "log": log}


def _run_node(request: dict, server: int) -> int:
    """The forked child of `server`: become `python -m toc_ros.nodes.<node>_node ARGV`; its
    exit code."""
    from . import end_quietly_on_signals, set_parent_death_signal, set_process_name

    end_quietly_on_signals()  # as a node process started by hand (nodes/__init__)
    set_process_name(request["node"])  # (`ps -e`, `pgrep plant`: its command line is the server's)
    os.setsid()
    set_parent_death_signal(signal.SIGTERM)  # the server's end (its client's) ends the node
    if os.getppid() != server:
        return 0  # the server ended before the signal was armed: so does the node
    for std, path, flags in ((0, os.devnull, os.O_RDONLY),
                             (1, request["log"], os.O_WRONLY | os.O_APPEND | os.O_CREAT)):
        fd = os.open(path, flags, 0o644)
        os.dup2(fd, std)
        os.close(fd)
    os.dup2(1, 2)
    os.environ.clear()
    os.environ.update(request["env"])
    try:
        module = importlib.import_module(f"{__package__}.{request['node']}_node")
        sys.argv = [module.__file__, *request["argv"]]
        code = module.main()
    except SystemExit as exc:
        code = exc.code
    except BaseException:
        traceback.print_exc()
        code = 1
    return code if isinstance(code, int) else (0 if code is None else 1)


def _load_kernels() -> None:
    """Load the compiled kernels the five-bar's nodes call (numba loads a kernel from its disk
    cache at its first call, some 0.3 s of a launch's start-up on the 2-core VM): one offline
    closed loop per plant level on the default model, planned as the planner plans it."""
    try:
        from ..core.config import PLANT_LEVELS
        from ..core.model.model import load_model
        from ..core.sim.runner import simulate

        model = load_model(None)
        for level in PLANT_LEVELS:
            simulate(model, "preshape-friction", level)
    except Exception:  # a node then loads its kernels itself, as started by hand
        pass


def serve() -> None:
    """The server's loop (stdin: requests; stdout: answers)."""
    env = dict(os.environ)  # (a tab-separated request's node gets it)
    gc.disable()  # (its passes over the growing heap of the imports cost some 10 % of their time)
    for name in NODE_NAMES:
        try:
            importlib.import_module(f"{__package__}.{name}_node")
        except Exception:  # the node forked later imports it again: its log has why
            pass
    _load_kernels()
    # what the nodes inherit is never garbage: out of the collector's passes (and its pages stay
    # shared); the collector stays off in a node until runtime.main has built it, as by hand
    gc.collect()
    gc.freeze()
    out = os.fdopen(os.dup(1), "w", buffering=1)
    wake_r, wake_w = os.pipe()
    os.set_blocking(wake_w, False)
    signal.set_wakeup_fd(wake_w)
    signal.signal(signal.SIGCHLD, lambda *_: None)  # (its byte on the wakeup pipe is the news)
    package = os.path.dirname(os.path.dirname(__file__))
    out.write(json.dumps({"ready": os.getpid(), "package": package}) + "\n")
    server, pending = os.getpid(), b""
    while True:
        ready, _, _ = select.select([0, wake_r], [], [])
        if wake_r in ready:
            os.read(wake_r, 4096)
        while True:  # reap every node that ended
            try:
                pid, status = os.waitpid(-1, os.WNOHANG)
            except ChildProcessError:
                break
            if pid == 0:
                break
            out.write(json.dumps({"ended": pid, "code": os.waitstatus_to_exitcode(status)}) + "\n")
        if 0 not in ready:
            continue
        chunk = os.read(0, 65536)
        if not chunk:
            return  # the client is gone: the nodes get SIGTERM as the server ends
        pending += chunk
        while b"\n" in pending:
            line, pending = pending.split(b"\n", 1)
            pid = os.fork()
            if pid == 0:
                out.close()
                os.close(wake_r)
                os.close(wake_w)
                signal.set_wakeup_fd(-1)
                signal.signal(signal.SIGCHLD, signal.SIG_DFL)
                code = 1
                try:
                    code = _run_node(_request(line, env), server)
                except BaseException:  # a request it cannot read: why, on the server's stderr
                    traceback.print_exc()
                finally:
                    sys.stdout.flush()
                    sys.stderr.flush()
                    os._exit(code)
            out.write(json.dumps({"started": pid}) + "\n")


# --- the client ---------------------------------------------------------------------------

class ForkedNode:
    """A forked node process with the part of `subprocess.Popen`'s interface `NodeGraph` uses."""

    def __init__(self, server: _Server, pid: int):
        self._server, self.pid = server, pid
        end = time.monotonic() + SESSION_TIMEOUT
        # signals go to the node's process group: wait until it exists (the child's setsid)
        while self.poll() is None and _group(pid) != pid:
            if time.monotonic() > end:
                raise RuntimeError(f"forked node {pid}: no session of its own after {SESSION_TIMEOUT} s")
            time.sleep(0.001)

    @property
    def returncode(self) -> int | None:
        return self.poll()

    def poll(self) -> int | None:
        return self._server.exit_code(self.pid, 0.0)

    def wait(self, timeout: float | None = None) -> int:
        code = self._server.exit_code(self.pid, timeout)
        if code is None:
            raise subprocess.TimeoutExpired(f"forked node {self.pid}", timeout)
        return code


def _group(pid: int) -> int | None:
    try:
        return os.getpgid(pid)
    except ProcessLookupError:
        return None


def import_env(env: dict) -> tuple:
    """The variables of `env` that take effect when the nodes' modules are imported."""
    return tuple(sorted((k, v) for k, v in env.items() if k in IMPORT_VARS or k.startswith("NUMBA_")))


class _Server:
    """One fork server process (environment `env`) and what it has told."""

    def __init__(self, env: dict):
        self.process = subprocess.Popen([sys.executable, "-m", __name__], stdin=subprocess.PIPE,
                                        stdout=subprocess.PIPE, env=env, start_new_session=True)
        self._started: list[int] = []
        self._codes: dict[int, int] = {}
        self._news = threading.Condition()
        self._forking = threading.Lock()
        threading.Thread(target=self._read, daemon=True).start()
        self._next("ready")

    def alive(self) -> bool:
        return self.process.poll() is None

    def fork(self, request: dict) -> int:
        with self._forking:  # one request and its answer at a time
            self.process.stdin.write((json.dumps(request) + "\n").encode())
            self.process.stdin.flush()
            return self._next("started")

    def exit_code(self, pid: int, timeout: float | None) -> int | None:
        with self._news:
            self._news.wait_for(lambda: pid in self._codes or not self.alive(), timeout)
            if pid not in self._codes and not self.alive():
                return -signal.SIGTERM  # the server ended (its nodes got SIGTERM): no code to tell
            return self._codes.get(pid)

    def close(self) -> None:
        if self.alive():
            self.process.stdin.close()
            self.process.wait()

    def _read(self) -> None:
        for line in self.process.stdout:
            news = json.loads(line)
            with self._news:
                if "ended" in news:
                    self._codes[news["ended"]] = news["code"]
                else:
                    self._started.append(news.get("started", news.get("ready")))
                self._news.notify_all()
        with self._news:
            self._news.notify_all()

    def _next(self, what: str) -> int:
        with self._news:
            if not self._news.wait_for(lambda: self._started or not self.alive(), SERVER_TIMEOUT):
                raise RuntimeError(f"the node fork server sent no '{what}' in {SERVER_TIMEOUT:g} s")
            if not self._started:
                raise RuntimeError(f"the node fork server ended with code {self.process.returncode}")
            return self._started.pop(0)


class NodeForker:
    """Starts nodes by forking them from a fork server that imported them (see the module doc).

    A server starts with the first node of its import-time environment (`import_env`: the
    imports, a few seconds of CPU, once per such environment) and lives until `close()` or
    the end of this process.
    """

    def __init__(self):
        self._servers: dict[tuple, _Server] = {}

    def start(self, node: str, argv: list, env: dict, log_path) -> ForkedNode:
        """Start `node` ("plant", ...) with the arguments `argv` (after the module's name) and
        the environment `env`."""
        if node not in NODE_NAMES:
            raise ValueError(f"node: {node!r} is not one of {', '.join(NODE_NAMES)}")
        key = import_env(env)
        server = self._servers.get(key)
        if server is None or not server.alive():
            server = self._servers[key] = _Server(dict(env))
        request = {"node": node, "argv": [str(a) for a in argv], "env": dict(env), "log": str(log_path)}
        return ForkedNode(server, server.fork(request))

    def close(self) -> None:
        """End the servers (a node one forked that still runs gets SIGTERM)."""
        for server in self._servers.values():
            server.close()


if __name__ == "__main__":
    serve()
