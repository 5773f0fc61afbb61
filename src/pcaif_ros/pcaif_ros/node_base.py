"""What every node of the graph shares: parameters, the status topic, rejection accounting,
arm geometry parameters, and the ``main()`` skeleton (rclpy.init / spin / shutdown, Jazzy style,
as in ros2/demos demo_nodes_py)."""

from __future__ import annotations

import cProfile
import os
import signal
import time
from typing import Any, Callable, Iterable, Optional, cast

import rclpy
from rcl_interfaces.msg import SetParametersResult
from rclpy.duration import Duration
from rclpy.event_handler import PublisherEventCallbacks, QoSRequestedIncompatibleQoSInfo, SubscriptionEventCallbacks
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.publisher import Publisher
from rclpy.subscription import Subscription
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import String

from pcaif_model.arm import Arm, ArmConfig
from pcaif_ros import topics
from pcaif_ros.convert import RejectCounter, Rejected, message_type
from pcaif_ros.episodes import check_run_id
from pcaif_ros.executor import make_executor
from pcaif_ros.lifetime import parent_gone
from pcaif_ros.params import Params, StartupError
from pcaif_ros.qos import qos_of
from pcaif_ros.scheduler import Admission, Verdict
from pcaif_ros.status import StatusEvent, StatusMessage
from pcaif_ros.writer import Writer

__all__ = ["GraphNode", "Writer", "run_node", "StartupError", "declare_arm"]


class GraphNode(Node):
    """A node of the graph: Params helper ``self.params``, ``status()``, ``rejected()``."""

    def __init__(self, name: str) -> None:
        fast = os.environ.get("PCAIF_NO_PARAM_SERVICES") == "1"
        super().__init__(name, start_parameter_services=not fast)
        self.params = Params(self)
        self.run_id = self.params.str("run_id", "", "the run this node belongs to: it acts only on episode/start "
                                      "and episode/begin messages carrying this id (set by pcaif graph run); "
                                      "empty: accept any")
        try:
            check_run_id(self.run_id)
        except ValueError as exc:
            self.params.fail("run_id", str(exc))
        self.counts = RejectCounter()
        self._endpoints: list[Any] = []  # every publisher and subscription, for the readiness report
        self._matched: Optional[tuple[Any, ...]] = None
        self._status_pub = self.publisher("status")
        self._status_msg = String()
        self.create_timer(0.1, self._report_endpoints)

    def _report_endpoints(self) -> None:
        """Readiness handshake: whenever the number of peers matched on any of this node's
        endpoints changes, publish an ``endpoints`` status with the counts. The runner starts the
        first episode only when every node's own writers and readers have matched their peers
        (a step message written before its reader matched would be lost: volatile QoS)."""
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

    def busy(self) -> Optional[str]:
        """Why parameters cannot change now (an episode is running), or None."""
        return None

    def reconfigure(self, values: dict[str, Any]) -> None:
        """Apply validated run-time values {name: value} of dynamic parameters, all or nothing;
        raise ValueError with the reason to refuse them."""
        raise ValueError(f"{self.get_name()} has no run-time parameters")

    def current(self, names: Iterable[str], values: dict[str, Any]) -> dict[str, Any]:
        """{name: value} of ``names``: the new ``values`` where given, else the current ones."""
        return {n: values[n] if n in values else self.get_parameter(n).value for n in names}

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
        except Exception as exc:  # a bug must not take the node down through rclpy's service callback
            self.get_logger().error(f"parameter change {changes} failed: {type(exc).__name__}: {exc}")
            return SetParametersResult(successful=False, reason=f"{type(exc).__name__}: {exc}")
        self.get_logger().info("parameters changed: " + ", ".join(f"{k}={v!r}" for k, v in sorted(changes.items())))
        self.status(StatusEvent.PARAMETERS, values=dict(changes))
        return SetParametersResult(successful=True)

    def create_publisher(self, msg_type: Any, topic: str, qos_profile: Any, **kwargs: Any) -> Publisher:
        """Publishers without rclpy's default QoS-event handlers: each is a waitable the executor
        walks on every wake-up, and the graph's ~8 publishers per node made that a large part of a
        step's cost. Incompatible QoS is still reported on the subscriber's side."""
        if "event_callbacks" not in kwargs and os.environ.get("PCAIF_PUBLISHER_EVENTS") != "1":
            kwargs["event_callbacks"] = PublisherEventCallbacks(use_default_callbacks=False)
        pub = super().create_publisher(msg_type, topic, qos_profile, **kwargs)
        self._track(pub)
        return pub

    def create_subscription(self, msg_type: Any, topic: str, callback: Callable[[Any], None], qos_profile: Any,
                            **kwargs: Any) -> Subscription:
        """Subscriptions keep one default QoS-event handler: incompatible QoS is logged (the useful
        one for users who subscribe with other QoS); the others are dropped like the publishers'."""
        if "event_callbacks" not in kwargs and os.environ.get("PCAIF_PUBLISHER_EVENTS") != "1":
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
        return Writer(self.create_publisher(message_type(t), t.name, qos_of(t)))

    def subscribe(self, key: str, callback: Callable[[Any], None]) -> Subscription:
        """A reader of the table's topic ``key`` (its relative name, its type, its QoS)."""
        t = topics.topic(key)
        return self.create_subscription(message_type(t), t.name, callback, qos_of(t))

    def _track(self, endpoint: Publisher | Subscription) -> None:
        # rclpy's own endpoints (parameter events, made inside Node.__init__) are not the graph's
        if "_endpoints" in self.__dict__:
            self._endpoints.append(endpoint)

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


def declare_arm(params: Params, dynamic_links: bool = False) -> Optional[Arm]:
    """The arm geometry parameters (controller and simulator must agree with the motor model).
    ``dynamic_links``: the link lengths may change between episodes (the arm simulator's body)."""
    d = ArmConfig()
    lengths = params.floats("link_lengths", d.link_lengths, "arm link lengths (canvas units), one per joint"
                            + ("; may change between episodes (a change of body)" if dynamic_links else ""),
                            dynamic=dynamic_links)
    base = params.floats("base", d.base, "arm base position (x, y) in the canvas frame", length=2)
    offsets = params.floats("joint_offsets", d.joint_offsets, "joint angle offsets (rad): θⱼ = offsetⱼ + s·tanh(mⱼ)")
    scale = params.float("joint_scale", d.joint_scale, 0.0, 10.0, "s in θⱼ = offsetⱼ + s·tanh(mⱼ) (rad)", open_low=True)
    try:
        return Arm(ArmConfig(link_lengths=tuple(lengths), base=cast(tuple[float, float], tuple(base)), joint_offsets=tuple(offsets),
                             joint_scale=scale))
    except (ValueError, TypeError) as exc:
        params.fail("link_lengths/base/joint_offsets/joint_scale", str(exc))
        return None


FLUSH_TIMEOUT = 5.0  # seconds a stopping node waits, in all, for its reliable readers to acknowledge


def flush_publishers(node: Node, timeout: float) -> bool:
    """Wait, at most ``timeout`` s in all, until every reliable subscriber (the recorder above all)
    has acknowledged what this node published. A sample dropped on a loaded machine is resent
    only after the writer's next heartbeat (readers acknowledge on heartbeats too: every 0.1 s
    with the graph's ``dds_profile``, 3 s by Fast DDS's default); a node that exits at once takes
    it with it. False when something stayed unacknowledged (logged)."""
    deadline = time.monotonic() + timeout
    for pub in list(node.publishers):
        left = max(0.0, deadline - time.monotonic())
        if not pub.wait_for_all_acked(Duration(seconds=left)):
            node.get_logger().warning(f"{pub.topic_name}: not every subscriber acknowledged the last messages "
                                      f"within {timeout:g} s of shutting down")
            return False
    return True


def run_node(factory: Callable[[], GraphNode], args: Optional[list[str]] = None) -> int:
    """rclpy.init, build the node, spin until Ctrl-C / SIGTERM / external shutdown, clean up.
    Returns the exit status: 0, or 2 when the node refused to start (the reason is logged).

    SIGINT and SIGTERM only set a flag that the spin loop checks (at most 0.1 s later): rclpy's
    own handler would raise KeyboardInterrupt wherever the main thread is, and raised inside
    rclpy's C++ message conversion it surfaces as a RuntimeError and a non-zero exit."""
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop: list[int] = []
    previous = {sig: signal.signal(sig, lambda signum, frame: stop.append(signum))
                for sig in (signal.SIGINT, signal.SIGTERM)}
    node: Optional[GraphNode] = None
    executor = None
    code = 0
    try:
        node = factory()
        executor = make_executor()
        executor.add_node(node)

        orphaned = parent_gone()

        def spin() -> None:
            while not stop and rclpy.ok():
                executor.spin_once(timeout_sec=0.1)
                if orphaned():
                    node.get_logger().warning("the graph runner that started this node is gone: shutting down")
                    break

        prof_dir = os.environ.get("PCAIF_PROFILE_DIR")
        if prof_dir:  # profile the node's spin (scripts/bench_graph.py --profile)

            prof = cProfile.Profile(time.thread_time)  # CPU time of the spinning thread, not wall time
            try:
                prof.runcall(spin)
            finally:
                prof.dump_stats(os.path.join(prof_dir, f"{node.get_name()}.prof"))
        else:
            spin()
    except StartupError as exc:
        rclpy.logging.get_logger(getattr(factory, "node_name", "pcaif_graph")).error(f"refusing to start: {exc}")
        code = 2
    except ExternalShutdownException:
        pass
    finally:
        if executor is not None:
            executor.shutdown()  # lets go of the node's handles before the node is destroyed
        if node is not None:
            try:
                flush_publishers(node, FLUSH_TIMEOUT)
                node.shutdown_hook()
            finally:
                node.destroy_node()
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return code
