"""Topic discovery and raw subscriptions of one rclpy node, feeding a :class:`~pcaif_bag.bag_sink.BagSink`:
what the recorder node (:mod:`pcaif_bag.recorder`) records and how (the subscription's QoS taken
from the publishers', the serialized bytes written unchanged, message-lost events counted)."""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from typing import Any, cast

from rclpy.event_handler import SubscriptionEventCallbacks, UnsupportedEventTypeError
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.subscription import Subscription
from rclpy.topic_endpoint_info import TopicEndpointInfo

from pcaif_bag.bag_qos import qos_to_rosbags
from pcaif_bag.bag_sink import BagSink
from pcaif_bag.errors import RecorderError, UnknownTypeError
from pcaif_bag.typesupport import has_header, header_stamp_ns, msg_class

__all__ = ["Recorder", "DEFAULT_EXCLUDE"]

DEFAULT_EXCLUDE = r"^/(rosout|parameter_events)$"


class Recorder:
    """Discovery and raw subscriptions of one rclpy node, feeding a :class:`BagSink`."""

    def __init__(self, node: Node, sink: BagSink, topics: Sequence[str] = (), regex: str = "", exclude: str = DEFAULT_EXCLUDE,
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
        self.subs: dict[str, tuple[Subscription, int, str, Any, bool]] = {}  # topic -> (subscription, key, msgtype, class, header stamps)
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

    def _subscribe(self, topic: str, msgtype: str, infos: list[TopicEndpointInfo]) -> None:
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

        def on_message(data: bytes, info: dict[str, int]) -> None:
            put(key, header_stamp_ns(data) if use_header else info["received_timestamp"], data)

        # rclpy calls a two-parameter callback with the message info (Subscription.CallbackType
        # .WithMessageInfo); its annotation names only the one-parameter form
        callback = cast(Callable[[bytes], None], on_message)

        def on_lost(info: Any) -> None:  # DDS knows a sample will never come (the writer no longer has it)
            if not reliable:  # best effort: gaps are what the publisher chose
                self.log.warning(f"{topic} (best effort): {info.total_count_change} message(s) lost",
                                 throttle_duration_sec=5.0)
                return
            self.lost[topic] = self.lost.get(topic, 0) + int(info.total_count_change)
            self.log.error(f"{topic}: {info.total_count_change} message(s) lost before reaching the recorder "
                           f"({self.lost[topic]} so far): the bag misses them")

        def on_incompatible(info: Any) -> None:
            self.log.warning(f"{topic}: a publisher offers a QoS incompatible with the recorder's "
                             f"(policy {info.last_policy_kind}); its messages are not recorded")

        events = SubscriptionEventCallbacks(message_lost=on_lost, incompatible_qos=on_incompatible,
                                            use_default_callbacks=False)
        try:
            sub = self.node.create_subscription(cls, topic, callback, qos, raw=True, event_callbacks=events)
        except UnsupportedEventTypeError:  # an RMW without message-lost events: record without them
            self.log.warning(f"{topic}: this RMW does not report lost messages; recording without that check")
            events = SubscriptionEventCallbacks(incompatible_qos=on_incompatible, use_default_callbacks=False)
            sub = self.node.create_subscription(cls, topic, callback, qos, raw=True, event_callbacks=events)
        self.subs[topic] = (sub, key, msgtype, cls, use_header)
        self.log.info(f"recording {topic} [{msgtype}] ({len(infos)} publisher(s), "
                      f"{'reliable' if reliable else 'best effort'}{', transient local' if latched else ''})")

    def publishers_left(self) -> bool:
        """Does any recorded topic still have a publisher?"""
        return any(self.node.count_publishers(topic) for topic in self.subs)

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
