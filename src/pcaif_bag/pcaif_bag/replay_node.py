"""The bag player's node: which of the bag's topics are replayed under which names
(``--topics``, ``--remap``), a publisher for each with the QoS its publisher offered, what was
published, and the wait for the subscribers a replay expects (:mod:`pcaif_bag.play_wait`)."""

from __future__ import annotations

import time

from rclpy.qos import QoSProfile, ReliabilityPolicy

from pcaif_bag.bag_qos import qos_from_rosbags
from pcaif_bag.bagio import Bag, BagMessage
from pcaif_bag.errors import BagError
from pcaif_bag.play_options import PlayOptions
from pcaif_bag.play_wait import (
    LOCKSTEP_WAIT,
    TIMED_WAIT,
    expected_readers,
    wait_for_readers,
)
from pcaif_bag.typesupport import msg_class
from pcaif_ros.process import RosProcess
from pcaif_ros.topics import BY_KEY, resolve

__all__ = ["ReplayNode", "resolve_name", "select_topics"]


def resolve_name(bag: Bag, name: str, namespace: str | None) -> str:
    if name in bag.topics or name.startswith("/"):
        return name
    if name in BY_KEY:
        name = BY_KEY[name].name
    ns = namespace if namespace is not None else (bag.namespaces() or ["/pcaif"])[0]
    return resolve(name, ns)


def select_topics(bag: Bag, opts: PlayOptions) -> dict[str, str]:
    """bag topic -> published name."""
    chosen = [resolve_name(bag, t, opts.namespace) for t in opts.topics] if opts.topics else list(bag.topics)
    missing = [t for t in chosen if t not in bag.topics]
    if missing:
        raise BagError(f"{bag.path}: no topic(s) {missing} in the bag; it has {sorted(bag.topics)}")
    remap: dict[str, str] = {}
    for r in opts.remap:
        src, sep, dst = r.partition(":=")
        if not sep or not src or not dst:
            raise BagError(f"--remap takes FROM:=TO, got {r!r}")
        src = resolve_name(bag, src, opts.namespace)
        if src not in bag.topics:
            raise BagError(f"{bag.path}: cannot remap {src}: no such topic in the bag")
        remap[src] = dst if dst.startswith("/") else "/" + dst
    return {t: remap.get(t, t) for t in chosen}


class ReplayNode:
    """The player's node: a publisher per replayed topic (with the QoS its recorder offered), the
    counts of what it published, and the wait for the subscribers a timed replay expects."""

    def __init__(self, bag: Bag, opts: PlayOptions, proc: RosProcess) -> None:
        self.bag = bag
        self.opts = opts
        self.mapping = select_topics(bag, opts)
        for t in self.mapping:
            msg_class(bag.topics[t])  # UnknownTypeError names the type
        self.proc = proc
        self.node = proc.node("pcaif_bag_player")
        self.log = self.node.get_logger()
        self.pubs = {}
        for src, dst in self.mapping.items():
            offered = bag.offered_qos(src)
            if offered:
                qos = qos_from_rosbags(offered[0], opts.qos_depth)
            else:
                qos = QoSProfile(depth=opts.qos_depth, reliability=ReliabilityPolicy.RELIABLE)
            self.pubs[src] = self.node.create_publisher(msg_class(bag.topics[src]), dst, qos)
        self.published = {t: 0 for t in self.mapping}
        self.waited = 0.0  # s spent waiting for subscribers
        given = opts.wait_subscribers
        self.timed_wait = TIMED_WAIT if given is None else given
        self.lockstep_wait = LOCKSTEP_WAIT if given is None else given
        self.lonely: list[str] = []  # expected subscribers that did not come

    def spin(self, seconds: float = 0.0) -> None:
        self.proc.spin_once(seconds)

    def wait_for_subscribers(self, timeout: float) -> None:
        """Wait for the subscribers a timed replay expects (:mod:`pcaif_bag.play_wait`)."""
        namespaces = [self.opts.live_namespace] if self.opts.live_namespace else (self.bag.namespaces() or ["/pcaif"])
        wait_for = {resolve_name(self.bag, t, self.opts.namespace) for t in self.opts.wait_for}
        wanted = [t for t, dst in self.mapping.items()
                  if expected_readers(dst, namespaces) or dst in wait_for or t in wait_for]
        t0 = time.monotonic()
        lonely = wait_for_readers(self.pubs, wanted, timeout, self.spin)
        self.waited = time.monotonic() - t0
        self.lonely = [self.mapping[t] for t in lonely]
        if self.lonely and not self.opts.quiet:
            self.log.warning(f"no subscriber after {timeout} s on {self.lonely}: publishing anyway")

    def publish(self, m: BagMessage, data: bytes | memoryview | None = None) -> None:

        self.pubs[m.topic].publish(bytes(m.data) if data is None else data)
        self.published[m.topic] += 1
