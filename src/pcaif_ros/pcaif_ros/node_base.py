"""What every node of the graph shares: parameters, the status topic, rejection accounting,
arm geometry parameters, and the ``main()`` skeleton (rclpy.init / spin / shutdown, Jazzy style,
as in ros2/demos demo_nodes_py)."""

from __future__ import annotations

import cProfile
import os
import time
from collections.abc import Callable, Iterable
from typing import Any, ClassVar, Protocol, cast

import rclpy
from rcl_interfaces.msg import SetParametersResult
from rclpy.event_handler import (
    PublisherEventCallbacks,
    QoSRequestedIncompatibleQoSInfo,
    SubscriptionEventCallbacks,
)
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_service import ParameterService
from rclpy.publisher import Publisher
from rclpy.subscription import Subscription
from rclpy.utilities import get_default_context
from std_msgs.msg import String

from pcaif_model.arm import Arm, ArmConfig
from pcaif_ros import topics
from pcaif_ros.cdr import CdrError, JointStateReader, PointReader
from pcaif_ros.convert import RejectCounter, Rejected, message_type
from pcaif_ros.episodes import check_run_id
from pcaif_ros.node_parameters import NodeParameters
from pcaif_ros.params import Params, StartupError, unknown_parameter
from pcaif_ros.process import (
    FLUSH_TIMEOUT,
    STOP_PARENT,
    RosArgumentsError,
    RosProcess,
    flush_publishers,
)
from pcaif_ros.qos import qos_of
from pcaif_ros.realtime_scheduling import (
    SchedulingRequest,
    apply_scheduling,
    parse_cpus,
)
from pcaif_ros.scheduler import Admission, Verdict
from pcaif_ros.status import StatusEvent, StatusMessage
from pcaif_ros.writer import HEARD_REFRESH_S, Writer

_READERS: dict[str, Callable[[], Callable[[bytes, str], Any]]] = {topics.POINT: PointReader,
                                                                  topics.JSTATE: JointStateReader}

__all__ = ["GraphNode", "Writer", "run_node", "StartupError", "declare_arm", "flush_publishers"]


class GraphNode(Node):
    """A node of the graph: Params helper ``self.params``, ``status()``, ``rejected()``."""

    node_name: ClassVar[str]  # each node's default name (its class sets it)

    def __init__(self, name: str) -> None:
        super().__init__(name, start_parameter_services=False)  # started below unless parameter_services is false
        self.params = Params(self)
        self.process_options = self.params.read(NodeParameters)
        self.run_id = self.process_options.run_id
        if self.process_options.parameter_services:
            self._parameter_service = ParameterService(self)
        try:
            check_run_id(self.run_id)
        except ValueError as exc:
            self.params.fail("run_id", str(exc))
        self._schedule(self.process_options)
        self.counts = RejectCounter()
        self._endpoints: list[Any] = []  # every publisher and subscription, for the readiness report
        self._matched: tuple[Any, ...] | None = None
        self._status_pub = self.publisher("status")
        self._status_msg = String()
        self.create_timer(0.1, self._report_endpoints)

    def _schedule(self, v: NodeParameters) -> None:
        """The process's CPUs (``cpu_affinity``, in both clocks) and, with clock realtime, its
        threads at ``thread_priority`` (SCHED_FIFO) and its memory locked
        (:mod:`pcaif_ros.realtime_scheduling`); what the OS refuses is a warning."""
        try:
            cpus = parse_cpus(v.cpu_affinity)
        except ValueError as exc:
            self.params.fail("cpu_affinity", str(exc).removeprefix("cpu_affinity: "))
            return
        realtime = v.clock == "realtime"
        req = SchedulingRequest(v.thread_priority, v.lock_memory, cpus) if realtime else SchedulingRequest(cpus=cpus)
        if req.empty:
            return
        done = apply_scheduling(req)
        for why in done.failed:
            self.get_logger().warning(why)
        if done.applied:
            self.get_logger().info(("real-time scheduling: " if realtime else "scheduling: ") + ", ".join(done.applied))

    def _report_endpoints(self) -> None:
        """Readiness handshake: whenever the number of peers matched on any of this node's
        endpoints changes, publish an ``endpoints`` status with the counts. The runner starts the
        first episode only when every node's own writers and readers have matched their peers
        (a step message written before its reader matched would be lost: volatile QoS). While an
        episode runs the counts wait for its end: every reader of the reports (the runner's
        ``wait_for_graph``, an observer's start) reads them between episodes, and the count costs
        a few percent of a node's CPU at the graph's speed. After an aborted episode they resume
        once the node has given it up (its ``timeout``)."""
        if self.busy() is not None:
            return
        pubs = {e.topic_name: e.get_subscription_count() for e in self._endpoints if hasattr(e, "get_subscription_count")}
        subs = {e.topic_name: e.get_publisher_count() for e in self._endpoints if hasattr(e, "get_publisher_count")}
        key = (tuple(sorted(pubs.items())), tuple(sorted(subs.items())))
        if key != self._matched:
            self._matched = key
            self.status(StatusEvent.ENDPOINTS, publishers=pubs, subscriptions=subs)

    # -- parameters set at run time -------------------------------------------------------------
    def allow_dynamic(self) -> None:
        """Accept run-time changes of the parameters declared ``dynamic=True`` (call at the end
        of ``__init__``). A change is refused while :meth:`busy` names a running episode, and
        validated as at start-up by :meth:`reconfigure`; refused changes leave the node as it was
        and the SetParameters reply carries the reason."""
        self.add_pre_set_parameters_callback(self._integers_as_doubles)
        self.add_on_set_parameters_callback(self._on_set_parameters)

    def busy(self) -> str | None:
        """Why parameters cannot change now (an episode is running), or None."""
        return None

    def reconfigure(self, values: dict[str, Any]) -> None:
        """Apply validated run-time values {name: value} of dynamic parameters, all or nothing;
        raise ValueError with the reason to refuse them."""
        raise ValueError(f"{self.get_name()} has no run-time parameters")

    def current(self, names: Iterable[str], values: dict[str, Any]) -> dict[str, Any]:
        """{name: value} of ``names``: the new ``values`` where given, else the current ones."""
        return {n: values[n] if n in values else self.get_parameter(n).value for n in names}

    def set_parameters_atomically(self, parameter_list: list[Parameter]) -> SetParametersResult:
        """rclpy's, but a name this node does not declare is refused with a reason naming it and
        the closest parameter it has (rclpy's exception names none: "Invalid access to undeclared
        parameter(s): []"). The parameter services call this for ``ros2 param set``."""
        unknown = [p.name for p in parameter_list if not self.has_parameter(p.name)]
        if unknown:
            names = [n for n in self._parameters]  # what ros2 param list shows
            return SetParametersResult(successful=False, reason="; ".join(
                unknown_parameter(self.get_fully_qualified_name(), n, names) for n in unknown))
        return super().set_parameters_atomically(parameter_list)

    def _integers_as_doubles(self, params: list[Parameter]) -> list[Parameter]:
        """``ros2 param set … alpha_m 1`` sends an integer: store it as the double it means (so the
        declared range applies and ``get`` reports a double)."""
        return [Parameter(p.name, Parameter.Type.DOUBLE, float(p.value))
                if p.type_ == Parameter.Type.INTEGER and self.params.is_double(p.name) else p for p in params]

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        changes = {p.name: p.value for p in params}
        fixed = sorted(n for n in changes if n not in self.params.dynamic)
        if fixed:
            return SetParametersResult(successful=False, reason=f"{', '.join(fixed)}: read-only after start-up "
                                                                "(restart the node to change it)")
        why = self.busy()
        if why:
            return SetParametersResult(successful=False,
                                       reason=f"{why}: set {', '.join(sorted(changes))} between episodes")
        try:
            values = {n: self.params.runtime_value(n, v) for n, v in changes.items()}
            self.reconfigure(values)
        except (ValueError, StartupError) as exc:
            self.get_logger().warning(f"refused parameter change {changes}: {exc}")
            return SetParametersResult(successful=False, reason=str(exc))
        except Exception as exc:  # a bug must not take the node down through rclpy's service callback  # noqa: BLE001
            self.get_logger().error(f"parameter change {changes} failed: {type(exc).__name__}: {exc}")
            return SetParametersResult(successful=False, reason=f"{type(exc).__name__}: {exc}")
        self.get_logger().info("parameters changed: " + ", ".join(f"{k}={v!r}" for k, v in sorted(changes.items())))
        self.status(StatusEvent.PARAMETERS, values=dict(changes))
        return SetParametersResult(successful=True)

    def create_publisher(self, msg_type: Any, topic: str, qos_profile: Any, **kwargs: Any) -> Publisher:
        """Publishers without rclpy's default QoS-event handlers: each is a waitable the executor
        walks on every wake-up, and the graph's ~8 publishers per node made that a large part of a
        step's cost. Incompatible QoS is still reported on the subscriber's side. The
        ``publisher_events`` parameter restores rclpy's defaults."""
        if "event_callbacks" not in kwargs and not self._publisher_events():
            kwargs["event_callbacks"] = PublisherEventCallbacks(use_default_callbacks=False)
        pub = super().create_publisher(msg_type, topic, qos_profile, **kwargs)
        self._track(pub)
        return pub

    def create_subscription(self, msg_type: Any, topic: str, callback: Callable[[Any], None], qos_profile: Any,
                            **kwargs: Any) -> Subscription:
        """Subscriptions keep one default QoS-event handler: incompatible QoS is logged (the useful
        one for users who subscribe with other QoS); the others are dropped like the publishers'."""
        if "event_callbacks" not in kwargs and not self._publisher_events():
            log = self.get_logger()

            def incompatible(info: QoSRequestedIncompatibleQoSInfo) -> None:
                log.warning(f"{topic}: a publisher offers a QoS incompatible with this subscription "
                            f"(policy {info.last_policy_kind}); its messages are not received")

            kwargs["event_callbacks"] = SubscriptionEventCallbacks(incompatible_qos=incompatible,
                                                                   use_default_callbacks=False)
        sub = super().create_subscription(msg_type, topic, callback, qos_profile, **kwargs)
        self._track(sub)
        return sub

    def publisher(self, key: str) -> Writer:
        """A writer of the table's topic ``key`` (its relative name, its type, its QoS)."""
        t = topics.topic(key)
        writer = Writer(self.create_publisher(message_type(t), t.name, qos_of(t)), 0.0 if t.event else HEARD_REFRESH_S)
        self.__dict__.setdefault("_writers", []).append(writer)
        return writer

    def refresh_writers(self) -> None:
        """Each writer counts its matched readers again before its next message (at an episode's
        begin: a reader matched before it gets the whole episode)."""
        for writer in self.__dict__.get("_writers", ()):
            writer.refresh()

    def subscribe(self, key: str, callback: Callable[[Any], None]) -> Subscription:
        """A reader of the table's topic ``key`` (its relative name, its type, its QoS). A
        PointStamped or JointState topic is taken as bytes and handed to ``callback`` as its view
        (:mod:`pcaif_ros.cdr`); bytes that are not its CDR are rejected (:meth:`rejected`)."""
        t = topics.topic(key)
        reader = _READERS.get(t.type)
        if reader is None:
            return self.create_subscription(message_type(t), t.name, callback, qos_of(t))
        read = reader()  # one per subscription: it keeps the layout of its topic's messages

        def on_bytes(data: bytes) -> None:
            try:
                view = read(data, t.name)
            except CdrError as exc:
                self.rejected(key, Rejected(str(exc)))
                return
            callback(view)

        return self.create_subscription(message_type(t), t.name, on_bytes, qos_of(t), raw=True)

    def _publisher_events(self) -> bool:
        """The ``publisher_events`` parameter (false for rclpy's own endpoints, made before it is read)."""
        options = self.__dict__.get("process_options")
        return bool(options is not None and options.publisher_events)

    def _track(self, endpoint: Publisher | Subscription) -> None:
        # rclpy's own endpoints (parameter events, made inside Node.__init__) are not the graph's
        if "_endpoints" in self.__dict__:
            self._endpoints.append(endpoint)

    def wall_ns(self) -> int:
        """The node's clock now (ns): the time base of the stamps, and of real time's deadlines."""
        return int(self.get_clock().now().nanoseconds)

    def status(self, event: StatusEvent, **fields: Any) -> None:
        """Publish an ``episode/status`` event of this node (with its run id, stamped now)."""
        self._status_msg.data = StatusMessage.now(self.get_name(), event, self.run_id, **fields).to_json()
        self._status_pub.publish(self._status_msg)

    def rejected(self, key: str, exc: Rejected) -> None:
        """An invalid input message: count it, log it, report it; it is not used."""
        n = self.counts.reject(key)
        self.get_logger().warning(f"rejected a message on {topics.topic(key).name}: {exc} (rejected so far: {n})",
                                  throttle_duration_sec=1.0)
        self.status(StatusEvent.REJECTED, topic=topics.topic(key).name, reason=str(exc), count=n)

    def owns(self, key: str, run_id: str) -> bool:
        """Whether an episode/start or episode/begin with ``run_id`` is for this node; a message of
        another run is rejected (counted, reported) and not acted on."""
        if not self.run_id or run_id == self.run_id:
            return True
        self.rejected(key, Rejected(f"run id {run_id or '(none)'!r} is not this node's run {self.run_id!r} "
                                    "(another runner in the same ROS domain and namespace?)"))
        return False

    def not_used(self, adm: Admission) -> None:
        """An input the step scheduler did not admit: rejected when foreign, counted when stale."""
        if adm.verdict is Verdict.FOREIGN:
            self.rejected(adm.key, Rejected(adm.reason))
        elif adm.verdict is Verdict.STALE:
            self.stale(adm.key, adm.stamp)

    def stale(self, key: str, stamp: int) -> None:
        """A valid message whose stamp is not a step this node waits for (an old or aborted episode)."""
        n = self.counts.stale_msg(key)
        self.get_logger().debug(f"ignored {topics.topic(key).name} with stamp {stamp} (stale so far: {n})")

    def shutdown_hook(self) -> None:
        """Called once before the node is destroyed (e.g. to save a learned model)."""


class ArmGeometry(Protocol):
    """The arm geometry parameters of a node's parameter set (controller and simulator)."""

    @property
    def link_lengths(self) -> tuple[float, ...]: ...
    @property
    def base(self) -> tuple[float, ...]: ...
    @property
    def joint_offsets(self) -> tuple[float, ...]: ...
    @property
    def joint_scale(self) -> float: ...


def declare_arm(params: Params, v: ArmGeometry) -> Arm | None:
    """The arm of the geometry parameters ``v`` (controller and simulator must agree with the
    motor model); None with the reason collected in ``params`` when the core refuses it."""
    try:
        return Arm(ArmConfig(link_lengths=tuple(v.link_lengths), base=cast(tuple[float, float], tuple(v.base)),
                             joint_offsets=tuple(v.joint_offsets), joint_scale=v.joint_scale))
    except (ValueError, TypeError) as exc:
        params.fail("link_lengths/base/joint_offsets/joint_scale", str(exc))
        return None


def run_node(factory: Callable[[], GraphNode], args: list[str] | None = None) -> int:
    """A node process (:class:`pcaif_ros.process.RosProcess`): build the node, spin until Ctrl-C /
    SIGTERM / its parent runner is gone / external shutdown, flush its publishers, its
    ``shutdown_hook``, clean up. Returns the exit status: 0, or 2 when the node refused to start
    (the reason is logged). A node whose ``profile_dir`` parameter names a folder writes the
    cProfile of its spin there (``<node>.prof``, scripts/bench_graph.py --profile)."""
    try:
        proc = RosProcess(args, context=get_default_context())
    except RosArgumentsError as exc:
        rclpy.logging.get_logger(getattr(factory, "node_name", "pcaif_graph")).error(f"refusing to start: {exc}")
        return 2
    code = 0
    node: GraphNode | None = None
    try:
        node = proc.add(factory())
        proc.on_close(node.shutdown_hook)
        prof_dir = node.process_options.profile_dir
        if prof_dir:
            prof = cProfile.Profile(time.thread_time)  # CPU time of the spinning thread, not wall time
            try:
                why = prof.runcall(proc.spin)
            finally:
                prof.dump_stats(os.path.join(prof_dir, f"{node.get_name()}.prof"))
        else:
            why = proc.spin()
        if why == STOP_PARENT:
            node.get_logger().warning("the graph runner that started this node is gone: shutting down")
    except StartupError as exc:
        rclpy.logging.get_logger(getattr(factory, "node_name", "pcaif_graph")).error(f"refusing to start: {exc}")
        code = 2
    except ExternalShutdownException:
        pass
    finally:
        proc.close(flush=FLUSH_TIMEOUT if node is not None else 0.0)
    return code
