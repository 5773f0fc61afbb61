"""The runner's own node: it sends ``episode/start`` (or, given a :attr:`GraphClient.writer`, a
goal of the ``write`` action, whose server sends it), follows ``episode/begin`` / ``episode/status``,
collects the signals the metrics need, and sets the nodes' run-time parameters. Its starts carry
its run id; status events and begins of other runs (another graph in the same ROS domain and
namespace) are set aside, not used.
"""

from __future__ import annotations

import json
import time
from collections.abc import Mapping, Sequence
from typing import Any

from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from std_msgs.msg import String

from pcaif_graph.episode_result import EpisodeResult, EpisodeWriter
from pcaif_graph.processes import NODES, GraphError, GraphProcesses, NodeDied
from pcaif_graph.step_signals import StepSignals
from pcaif_ros import topics
from pcaif_ros.episodes import StartRequest
from pcaif_ros.process import STOP_SIGNAL, RosProcess
from pcaif_ros.qos import EVENT_QOS
from pcaif_ros.status import StatusError, StatusEvent, StatusMessage

__all__ = ["EpisodeResult", "EpisodeWriter", "GraphClient"]


class GraphClient:
    """The runner's node: starts episodes and listens to the graph.

    ``listen``: topic keys whose messages are collected per step (by exact stamp) into
    :attr:`EpisodeResult.signals` (default: what the metrics need). ``run_id``: the nodes' run id
    (:attr:`GraphProcesses.run_id`), carried by every start; events and begins of another run
    are counted in :attr:`foreign` and otherwise ignored."""

    def __init__(self, namespace: str = topics.DEFAULT_NAMESPACE, listen: Sequence[str] = (),
                 name: str = "pcaif_graph_runner", domain_id: int | None = None, run_id: str = "") -> None:
        # a context of its own: its ROS domain is the one asked for, whatever else this process
        # has initialised (a leftover default context would silently put the runner elsewhere)
        # (pcaif_ros.process). SIGINT and SIGTERM are only noted by the process's handler and raised as
        # KeyboardInterrupt by spin_once, between rclpy calls: raised inside one (rclpy's handler chains
        # to Python's), it broke a message's conversion or crashed the runner while it stopped
        self.process = RosProcess(domain_id=domain_id, signals=True, watch_parent=False)
        self.context = self.process.context
        self.node = self.process.add(Node(name, namespace="/" + namespace.strip("/"), context=self.context))
        assert self.process.executor is not None
        self.executor = self.process.executor
        self.namespace = "/" + namespace.strip("/")
        self.run_id = run_id
        self.foreign = 0  # status events and begins of other runs, ignored
        self.pub_start = self.node.create_publisher(String, topics.topic("start").name, EVENT_QOS)
        self.events: list[StatusMessage] = []  # status events of this run, malformed ones included
        self.begins: list[dict[str, Any]] = []  # the arm's episode/begin announcements (JSON) of this run
        self.node.create_subscription(String, topics.topic("status").name, self._on_status, EVENT_QOS)
        self.node.create_subscription(String, topics.topic("begin").name, self._on_begin, EVENT_QOS)
        self._param_clients: dict[str, AsyncParameterClient] = {}
        self.listen = tuple(listen)
        self.writer: EpisodeWriter | None = None  # set: episodes are goals of the write action
        self.steps = 60  # T of a goal (the arm's steps): pcaif graph run sets the arm's
        self.recognise = False  # goals ask for recognition (the visual node runs in mode infer)
        self.signals = StepSignals(self.node, self.listen)
        # the topics this client reads: the graph is up when their writers have matched it too
        self.reads = {topics.resolve(topics.topic(k).name, self.namespace) for k in ("status", "begin", *self.listen)}

    # -- callbacks ---------------------------------------------------------------------------
    def _on_status(self, msg: String) -> None:
        try:
            ev = StatusMessage.from_json(msg.data)
        except StatusError as exc:
            ev = StatusMessage.malformed(str(exc))
        if not self._foreign(ev):
            self.events.append(ev)

    def _on_begin(self, msg: String) -> None:
        try:
            begin = json.loads(msg.data)
        except ValueError:
            return
        if not self._foreign(begin):
            self.begins.append(begin)

    def _foreign(self, message: Mapping[str, Any]) -> bool:
        """Whether a status event or begin comes from a node of another run (counted)."""
        if not self.run_id or not isinstance(message, dict) or message.get("run_id", self.run_id) == self.run_id:
            return False
        self.foreign += 1
        return True

    def start(self, letter: str, index: int | None = None) -> None:
        """Publish ``episode/start`` for ``letter`` (episode ``index``) with this runner's run id."""
        self.pub_start.publish(String(data=StartRequest(letter, index, self.run_id).to_text()))

    # -- helpers -------------------------------------------------------------------------------
    def spin_once(self, timeout: float) -> None:
        """One turn of the executor; a SIGINT or SIGTERM received before or during it is raised here
        as KeyboardInterrupt (the runner's interrupt), never inside an rclpy call."""
        self._interrupt_if_signalled()
        self.executor.spin_once(timeout_sec=timeout)
        self._interrupt_if_signalled()

    def _interrupt_if_signalled(self) -> None:
        if self.process.stopping == STOP_SIGNAL:
            raise KeyboardInterrupt

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while True:
            left = end - time.monotonic()
            if left <= 0:
                return
            self.spin_once(min(left, 0.05))

    def wait_for_graph(self, procs: GraphProcesses | None, timeout: float = 30.0,
                       nodes: Sequence[str] = tuple(NODES)) -> None:
        """Wait until every node of ``nodes`` is up and has matched, on its own writers and
        readers, every peer among them and this client: each node reports its endpoints' matched
        counts (GraphNode._report_endpoints); a writer must see every reader the other nodes and
        this client created on its topic, a reader every writer. (A message written before its
        reader matched would be lost with volatile QoS.)"""
        deadline = time.monotonic() + timeout
        while True:
            if procs is not None:
                procs.check_alive()
            unmatched = self._unmatched_endpoints(nodes)
            if not unmatched and self.pub_start.get_subscription_count() >= 1:
                return
            if time.monotonic() > deadline:
                raise GraphError(f"the graph did not come up within {timeout} s: {'; '.join(unmatched)}")
            self.spin_for(0.05)

    def endpoint_reports(self, nodes: Sequence[str] = tuple(NODES)) -> dict[str, StatusMessage]:
        """The latest ``endpoints`` report of each node: matched readers per publisher topic and
        matched writers per subscription topic."""
        latest: dict[str, StatusMessage] = {}
        for ev in self.events:
            if ev.event is StatusEvent.ENDPOINTS and ev.node in nodes:
                latest[ev.node] = ev
        return latest

    def _unmatched_endpoints(self, nodes: Sequence[str]) -> list[str]:
        latest = self.endpoint_reports(nodes)
        missing = [f"{n}: no endpoint report yet" for n in nodes if n not in latest]
        if missing:
            return missing
        readers: dict[str, set[str]] = {}
        writers: dict[str, set[str]] = {}
        for n, ev in latest.items():
            for name in ev["subscriptions"]:
                readers.setdefault(name, set()).add(n)
            for name in ev["publishers"]:
                writers.setdefault(name, set()).add(n)
        for name in self.reads:
            readers.setdefault(name, set()).add(self.node.get_fully_qualified_name())
        out = []
        for n, ev in latest.items():
            for name, count in ev["publishers"].items():
                want = len(readers.get(name, set()) - {n})
                if count < want:
                    out.append(f"{n} writes {name} to {count} of {want} readers")
            for name, count in ev["subscriptions"].items():
                want = len(writers.get(name, set()) - {n})
                if count < want:
                    out.append(f"{n} reads {name} from {count} of {want} writers")
        return out

    def set_parameters(self, node: str, values: Mapping[str, Any], timeout: float = 15.0) -> None:
        """Set run-time (``dynamic``) parameters of one graph node, atomically, through its
        SetParametersAtomically service (what ``ros2 param set`` calls); only between episodes.
        GraphError with the node's reason when it refuses."""
        if not values:
            return
        client = self._param_clients.get(node)
        if client is None:
            client = AsyncParameterClient(self.node, f"{self.namespace}/{node}")
            self._param_clients[node] = client
        deadline = time.monotonic() + timeout
        while not client.services_are_ready():
            if time.monotonic() > deadline:
                raise GraphError(f"{self.namespace}/{node}: its parameter services are not available "
                                 f"(started with parameter_services:=false?)")
            self.spin_for(0.02)
        future = client.set_parameters_atomically([Parameter(k, value=v) for k, v in values.items()])
        while not future.done():
            if time.monotonic() > deadline:
                raise GraphError(f"{self.namespace}/{node}: no reply to setting {values} within {timeout} s")
            self.spin_once(0.02)
        result = future.result().result
        if not result.successful:
            raise GraphError(f"{self.namespace}/{node} refused {values}: {result.reason}")

    def run_episode(self, letter: str, index: int, procs: GraphProcesses | None = None,
                    timeout: float = 30.0, need: Sequence[str] = ("arm_sim", "visual_pcrnn", "motor_pcrnn", "aif_controller")) -> EpisodeResult:
        self.signals.clear()
        first_event, first_begin = len(self.events), len(self.begins)
        if self.writer is not None:
            self.writer.send(letter, index, self.steps, recognise=self.recognise)
        else:
            self.start(letter, index)
        t0 = time.monotonic()
        done: dict[str, StatusMessage] = {}
        res = EpisodeResult(episode=index, letter=letter, ok=False)
        info = None
        while True:
            self.spin_once(0.02)
            if procs is not None:
                dead = procs.dead()
                if dead:
                    res.events = self.events[first_event:]
                    try:
                        procs.check_alive()
                    except NodeDied as exc:
                        res.reason = f"episode {index} ('{letter}') failed: {exc}"
                    return res
            for ev in self.events[first_event:]:
                if ev.episode not in (index, None):
                    continue
                if ev.event in (StatusEvent.DONE, StatusEvent.SUMMARY) and ev.node in need:
                    done[ev.node] = ev
                elif ev.event is StatusEvent.ABORTED and ev.node == "arm_sim":
                    res.events = self.events[first_event:]
                    res.reason = ev["reason"]
                    others = [e["reason"] for e in res.events if e.event in (StatusEvent.ERROR, StatusEvent.ABORTED)
                              and e is not ev and e["reason"]]
                    if others:
                        res.reason += " | " + " | ".join(others)
                    return res
            result = self.writer.poll() if self.writer is not None else None
            if result is not None and result.aborted_reason:
                res.events, res.result = self.events[first_event:], result
                res.reason = f"episode {index} ('{letter}'): {result.aborted_reason}"
                return res
            if len(done) == len(need):
                break
            if time.monotonic() - t0 > timeout:
                res.events = self.events[first_event:]
                res.reason = (f"episode {index} ('{letter}') did not finish within {timeout} s; done so far: "
                              f"{sorted(done)}; events: {[e.get('reason') or e.event.value for e in res.events]}")
                return res
        arm = done["arm_sim"]
        res.ok = True
        res.steps = int(arm["steps"])
        res.wall_s = float(arm["wall_s"])
        res.latency_us = list(arm.get("latency_us", []))
        res.events = self.events[first_event:]
        res.summary = done.get("aif_controller", {})
        if self.writer is not None:
            res.result = self.writer.wait(30.0)  # the result, once every feedback has arrived
        # this start's begin (episode indices repeat across runs; begin and the done reports come
        # from different writers, so the begin may arrive after them)
        deadline = time.monotonic() + (5.0 if self.listen else 0.0)
        while True:
            info = next((b for b in self.begins[first_begin:] if b.get("episode") == index), None)
            if info is not None or time.monotonic() >= deadline:
                break
            self.spin_once(0.01)
        # collect what we listened to, in step order; count what did not arrive
        self.spin_for(0.0)
        if info is None:
            res.lost = res.steps * len(self.listen)  # without its stamps nothing can be assigned
        else:
            stamps = [info["stamp0_ns"] + t * info["dt_ns"] for t in range(info["steps"])]
            self.signals.wait(stamps, lambda: self.spin_once(0.01))
            for k in self.listen:
                res.signals[k], lost = self.signals.rows(k, stamps)
                if lost:
                    res.lost_by_topic[k] = lost
                res.lost += lost
        return res

    def close(self) -> None:
        self.process.close()

