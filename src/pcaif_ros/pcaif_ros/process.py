"""One rclpy lifecycle for every process of the project (the four nodes, the recorder, the live
view's bridge, the bag player, the runner's client, the ``ros2`` stand-in's tools): init, spin,
flush, shutdown, signals, parent watch.

    with RosProcess(args) as proc:            # rclpy.init in a context of its own
        node = proc.add(MyNode(context=proc.context))
        why = proc.spin()                     # until SIGINT / SIGTERM, the parent is gone, or shutdown
    # closed: executor shut down, publishers flushed (flush=...), nodes destroyed, rclpy shut down

- **Context**: each :class:`RosProcess` inits its own ``rclpy.Context`` (``domain_id`` when
  given), so a leftover default context never puts a process in another ROS domain; a node
  process (:func:`pcaif_ros.node_base.run_node`) inits rclpy's default one, which its node class,
  built with no context argument as in ros2/demos, uses.
- **Signals** (``signals=True``, main thread only): SIGINT and SIGTERM only set :attr:`stopping`,
  which the spin loops check at least every ``period``; rclpy's own handler would raise
  KeyboardInterrupt wherever the main thread is (inside rclpy's C++ message conversion it surfaces
  as a RuntimeError and a non-zero exit). The handlers before are restored on close.
  ``signals="rclpy"``: rclpy's handlers (a process whose Ctrl-C is a KeyboardInterrupt of its own
  command: the runner's client, the bag player); ``False``: none installed.
- **Parent watch** (``watch_parent=True``): a process started by the graph runner stops when the
  runner is gone (:mod:`pcaif_ros.lifetime`).
- **Executor**: :func:`pcaif_ros.executor.make_executor` (``PCAIF_EXECUTOR`` chooses it), or
  ``executor=factory``: ``factory(context)`` makes another (the episode server's multi-threaded one).
- **Close**: the executor lets go of the nodes' handles first, then each node's reliable
  publishers are flushed (at most ``flush`` s in all: the recorder gets what was in flight), its
  ``on_close`` callbacks run, it is destroyed, and the context is shut down. Idempotent.
"""

from __future__ import annotations

import signal
import threading
import time
from collections.abc import Callable, Sequence
from types import FrameType, TracebackType
from typing import Any, TypeVar

import rclpy
from rclpy.context import Context
from rclpy.duration import Duration
from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from pcaif_ros.executor import make_executor
from pcaif_ros.lifetime import enable_faulthandler, parent_gone

__all__ = ["RosProcess", "RosArgumentsError", "flush_publishers", "FLUSH_TIMEOUT", "STOP_SIGNAL", "STOP_PARENT", "STOP_SHUTDOWN",
           "STOP_DONE", "STOP_TIMEOUT"]

FLUSH_TIMEOUT = 5.0  # seconds a stopping node waits, in all, for its reliable readers to acknowledge
STOP_SIGNAL, STOP_PARENT, STOP_SHUTDOWN, STOP_DONE, STOP_TIMEOUT = "signal", "parent gone", "shutdown", "done", "timeout"
STOP_CHECK_S = 0.01  # spinning looks at the parent process and rclpy's context this often, not on every wake-up

N = TypeVar("N", bound=Node)


def flush_publishers(node: Node, timeout: float) -> bool:
    """Wait, at most ``timeout`` s in all, until every reliable subscriber (the recorder above all)
    has acknowledged what ``node`` published. A sample dropped on a loaded machine is resent only
    after the writer's next heartbeat (every 0.1 s with the graph's ``dds_profile``, 3 s by Fast
    DDS's default); a process that exits at once takes it with it. False when something stayed
    unacknowledged (logged)."""
    deadline = time.monotonic() + timeout
    for pub in list(node.publishers):
        left = max(0.0, deadline - time.monotonic())
        if not pub.wait_for_all_acked(Duration(seconds=left)):
            node.get_logger().warning(f"{pub.topic_name}: not every subscriber acknowledged the last messages "
                                      f"within {timeout:g} s of shutting down")
            return False
    return True


class RosArgumentsError(ValueError):
    """rcl refused the process's ROS arguments (``--ros-args ...``); the message says which."""


def _rcl_reason(exc: RuntimeError) -> str:
    """rcl's message without its source locations: "Couldn't parse parameter override rule:
    '-p sigma2'" (and what ROS arguments look like)."""
    text = str(exc).removeprefix("failed to initialize rcl: ")
    text = text.split(". Error:", 1)[0].split(", at /", 1)[0]
    return f"bad ROS arguments: {text} (a parameter is -p NAME:=VALUE, a remapping -r FROM:=TO)"


class RosProcess:
    def __init__(self, args: Sequence[str] | None = None, *, domain_id: int | None = None,
                 signals: bool | str = True, watch_parent: bool = True,
                 executor: bool | Callable[[Context], Executor] = True,
                 context: Context | None = None) -> None:
        self.context = Context() if context is None else context
        enable_faulthandler()
        try:
            rclpy.init(args=None if args is None else list(args), context=self.context, domain_id=domain_id,
                       signal_handler_options=SignalHandlerOptions.ALL if signals == "rclpy" else SignalHandlerOptions.NO)
        except RuntimeError as exc:  # rcl's RCLError: e.g. `-p sigma2` without :=VALUE
            raise RosArgumentsError(_rcl_reason(exc)) from None
        self._stop: list[str] = []
        self._previous: dict[int, Any] = {}
        if signals is True and threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._previous[sig] = signal.signal(sig, self._on_signal)
        self._orphaned: Callable[[], bool] = parent_gone() if watch_parent else (lambda: False)
        made = executor if callable(executor) else (make_executor if executor else None)
        self.executor: Executor | None = made(self.context) if made is not None else None
        self.nodes: list[Node] = []
        self._on_close: list[Callable[[], None]] = []
        self._closed = False

    def _on_signal(self, signum: int, frame: FrameType | None) -> None:
        self._stop.append(STOP_SIGNAL)

    # -- nodes -------------------------------------------------------------------------------
    def add(self, node: N) -> N:
        """Spin ``node`` (made with ``context=self.context``) in this process; closed with it."""
        if self.executor is not None:
            self.executor.add_node(node)
        self.nodes.append(node)
        return node

    def node(self, name: str, **kwargs: Any) -> Node:
        """A plain rclpy node of this process."""
        return self.add(Node(name, context=self.context, **kwargs))

    def on_close(self, callback: Callable[[], None]) -> None:
        """Run ``callback`` on close, after the flush and before the nodes are destroyed."""
        self._on_close.append(callback)

    # -- spinning ----------------------------------------------------------------------------
    def request_stop(self, why: str = STOP_DONE) -> None:
        self._stop.append(why)

    def clear_stop(self, why: str) -> None:
        """Forget the requests ``why`` (a signal that was handled), so that spinning goes on."""
        self._stop = [w for w in self._stop if w != why]

    @property
    def stopping(self) -> str | None:
        """Why this process should stop now (a signal, its parent gone, rclpy shut down), or None."""
        if self._stop:
            return self._stop[0]
        if self._orphaned():
            self._stop.append(STOP_PARENT)
            return STOP_PARENT
        if not self.context.ok():
            return STOP_SHUTDOWN
        return None

    def spin_once(self, timeout: float = 0.1) -> None:
        if self.executor is None:
            raise RuntimeError("this RosProcess has no executor")
        self.executor.spin_once(timeout_sec=timeout)

    def spin(self, until: Callable[[], bool] | None = None, timeout: float | None = None,
             period: float = 0.1) -> str:
        """Spin until :attr:`stopping`, ``until()`` is true, or ``timeout`` s; why it returned
        (one of the ``STOP_*`` strings)."""
        deadline = None if timeout is None else time.monotonic() + timeout
        checked = 0.0  # the parent and rclpy's context are looked at every STOP_CHECK_S (a stop request at once)
        while True:
            if self._stop:
                return self._stop[0]
            if time.monotonic() - checked >= STOP_CHECK_S:
                why = self.stopping
                if why:
                    return why
                checked = time.monotonic()
            if until is not None and until():
                return STOP_DONE
            if deadline is not None and time.monotonic() >= deadline:
                return STOP_TIMEOUT
            left = period if deadline is None else max(0.0, min(period, deadline - time.monotonic()))
            self.spin_once(left)

    def spin_for(self, seconds: float) -> None:
        """Spin for ``seconds`` (a signal still ends it early)."""
        self.spin(timeout=seconds, period=min(0.05, seconds) if seconds > 0 else 0.0)

    # -- closing -----------------------------------------------------------------------------
    def close(self, flush: float = 0.0) -> None:
        """Executor shut down, publishers flushed (at most ``flush`` s), the ``on_close``
        callbacks run, nodes destroyed, rclpy shut down, the signal handlers restored."""
        if self._closed:
            return
        self._closed = True
        try:
            if self.executor is not None:
                self.executor.shutdown()  # lets go of the nodes' handles before they are destroyed
            try:
                if flush > 0:
                    deadline = time.monotonic() + flush
                    for node in self.nodes:
                        flush_publishers(node, max(0.0, deadline - time.monotonic()))
                for callback in self._on_close:
                    callback()
            finally:
                for node in self.nodes:
                    node.destroy_node()
                rclpy.try_shutdown(context=self.context)
        finally:
            for sig, handler in self._previous.items():
                if signal.getsignal(sig) == self._on_signal:  # a handler set since is its setter's to undo
                    signal.signal(sig, handler)

    def __enter__(self) -> RosProcess:
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()
