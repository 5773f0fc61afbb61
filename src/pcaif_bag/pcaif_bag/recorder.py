"""The recorder node: raw subscriptions -> a rosbag2 directory (MCAP by default, sqlite3 on request).

Run alone or from ``pcaif graph run --bag DIR``::

    ros2 run pcaif_bag recorder --ros-args -p output:=BAG [-p storage:=sqlite3] \\
        [-p topics:="['/pcaif/o_v', ...]"] [-p regex:='^/pcaif/'] [-p stamp:=header]
    python -m pcaif_bag.recorder --ros-args -p output:=BAG

Parameters:

- ``output`` (string, required): the bag directory; it must not exist (never overwritten).
- ``storage``: ``mcap`` (default) or ``sqlite3``.
- ``topics`` (string array): fully resolved topic names; empty with no ``regex``: every topic
  (except ``/rosout``, ``/parameter_events`` and hidden ones), discovered for as long as it runs.
  A topic is subscribed once it has a publisher: the publishers' QoS decides the subscription's
  (reliable if all are, transient-local if all are) and is stored as its offered QoS.
- ``regex``: also record topics whose name matches (``re.search``).
- ``exclude``: regex of topic names never recorded.
- ``stamp``: ``receive`` (default: the time the message arrived) or ``header`` (the message's
  header stamp where its type starts with a std_msgs/Header, the receive time otherwise).
- ``qos_depth``: subscription history depth (keep-last), default 10000.
- ``discovery_period``: seconds between topic discoveries, default 0.1.

Messages are written unchanged (the serialized CDR bytes), with their type, definition, type
hash and the QoS profiles their publishers offered (rosbag2's ``offered_qos_profiles``). Reception
and writing are decoupled by a queue and a writer thread (:class:`~pcaif_bag.bag_sink.BagSink`).
SIGINT or SIGTERM: the subscriptions are drained, the queue flushed and the bag finalised
(``metadata.yaml``, MCAP summary), exit code 0.
Refusing to overwrite, an unwritable directory or a full disk: a clear error, exit code 2. Messages
DDS reports lost on the way to the recorder from a reliable publisher (``message_lost`` events: a
writer no longer had them when they were asked for again) are logged as they happen; the bag is
finalised and the exit code is 4. (A loss DDS learns of only after the recorder stopped, at the
writer's next heartbeat, is not seen.)
"""

from __future__ import annotations

import json
import re
import signal
import sys
import threading
import time
from dataclasses import dataclass
from typing import Optional

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.event_handler import SubscriptionEventCallbacks, UnsupportedEventTypeError
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from pcaif_bag.bag_sink import STORAGES, BagSink
from pcaif_bag.errors import BagError, RecorderError, UnknownTypeError
from pcaif_bag.typesupport import has_header, header_stamp_ns, msg_class, qos_to_rosbags
from pcaif_ros.executor import make_executor
from pcaif_ros.lifetime import parent_gone

__all__ = ["BagSink", "Recorder", "main", "STORAGES", "DEFAULT_EXCLUDE"]

DEFAULT_EXCLUDE = r"^/(rosout|parameter_events)$"


LOST_EXIT_CODE = 4  # the bag is finalised but misses messages DDS reported lost


class Recorder:
    """Discovery and raw subscriptions of one rclpy node, feeding a :class:`BagSink`."""

    def __init__(self, node, sink: BagSink, topics=(), regex: str = "", exclude: str = DEFAULT_EXCLUDE,
                 stamp: str = "receive", qos_depth: int = 10000) -> None:
        if stamp not in ("receive", "header"):
            raise RecorderError(f"stamp must be 'receive' or 'header', got {stamp!r}")
        if int(qos_depth) < 1:
            raise RecorderError(f"qos_depth must be ≥ 1, got {qos_depth}")
        bad = [t for t in topics if not t.startswith("/")]
        if bad:
            raise RecorderError(f"topics must be fully resolved names (starting with '/'): {bad}")
        try:
            self.regex = re.compile(regex) if regex else None
            self.exclude = re.compile(exclude) if exclude else None
        except re.error as exc:
            raise RecorderError(f"bad regular expression: {exc}") from None
        self.node = node
        self.sink = sink
        self.wanted = list(dict.fromkeys(topics))
        self.all_topics = not self.wanted and self.regex is None
        self.stamp = stamp
        self.qos_depth = int(qos_depth)
        self.subs: dict[str, tuple] = {}  # topic -> (subscription, key, msgtype)
        self.skipped: dict[str, str] = {}
        self.lost: dict[str, int] = {}  # topic -> messages DDS reported lost on the way here
        self.log = node.get_logger()

    def wants(self, name: str) -> bool:
        if name in self.wanted:
            return True
        if self.exclude is not None and self.exclude.search(name):
            return False
        if self.all_topics:
            return not any(part.startswith("_") for part in name.split("/"))
        return self.regex is not None and self.regex.search(name) is not None

    def discover(self) -> None:
        for name, types in self.node.get_topic_names_and_types():
            if name in self.subs or name in self.skipped or not self.wants(name):
                continue
            infos = self.node.get_publishers_info_by_topic(name)
            if not infos:
                continue  # known only from subscriptions: wait for a publisher (its QoS decides ours)
            if len(types) > 1:
                self.log.warning(f"topic {name} has several types {types}: recording {types[0]}")
            self._subscribe(name, types[0], infos)

    def missing(self) -> list[str]:
        return [t for t in self.wanted if t not in self.subs]

    def _subscribe(self, topic: str, msgtype: str, infos: list) -> None:
        try:
            cls = msg_class(msgtype)
            offered = [qos_to_rosbags(i.qos_profile) for i in infos]
            key = self.sink.add_topic(topic, msgtype, offered)
        except UnknownTypeError as exc:
            if topic in self.wanted:
                raise
            self.skipped[topic] = str(exc)
            self.log.warning(f"not recording {topic}: {exc}")
            return
        reliable = all(int(i.qos_profile.reliability) == int(ReliabilityPolicy.RELIABLE) for i in infos)
        latched = bool(infos) and all(
            int(i.qos_profile.durability) == int(DurabilityPolicy.TRANSIENT_LOCAL) for i in infos
        )
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=self.qos_depth,
            reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
        )
        put = self.sink.put
        use_header = self.stamp == "header" and has_header(msgtype)

        def on_message(data, info) -> None:
            put(key, header_stamp_ns(data) if use_header else info["received_timestamp"], data)

        def on_lost(info) -> None:  # DDS knows a sample will never come (the writer no longer has it)
            if not reliable:  # best effort: gaps are what the publisher chose
                self.log.warning(f"{topic} (best effort): {info.total_count_change} message(s) lost",
                                 throttle_duration_sec=5.0)
                return
            self.lost[topic] = self.lost.get(topic, 0) + int(info.total_count_change)
            self.log.error(f"{topic}: {info.total_count_change} message(s) lost before reaching the recorder "
                           f"({self.lost[topic]} so far): the bag misses them")

        def on_incompatible(info) -> None:
            self.log.warning(f"{topic}: a publisher offers a QoS incompatible with the recorder's "
                             f"(policy {info.last_policy_kind}); its messages are not recorded")

        events = SubscriptionEventCallbacks(message_lost=on_lost, incompatible_qos=on_incompatible,
                                            use_default_callbacks=False)
        try:
            sub = self.node.create_subscription(cls, topic, on_message, qos, raw=True, event_callbacks=events)
        except UnsupportedEventTypeError:  # an RMW without message-lost events: record without them
            self.log.warning(f"{topic}: this RMW does not report lost messages; recording without that check")
            events = SubscriptionEventCallbacks(incompatible_qos=on_incompatible, use_default_callbacks=False)
            sub = self.node.create_subscription(cls, topic, on_message, qos, raw=True, event_callbacks=events)
        self.subs[topic] = (sub, key, msgtype, cls, use_header)
        self.log.info(f"recording {topic} [{msgtype}] ({len(infos)} publisher(s), "
                      f"{'reliable' if reliable else 'best effort'}{', transient local' if latched else ''})")

    def drain(self) -> int:
        """Take whatever is still waiting in the subscriptions (after the executor stopped, before
        closing: nothing received is left behind)."""
        n = 0
        put = self.sink.put
        for sub, key, _, cls, use_header in self.subs.values():
            take = sub.handle.take_message
            with sub.handle:
                while True:
                    r = take(cls, True)
                    if r is None:
                        break
                    d, i = r
                    put(key, header_stamp_ns(d) if use_header else i["received_timestamp"], d)
                    n += 1
        return n


def _string_list(value) -> list[str]:
    if value is None:
        return []
    if isinstance(value, str):
        return [t.strip() for t in value.split(",") if t.strip()]
    return [str(t).strip() for t in value if str(t).strip()]


@dataclass(frozen=True)
class RecorderSettings:
    """The recorder node's parameters (see the module docstring)."""

    output: str
    storage: str
    topics: list[str]
    regex: str
    exclude: str
    stamp: str
    depth: int
    period: float


def _stop_on_signals() -> threading.Event:
    """SIGINT and SIGTERM set the returned event: the recording loop ends and the bag is finalised."""
    stop = threading.Event()

    def on_signal(signum, frame):
        stop.set()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    return stop


def _declare_settings(node: Node) -> RecorderSettings:
    """Declare the node's parameters and check them (RecorderError with the reason)."""
    def declare(name, default, desc, ptype=None, dynamic=False):
        d = ParameterDescriptor(description=desc, dynamic_typing=dynamic)
        if ptype is not None:
            d.type = ptype
        return node.declare_parameter(name, default, d).value

    settings = RecorderSettings(
        output=declare("output", "", "bag directory to create (must not exist)"),
        storage=declare("storage", "mcap", "storage plug-in: mcap or sqlite3"),
        topics=_string_list(declare("topics", None, "fully resolved topic names (empty: all topics)", dynamic=True)),
        regex=declare("regex", "", "also record topics matching this regular expression"),
        exclude=declare("exclude", DEFAULT_EXCLUDE, "never record topics matching this regular expression"),
        stamp=declare("stamp", "receive", "timestamps: 'receive' (arrival time) or 'header' (header stamp)"),
        depth=declare("qos_depth", 10000, "subscription history depth"),
        period=declare("discovery_period", 0.1, "seconds between topic discoveries"),
    )
    if not settings.output:
        raise RecorderError("parameter 'output' (the bag directory) is required")
    if not (0.001 <= float(settings.period) <= 60.0):
        raise RecorderError(f"discovery_period must be in [0.001, 60] s, got {settings.period}")
    return settings


def _open_bag(node: Node, settings: RecorderSettings) -> tuple[BagSink, Recorder]:
    """Create the bag (never over an existing one) and the recorder that feeds it."""
    sink = BagSink(settings.output, settings.storage, custom={
        "pcaif_bag.stamp": settings.stamp,
        "pcaif_bag.topics": json.dumps(settings.topics),
        "pcaif_bag.regex": settings.regex,
    })
    rec = Recorder(node, sink, settings.topics, settings.regex, settings.exclude, settings.stamp, settings.depth)
    node.get_logger().info(
        f"recording into {sink.path} ({settings.storage}); "
        + (f"topics {settings.topics}" if settings.topics else "") + (f" regex {settings.regex!r}" if settings.regex else "")
        + ("all topics" if rec.all_topics else ""))
    return sink, rec


def _record_until_stopped(executor, rec: Recorder, sink: BagSink, stop: threading.Event, period: float, log) -> None:
    """Discover topics every ``period`` s and take messages, until a signal or a write error."""
    t_start = time.monotonic()
    next_discovery = 0.0
    warned_missing = False
    orphaned = parent_gone()
    while not stop.is_set() and sink.error is None:
        if orphaned():
            log.warning("the graph runner that started this recorder is gone: finishing the bag")
            break
        now = time.monotonic()
        if now >= next_discovery:
            rec.discover()
            next_discovery = now + period
            if rec.wanted and not warned_missing and now - t_start > 5.0 and rec.missing():
                log.warning(f"still waiting for topics {rec.missing()}")
                warned_missing = True
        executor.spin_once(timeout_sec=min(0.05, period))


def _finish_recording(rec: Recorder, sink: BagSink, log) -> int:
    """Take what the subscriptions still hold; the exit code (a write error is raised)."""
    rec.drain()
    if sink.error is not None:
        raise sink.error
    if rec.lost:
        log.error(f"{sum(rec.lost.values())} message(s) never reached the recorder (DDS reported them lost: "
                  f"{rec.lost}); the bag holds everything else")
        return LOST_EXIT_CODE
    return 0


def _close_bag(sink: BagSink, rec: Optional[Recorder], log, code: int) -> int:
    """Finalise the bag and print what it holds; the exit code (2 when finalising failed)."""
    sink.close()
    if sink.error is not None and code == 0:
        log.error(str(sink.error))
        code = 2
    summary = ", ".join(f"{t}: {n}" for t, n in sorted(sink.counts.items()))
    if sink.first_ns is not None and sink.last_ns > sink.first_ns:
        span = (sink.last_ns - sink.first_ns) / 1e9
        summary += f"; {span:.2f} s, {(sink.received - 1) / span:.0f} msgs/s"
    lost = sum(rec.lost.values()) if rec is not None else 0
    msg = (f"bag {sink.path}: {sink.written} messages written of {sink.received} received"
           f"{f', {sink.dropped} NOT written' if sink.dropped else ''}"
           f"{f', {lost} LOST before the recorder' if lost else ''} ({summary})")
    print(f"pcaif_bag recorder: {msg}", file=sys.stderr)
    return code


def _shutdown(executor, node: Node) -> None:
    try:
        if executor is not None:
            executor.shutdown()  # lets go of the subscriptions' handles before they are destroyed
        node.destroy_node()
        rclpy.try_shutdown()
    except Exception:
        pass


def run(args: Optional[list[str]] = None) -> int:
    stop = _stop_on_signals()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = Node("pcaif_bag_recorder", automatically_declare_parameters_from_overrides=False)
    log = node.get_logger()
    sink: Optional[BagSink] = None
    rec: Optional[Recorder] = None
    executor = None
    code = 0
    try:
        settings = _declare_settings(node)
        sink, rec = _open_bag(node, settings)
        executor = make_executor()
        executor.add_node(node)
        _record_until_stopped(executor, rec, sink, stop, float(settings.period), log)
        code = _finish_recording(rec, sink, log)
    except BagError as exc:  # RecorderError, UnknownTypeError of a requested topic
        log.error(str(exc))  # the node logger writes to stderr (and /rosout)
        code = 2
    except Exception as exc:  # still finalise what was written (finally), and say what happened
        log.error(f"recorder failed: {type(exc).__name__}: {exc}")
        code = 1
    finally:
        if sink is not None:
            code = _close_bag(sink, rec, log, code)
        _shutdown(executor, node)
    return code


def main(args: Optional[list[str]] = None) -> int:
    return run(sys.argv if args is None else args)


if __name__ == "__main__":
    sys.exit(main())
