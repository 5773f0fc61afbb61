"""Lockstep replay (``pcaif bag play --lockstep``): the graph's clock drives it. The bag's episodes
are replayed one after the other: its ``episode/start`` request is published, the live arm
announces the episode (``episode/begin``) and ticks every step (``arm/disturbance``); at live step k
the player publishes the messages recorded at step k of the recorded episode, with their header
stamp set to the live step's stamp (the graph joins by exact stamp), then waits for the episode's
``done`` before the next one."""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from typing import Any

from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from pcaif_bag.errors import BagError
from pcaif_bag.recorded_episodes import recorded_episodes, restamp
from pcaif_bag.replay_node import ReplayNode
from pcaif_bag.typesupport import NS_PER_S, has_header
from pcaif_ros.status import StatusError, StatusEvent, StatusMessage
from pcaif_ros.topics import resolve, topic

__all__ = ["play_lockstep"]


def play_lockstep(replay: ReplayNode) -> None:
    """Replay the bag's episodes one after the other, driven by the live graph's clock (the
    module's docstring); BagError naming the episode the graph aborted or stopped in."""
    bag, ns = replay.bag, replay.opts.namespace
    start_topic = bag.graph_topic("start", ns, required=False)
    live_ns = replay.opts.live_namespace or (bag.namespaces() or ["/pcaif"])[0]
    if start_topic is None or start_topic not in replay.mapping:
        raise BagError(f"{bag.path}: lockstep replay needs the episode/start topic among the replayed topics")
    stepped = {t for t in replay.mapping if t != start_topic and has_header(bag.topics[t])}
    others = set(replay.mapping) - stepped - {start_topic}
    if others:
        raise BagError(f"lockstep replay publishes per-step stamped topics and episode/start only; "
                       f"not {sorted(others)}")
    # the bag's episodes and, per episode, the distinct stamps of its steps
    recorded = recorded_episodes(bag, start_topic, stepped, replay.opts.namespace, replay.log.warning)
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
    events: list[tuple[str, Any]] = []

    def on(kind: str, value: Callable[[Any], object]) -> Callable[[Any], None]:
        return lambda msg: events.append((kind, value(msg)))

    listeners = [
        replay.node.create_subscription(String, resolve(topic("begin").name, live_ns),
                                      on("begin", lambda msg: msg.data), qos),
        replay.node.create_subscription(JointState, resolve(topic("p").name, live_ns),
                                      on("tick", lambda msg: msg.header.stamp.sec * NS_PER_S
                                         + msg.header.stamp.nanosec), qos),
        replay.node.create_subscription(String, resolve(topic("status").name, live_ns),
                                      on("status", lambda msg: msg.data), qos),
    ]
    # the live graph is there when the arm's begin / tick / status publishers matched ours and
    # every replayed topic has a subscriber (endpoint matching: volatile messages sent before it
    # would be lost)
    deadline = time.monotonic() + max(replay.lockstep_wait, 0.0)
    while True:
        heard = all(s.get_publisher_count() > 0 for s in listeners)
        ready = all(p.get_subscription_count() > 0 for p in replay.pubs.values())
        if (heard and ready) or time.monotonic() > deadline:
            break
        replay.spin(0.02)
    if not heard:
        raise BagError(f"lockstep replay of {bag.path}: no arm_sim in {live_ns} after "
                       f"{replay.lockstep_wait} s (its episode/begin, arm/disturbance and "
                       f"episode/status drive the replay)")
    replay.spin(0.2)  # the other side of each match
    lonely = [replay.mapping[t] for t, p in replay.pubs.items() if p.get_subscription_count() == 0]
    if lonely:
        raise BagError(f"lockstep replay of {bag.path}: nobody subscribes to {lonely} after "
                       f"{replay.lockstep_wait} s")
    aborted_episodes: list[str] = []
    for ep in recorded:
        need = _reporting_nodes(replay, live_ns)  # the episode is over when these reported "done"
        replay.publish(ep.start)
        begin = json.loads(_wait(replay, events, "begin", f"the graph did not begin the episode {ep.label!r}")[1])
        episode, stamp0, dt = int(begin["episode"]), int(begin["stamp0_ns"]), int(begin["dt_ns"])
        steps = ep.steps
        done: set[str] = set()
        aborted = None
        ran = 0
        while aborted is None and not need <= done:
            ev = _wait(replay, events, ("tick", "status"),
                            f"the graph stopped after step {ran} of episode {ep.label!r}")
            if ev[0] == "status":
                st = _status(ev[1])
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
                data = m.data if replay.opts.keep_stamps else restamp(m.data, stamp)
                replay.publish(m, data)
            ran = k + 1
        if aborted is not None:
            aborted_episodes.append(ep.label)
            replay.log.error(f"episode {ep.label!r} aborted by the graph: {aborted}")
        elif ran != len(steps):
            replay.log.warning(f"episode {ep.label!r}: the graph ran {ran} steps, the bag has {len(steps)}")
    if aborted_episodes:
        raise BagError(f"the graph aborted episode(s) {aborted_episodes} during the replay of {bag.path}")


def _reporting_nodes(replay: ReplayNode, live_ns: str) -> set[str]:
    """The nodes whose ``done`` ends an episode: the arm, and the PC-RNN nodes that are running,
    recognised by their publishers of visual/error and motor/error (endpoint discovery; node
    names arrive later and are "_NODE_NAME_UNKNOWN_" until then)."""
    need = {"arm_sim"}
    for node, key in (("visual_pcrnn", "eps_v"), ("motor_pcrnn", "eps_m")):
        if replay.node.count_publishers(resolve(topic(key).name, live_ns)) > 0:
            need.add(node)
    return need


def _status(text: str) -> StatusMessage | None:
    """A ``done`` or ``aborted`` event; None for any other, malformed ones included."""
    try:
        ev = StatusMessage.from_json(text)
    except StatusError:
        return None
    return ev if ev.event in (StatusEvent.DONE, StatusEvent.ABORTED) else None


def _wait(replay: ReplayNode, events: list[tuple[str, Any]], kinds: str | tuple[str, ...], what: str) -> tuple[str, Any]:

    """The first event of one of ``kinds`` (removed from ``events``; others stay)."""
    kinds = (kinds,) if isinstance(kinds, str) else kinds
    deadline = time.monotonic() + replay.opts.step_timeout
    while True:
        for i, ev in enumerate(events):
            if ev[0] in kinds:
                del events[i]
                return ev
        if time.monotonic() > deadline:
            raise BagError(f"lockstep replay of {replay.bag.path}: {what} within {replay.opts.step_timeout} s")
        replay.spin(0.01)
