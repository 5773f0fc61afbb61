"""Replay of a bag into a running graph: ``pcaif bag play DIR`` (or the ``player`` executable).

Modes:

- timed (default): the original timing, scaled by ``--rate`` (2: twice as fast);
- ``--fast``: as fast as the publishers go (reliable QoS keeps every message);
- ``--step``: one group of messages (those sharing a log time) per line read on stdin;
- ``--lockstep``: the graph's clock drives the replay. The bag's episodes are replayed one after
  the other: its ``episode/start`` request is published, the live arm announces the episode
  (``episode/begin``) and ticks every step (``arm/disturbance``); at live step k the player
  publishes the messages recorded at step k of the recorded episode, with their header stamp
  set to the live step's stamp (the graph joins by exact stamp), then waits for the episode's
  ``done`` before the next one. This is how a recorded oᵛ stream stands in for the visual node,
  or a demonstration bag (``pcaif bag from-dataset``) teaches it.

Messages are published unchanged (raw CDR) with the QoS their publishers offered (reliability,
durability; the depth is raised to ``--qos-depth``). ``--topics`` selects topics (absolute
names, names relative to the bag's graph namespace, or keys of ``pcaif_ros.topics``),
``--remap FROM:=TO`` renames them.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from typing import Any

from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from pcaif_bag.bagio import Bag, BagMessage
from pcaif_bag.errors import BagError
from pcaif_bag.play_options import PlayOptions, add_arguments
from pcaif_bag.play_wait import (
    LOCKSTEP_WAIT,
    TIMED_WAIT,
    expected_readers,
    summary_line,
    wait_for_readers,
)
from pcaif_bag.recorded_episodes import recorded_episodes, restamp
from pcaif_bag.typesupport import NS_PER_S, has_header, msg_class, qos_from_rosbags
from pcaif_ros.process import RosProcess, flush_publishers
from pcaif_ros.status import StatusError, StatusEvent, StatusMessage
from pcaif_ros.topics import BY_KEY, resolve, topic

__all__ = ["PlayOptions", "play", "select_topics", "add_arguments", "run_cli", "main"]


def _resolve_name(bag: Bag, name: str, namespace: str | None) -> str:
    if name in bag.topics or name.startswith("/"):
        return name
    if name in BY_KEY:
        name = BY_KEY[name].name
    ns = namespace if namespace is not None else (bag.namespaces() or ["/pcaif"])[0]
    return resolve(name, ns)


def select_topics(bag: Bag, opts: PlayOptions) -> dict[str, str]:
    """bag topic -> published name."""
    chosen = [_resolve_name(bag, t, opts.namespace) for t in opts.topics] if opts.topics else list(bag.topics)
    missing = [t for t in chosen if t not in bag.topics]
    if missing:
        raise BagError(f"{bag.path}: no topic(s) {missing} in the bag; it has {sorted(bag.topics)}")
    remap: dict[str, str] = {}
    for r in opts.remap:
        src, sep, dst = r.partition(":=")
        if not sep or not src or not dst:
            raise BagError(f"--remap takes FROM:=TO, got {r!r}")
        src = _resolve_name(bag, src, opts.namespace)
        if src not in bag.topics:
            raise BagError(f"{bag.path}: cannot remap {src}: no such topic in the bag")
        remap[src] = dst if dst.startswith("/") else "/" + dst
    return {t: remap.get(t, t) for t in chosen}


class _Player:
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
        wait_for = {_resolve_name(self.bag, t, self.opts.namespace) for t in self.opts.wait_for}
        wanted = [t for t, dst in self.mapping.items()
                  if expected_readers(dst, namespaces) or dst in wait_for or t in wait_for]
        t0 = time.monotonic()
        lonely = wait_for_readers(self.pubs, wanted, timeout, self.spin)
        self.waited = time.monotonic() - t0
        self.lonely = [self.mapping[t] for t in lonely]
        if self.lonely and not self.opts.quiet:
            self.log.warning(f"no subscriber after {timeout} s on {self.lonely}: publishing anyway")

    def publish(self, m: BagMessage, data=None) -> None:
        self.pubs[m.topic].publish(bytes(m.data) if data is None else data)
        self.published[m.topic] += 1

    # -- timed, fast, step -------------------------------------------------------------------------
    def play_timed(self) -> None:
        rate = float("inf") if self.opts.fast else float(self.opts.rate)
        t0_wall = None
        t0_bag = None
        group_time = None
        for m in self.bag.messages(list(self.mapping)):
            if self.opts.step:
                if m.timestamp != group_time:
                    group_time = m.timestamp
                    line = sys.stdin.readline()
                    if not line:  # end of input: stop
                        return
            elif rate != float("inf"):
                if t0_wall is None or t0_bag is None:
                    t0_wall, t0_bag = time.monotonic(), m.timestamp
                due = t0_wall + (m.timestamp - t0_bag) / NS_PER_S / rate
                while True:
                    wait = due - time.monotonic()
                    if wait <= 0:
                        break
                    self.spin(min(wait, 0.05))
            self.publish(m)

    # -- lockstep ------------------------------------------------------------------------------------
    def play_lockstep(self) -> None:
        bag, ns = self.bag, self.opts.namespace
        start_topic = bag.graph_topic("start", ns, required=False)
        live_ns = self.opts.live_namespace or (bag.namespaces() or ["/pcaif"])[0]
        if start_topic is None or start_topic not in self.mapping:
            raise BagError(f"{bag.path}: lockstep replay needs the episode/start topic among the replayed topics")
        stepped = {t for t in self.mapping if t != start_topic and has_header(bag.topics[t])}
        others = set(self.mapping) - stepped - {start_topic}
        if others:
            raise BagError(f"lockstep replay publishes per-step stamped topics and episode/start only; "
                           f"not {sorted(others)}")
        # the bag's episodes and, per episode, the distinct stamps of its steps
        recorded = recorded_episodes(bag, start_topic, stepped, self.opts.namespace, self.log.warning)
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
        events: list = []

        def on(kind: str, value: Callable[[Any], object]) -> Callable[[Any], None]:
            return lambda msg: events.append((kind, value(msg)))

        listeners = [
            self.node.create_subscription(String, resolve(topic("begin").name, live_ns),
                                          on("begin", lambda msg: msg.data), qos),
            self.node.create_subscription(JointState, resolve(topic("p").name, live_ns),
                                          on("tick", lambda msg: msg.header.stamp.sec * NS_PER_S
                                             + msg.header.stamp.nanosec), qos),
            self.node.create_subscription(String, resolve(topic("status").name, live_ns),
                                          on("status", lambda msg: msg.data), qos),
        ]
        # the live graph is there when the arm's begin / tick / status publishers matched ours and
        # every replayed topic has a subscriber (endpoint matching: volatile messages sent before it
        # would be lost)
        deadline = time.monotonic() + max(self.lockstep_wait, 0.0)
        while True:
            heard = all(s.get_publisher_count() > 0 for s in listeners)
            ready = all(p.get_subscription_count() > 0 for p in self.pubs.values())
            if (heard and ready) or time.monotonic() > deadline:
                break
            self.spin(0.02)
        if not heard:
            raise BagError(f"lockstep replay of {bag.path}: no arm_sim in {live_ns} after "
                           f"{self.lockstep_wait} s (its episode/begin, arm/disturbance and "
                           f"episode/status drive the replay)")
        self.spin(0.2)  # the other side of each match
        lonely = [self.mapping[t] for t, p in self.pubs.items() if p.get_subscription_count() == 0]
        if lonely:
            raise BagError(f"lockstep replay of {bag.path}: nobody subscribes to {lonely} after "
                           f"{self.lockstep_wait} s")
        self.aborted: list[str] = []
        for ep in recorded:
            need = self._reporting_nodes(live_ns)  # the episode is over when these reported "done"
            self.publish(ep.start)
            begin = json.loads(self._wait(events, "begin", f"the graph did not begin the episode {ep.label!r}")[1])
            episode, stamp0, dt = int(begin["episode"]), int(begin["stamp0_ns"]), int(begin["dt_ns"])
            steps = ep.steps
            done: set[str] = set()
            aborted = None
            ran = 0
            while aborted is None and not need <= done:
                ev = self._wait(events, ("tick", "status"),
                                f"the graph stopped after step {ran} of episode {ep.label!r}")
                if ev[0] == "status":
                    st = self._status(ev[1])
                    if st is None or st.episode != episode:
                        continue
                    if st.event is StatusEvent.DONE and st.node in need:
                        done.add(st.node)
                    elif st.event is StatusEvent.ABORTED and st.node == "arm_sim":
                        aborted = st["reason"]
                    continue
                stamp = ev[1]
                k, r = divmod(stamp - stamp0, dt)
                if r or k < 0:
                    continue  # not a step of this episode
                for m in steps[k] if k < len(steps) else []:
                    data = m.data if self.opts.keep_stamps else restamp(m.data, stamp)
                    self.publish(m, data)
                ran = k + 1
            if aborted is not None:
                self.aborted.append(ep.label)
                self.log.error(f"episode {ep.label!r} aborted by the graph: {aborted}")
            elif ran != len(steps):
                self.log.warning(f"episode {ep.label!r}: the graph ran {ran} steps, the bag has {len(steps)}")
        if self.aborted:
            raise BagError(f"the graph aborted episode(s) {self.aborted} during the replay of {bag.path}")

    def _reporting_nodes(self, live_ns: str) -> set[str]:
        """The nodes whose ``done`` ends an episode: the arm, and the PC-RNN nodes that are running,
        recognised by their publishers of visual/error and motor/error (endpoint discovery; node
        names arrive later and are "_NODE_NAME_UNKNOWN_" until then)."""
        need = {"arm_sim"}
        for node, key in (("visual_pcrnn", "eps_v"), ("motor_pcrnn", "eps_m")):
            if self.node.count_publishers(resolve(topic(key).name, live_ns)) > 0:
                need.add(node)
        return need

    @staticmethod
    def _status(text: str) -> StatusMessage | None:
        """A ``done`` or ``aborted`` event; None for any other, malformed ones included."""
        try:
            ev = StatusMessage.from_json(text)
        except StatusError:
            return None
        return ev if ev.event in (StatusEvent.DONE, StatusEvent.ABORTED) else None

    def _wait(self, events: list, kinds, what: str):
        """The first event of one of ``kinds`` (removed from ``events``; others stay)."""
        kinds = (kinds,) if isinstance(kinds, str) else kinds
        deadline = time.monotonic() + self.opts.step_timeout
        while True:
            for i, ev in enumerate(events):
                if ev[0] in kinds:
                    del events[i]
                    return ev
            if time.monotonic() > deadline:
                raise BagError(f"lockstep replay of {self.bag.path}: {what} within {self.opts.step_timeout} s")
            self.spin(0.01)


def play(path: str, opts: PlayOptions, args: list[str] | None = None, report: dict | None = None) -> dict:
    """Replay the bag; returns {topic: messages published}. Its own rclpy process
    (:mod:`pcaif_ros.process`; Ctrl-C stays the command's KeyboardInterrupt); at the end every
    reliable subscriber gets everything (at most 5 s). ``report`` (if given) gets the seconds
    waited for subscribers (``waited``) and the expected topics nobody subscribed to (``lonely``)."""
    with RosProcess(args, signals="rclpy") as proc, Bag(path) as bag:
        p = _Player(bag, opts, proc)
        if not opts.lockstep:
            p.wait_for_subscribers(p.timed_wait)
            p.play_timed()
        else:
            p.play_lockstep()
        flush_publishers(p.node, 5.0)
        if report is not None:
            report.update(waited=p.waited, lonely=p.lonely)
        return {p.mapping[t]: n for t, n in p.published.items()}


def run_cli(args) -> int:
    if not (args.rate > 0):
        raise BagError(f"--rate must be > 0, got {args.rate}")
    t0 = time.monotonic()
    report: dict = {}
    counts = play(args.bag, PlayOptions.from_args(args), report=report)
    total = sum(counts.values())
    if args.json:
        print(json.dumps({"published": counts, "messages": total}))
    else:
        print(summary_line(args.bag, counts, time.monotonic() - t0, report.get("waited", 0.0), report.get("lonely")))
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="player", description=__doc__.split("\n")[0])
    add_arguments(ap)
    argv = sys.argv[1:] if argv is None else argv
    if "--ros-args" in argv:
        argv = argv[: argv.index("--ros-args")]
    args = ap.parse_args(argv)
    try:
        return run_cli(args)
    except BagError as exc:
        print(f"player: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
