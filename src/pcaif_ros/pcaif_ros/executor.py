"""The executor the graph's nodes spin with: rclpy's single-threaded executor with a fast path
for subscriptions.

A lockstep step is a handful of small messages per node, so the executor's own cost matters:
rclpy's :class:`~rclpy.executors.SingleThreadedExecutor` rebuilds its wait set on every wake-up
(entering every handle through an ``ExitStack``), creates an rcl timer for every timed
``spin_once``, runs each callback as a :class:`~rclpy.task.Task` and then triggers its own guard
condition, which wakes the next wait at once: two wake-ups per message. Measured with
``scripts/bench_graph.py`` that was about a third of a node's CPU per step.

:class:`LockstepExecutor` keeps one wait set for as long as the nodes' entities stay the same
(holding their handles, as rclpy does for the length of one wait), passes the timeout to the
wait itself, and calls ready timers (first, as rclpy does) and takes and calls ready
subscriptions directly, in the order the nodes created them. Everything else that becomes ready
(services such as the parameter services, clients, guard conditions, QoS events, and tasks) is
left to the base class's
:meth:`~rclpy.executors.SingleThreadedExecutor.spin_once`, unchanged. It is single-threaded and
ignores callback groups for subscriptions (every callback runs in the spinning thread, one at a
time, which is what a mutually exclusive group would give).

The services (a node's seven parameter and type-description services) and the waitables (QoS
event handlers) are waited on at most every :data:`SERVICE_POLL_S`, not on every wake-up: each
entity in a wait set costs Fast DDS's ``rmw_wait`` an attach and a detach, and with them a step's
waits cost a node about a fifth more (``scripts/bench_floor.py``: 845 → 962 steps/s for four
processes that only pass the graph's messages on, on the loaded machine of 2026-12-24). A request stays ready until it is taken, so it
is served within that period; a wait that leaves them out never lasts longer than the period.

rclpy has no public wait-set API (its ``rclpy.executors`` builds one per wait through the C
extension), so this executor reaches the extension's ``WaitSet`` through
``rclpy.impl.implementation_singleton``, the one private name it uses. When that name is gone or
its ``WaitSet`` is not the one this code knows (another rclpy), :func:`make_executor` falls back to
rclpy's own executor and says so once; ``scripts/bench_graph.py --executor rclpy`` measures what
the fallback costs. Set ``PCAIF_EXECUTOR=rclpy`` to run the nodes with rclpy's own executor
on purpose.
"""

from __future__ import annotations

import inspect
import os
import threading
import time
from contextlib import ExitStack
from typing import Any

from rclpy import logging
from rclpy.context import Context
from rclpy.exceptions import InvalidHandle
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.subscription import Subscription

__all__ = ["LockstepExecutor", "SERVICE_POLL_S", "make_executor", "private_wait_set"]

SERVICE_POLL_S = 0.01  # services and QoS events are waited on at least this often (≤ 10 ms to serve a request)

_WAIT_SET_METHODS = ("clear_entities", "add_subscription", "add_timer", "add_client", "add_service",
                     "add_guard_condition", "wait", "get_ready_entities")


def private_wait_set() -> Any:
    """The C extension's ``WaitSet`` class (rclpy's private API), or None when this rclpy does not
    have the one this executor is written against."""
    try:
        from rclpy.impl.implementation_singleton import rclpy_implementation
    except ImportError:
        return None
    ws = getattr(rclpy_implementation, "WaitSet", None)
    return ws if ws is not None and all(hasattr(ws, m) for m in _WAIT_SET_METHODS) else None


_WaitSet = private_wait_set()


class LockstepExecutor(SingleThreadedExecutor):
    """Single-threaded executor: subscriptions on a cached wait set, the rest through rclpy."""

    def __init__(self, *, context: Context | None = None) -> None:
        super().__init__(context=context)
        self._key: tuple[Any, ...] | None = None
        self._held: ExitStack | None = None
        self._ws: Any = None  # an rclpy WaitSet (the C extension's, untyped)
        self._subs: list[Subscription] = []
        self._sub_handles: list[Any] = []
        self._sub_table: list[tuple[Subscription, Any, int, bool, bool]] = []
        self._timers: list[Any] = []  # (timer, handle) of the nodes' timers, run by the fast path too
        self._others: list[Any] = []  # (kind, handle) of everything the fast path does not run
        self._adders: list[tuple[Any, Any]] = []  # (the wait set's add_<kind>, handle) of the same
        self._lean_adders: list[tuple[Any, Any]] = []  # the same without the services
        self._next_full = 0.0  # time.monotonic() from which the next wait includes services and waitables
        self._waitables: list[Any] = []
        self._node_guards: list[Any] = []  # the nodes' guard conditions in the wait set
        self._calls: list[str] = []  # "client", "service": the kinds of entity the wait set has
        self._lock = threading.Lock()  # shutdown() / remove_node() may come from another thread
        self._waiting = False
        self._release_pending = False
        # rclpy wakes the executor (Executor.wake) whenever a node creates or destroys an entity:
        # the entities are looked at again only then, not on every wake-up
        self._changed = True

    # -- wait set ------------------------------------------------------------------------------
    @staticmethod
    def _entities_key(nodes: list[Node]) -> tuple[Any, ...]:
        # the entities themselves, not their ids: holding them keeps an id from being reused by a
        # new entity made after one was destroyed (a one-shot timer re-armed, say)
        return tuple((n, tuple(n.subscriptions), tuple(n.timers), tuple(n.clients), tuple(n.services),
                      tuple(n.guards), tuple(n.waitables)) for n in nodes)

    def _release(self) -> None:
        """Let go of the held handles; while another thread waits on them, only once it returns."""
        with self._lock:
            if self._waiting:
                self._release_pending = True
                return
            self._release_now()

    def _release_now(self) -> None:
        if self._held is not None:
            self._held.close()
        self._held, self._ws, self._key = None, None, None
        self._subs, self._sub_handles, self._others, self._waitables = [], [], [], []
        self._sub_table = []
        self._timers, self._adders, self._lean_adders = [], [], []
        self._node_guards, self._calls = [], []
        self._release_pending = False

    def _rebuild(self, nodes: list[Node], key: tuple[Any, ...]) -> bool:
        """A wait set for the nodes' current entities; False when one was destroyed meanwhile.
        Called with the lock held."""
        self._release_now()
        stack = ExitStack()

        def hold(handle: Any) -> Any:
            stack.enter_context(handle)  # in use while held: not destroyed under the wait set
            return handle

        try:
            subs = [s for n in nodes for s in n.subscriptions]
            sub_handles = [hold(s.handle) for s in subs]
            others = []
            for kind, entities in (("timer", [t for n in nodes for t in n.timers]),
                                   ("client", [c for n in nodes for c in n.clients]),
                                   ("service", [s for n in nodes for s in n.services]),
                                   ("guard_condition", [g for n in nodes for g in n.guards]
                                    + [self._guard, self._sigint_gc])):
                others += [(kind, hold(e.handle)) for e in entities]
            waitables = [w for n in nodes for w in n.waitables]
            for w in waitables:
                stack.enter_context(w)
            hold(self._context.handle)
        except InvalidHandle:
            stack.close()
            return False
        counts = {k: sum(1 for kind, _ in others if kind == k) for k in ("timer", "client", "service", "guard_condition")}
        counts.update(subscription=len(subs), event=0)
        for w in waitables:  # a waitable (e.g. a QoS event handler) adds its own entities
            e = w.get_num_entities()
            for k in counts:
                counts[k] += getattr(e, "num_" + ("guard_conditions" if k == "guard_condition" else k + "s"))
        self._ws = _WaitSet(counts["subscription"], counts["guard_condition"], counts["timer"], counts["client"],
                                  counts["service"], counts["event"], self._context.handle)
        self._held, self._key = stack, key
        self._subs, self._sub_handles, self._others, self._waitables = subs, sub_handles, others, waitables
        # what each message needs looked up, once: (subscription, handle, its pointer, async, message only)
        self._sub_table = [(sub, h, h.pointer, inspect.iscoroutinefunction(sub.callback),
                            sub._callback_type is Subscription.CallbackType.MessageOnly)
                           for sub, h in zip(subs, sub_handles)]
        timers = [t for n in nodes for t in n.timers]
        self._timers = [(t, h) for t, (_, h) in zip(timers, [o for o in others if o[0] == "timer"])]
        self._adders = [(getattr(self._ws, "add_" + kind), h) for kind, h in others]
        self._lean_adders = [(getattr(self._ws, "add_" + kind), h) for kind, h in others if kind != "service"]
        self._node_guards = [g for n in nodes for g in n.guards]
        self._calls = [kind for kind in ("client", "service") if any(k == kind for k, _ in others)]
        return True

    def wake(self) -> None:
        self._changed = True
        super().wake()

    def add_node(self, node: Node) -> bool:
        self._changed = True
        return bool(super().add_node(node))

    def _current_key(self, nodes: list[Node]) -> tuple[Any, ...]:
        """The entities' key, computed again only after a change was announced."""
        if self._changed or self._key is None:
            self._changed = False
            return self._entities_key(nodes)
        return self._key

    # -- spinning ------------------------------------------------------------------------------
    def spin_once(self, timeout_sec: float | None = None) -> None:
        if self._tasks:  # rclpy keeps its handlers' finished tasks until its next wait: drop them here
            with self._tasks_lock:
                self._tasks = [t for t in self._tasks if not t[0].done()]
        if self._tasks or self._is_shutdown:
            return super().spin_once(timeout_sec)
        nodes = self.get_nodes()
        key = self._current_key(nodes)
        now = time.monotonic()
        full = now >= self._next_full  # services and waitables in this wait
        with self._lock:
            if key != self._key and not self._rebuild(nodes, key):
                ws = None
            else:
                ws = self._ws
                ws.clear_entities()
                for h in self._sub_handles:
                    ws.add_subscription(h)
                for add, h in self._adders if full else self._lean_adders:
                    add(h)
                if full:
                    for w in self._waitables:
                        w.add_to_wait_set(ws)
                self._waiting = True
        if ws is None:
            return super().spin_once(timeout_sec)
        if full:
            self._next_full = now + SERVICE_POLL_S
        timeout_ns = -1 if timeout_sec is None or timeout_sec < 0 else int(timeout_sec * 1e9)
        if not full:  # what this wait leaves out is waited on again after the period at the latest
            poll_ns = max(0, int((self._next_full - now) * 1e9))
            timeout_ns = poll_ns if timeout_ns < 0 else min(timeout_ns, poll_ns)
        try:
            ws.wait(timeout_ns)
        finally:
            with self._lock:
                self._waiting = False
                if self._release_pending:
                    self._release_now()
        if self._is_shutdown or self._key != key:  # shut down or a node removed meanwhile
            self._release()
            return
        if not self._context.ok():
            raise ExternalShutdownException()
        # guard conditions are taken by the wait: mark them for rclpy to re-trigger, as its own wait
        # does (before any callback runs, so that one raising does not lose them); the executor's
        # own guard (nodes added, a handler done) needs no callback
        node_guards = self._node_guards
        if node_guards:
            guards = set(ws.get_ready_entities("guard_condition"))
            for g in node_guards:
                if g.handle.pointer in guards:
                    g._executor_triggered = True
        ready = set(ws.get_ready_entities("subscription"))
        timers_ready = set(ws.get_ready_entities("timer")) if self._timers else set()
        others = (any(ws.get_ready_entities(kind) for kind in self._calls if full or kind == "client")
                  or (full and any(w.is_ready(ws) for w in self._waitables)))
        # timers first, as rclpy's executor runs them: called here, they cost a wake-up like a message
        # (through rclpy's spin_once a timer waited for a wait set of every entity built again: about
        # 1 ms, by which the real-time arm's boundary came late)
        for k, (tmr, h) in enumerate([(t, h) for t, h in self._timers if h.pointer in timers_ready]):
            if k and self._changed and self._entities_key(nodes) != key:
                others = True  # a callback changed the entities: rclpy's wait finds the rest still ready
                break
            if inspect.iscoroutinefunction(tmr.callback):
                others = True  # an async callback: rclpy's executor runs it as a task
                continue
            h.call_timer()
            tmr.callback()
        first = True
        for sub, h, pointer, is_async, message_only in self._sub_table:
            if pointer not in ready:
                continue
            if not first and self._changed and self._entities_key(nodes) != key:
                break  # a callback changed the entities: the rest are still ready for the next wait
            first = False
            if is_async:
                others = True  # an async callback: rclpy's executor runs it as a task
                continue
            info = h.take_message(sub.msg_type, sub.raw)
            if info is not None:
                if message_only:
                    sub.callback(info[0])
                else:
                    sub.callback(*info)
        if others or any(g._executor_triggered for g in node_guards):
            super().spin_once(0)  # level-triggered entities are still ready for rclpy's own wait

    def remove_node(self, node: Node) -> None:
        super().remove_node(node)  # wakes a wait in another thread
        self._release()

    def shutdown(self, timeout_sec: float | None = None) -> bool:
        done = super().shutdown(timeout_sec)  # wakes a wait in another thread, which then lets go
        self._release()
        return done


def make_executor(context: Context | None = None) -> SingleThreadedExecutor:
    """The executor the graph's processes spin with (``PCAIF_EXECUTOR=rclpy``, or an rclpy without
    the private wait set: rclpy's own)."""
    if os.environ.get("PCAIF_EXECUTOR", "lockstep") == "rclpy":
        return SingleThreadedExecutor(context=context)
    if _WaitSet is None:
        logging.get_logger("pcaif_executor").warning(
            "this rclpy has no WaitSet in rclpy.impl.implementation_singleton: the node spins with rclpy's "
            "SingleThreadedExecutor (slower per message; see pcaif_ros/executor.py)", once=True)
        return SingleThreadedExecutor(context=context)
    return LockstepExecutor(context=context)
