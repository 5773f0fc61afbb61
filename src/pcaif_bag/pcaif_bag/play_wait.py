"""Whom a timed replay waits for before its first message: only the subscribers it expects.

A topic of the graph's table (``pcaif_ros.topics``) whose subscribers include graph nodes (e.g.
``visual/prediction`` → aif_controller) is waited for until one has matched, at most
``--wait-subscribers`` seconds (:data:`TIMED_WAIT`, 2 s; in lockstep the graph's arm is waited for
:data:`LOCKSTEP_WAIT`, 10 s); so is every topic named with ``--wait-for`` (a recorder of the
replay, say). Any other topic is published at once, as ``ros2 bag play`` does: nobody is known to
want it (a bag of 1 s played into nothing took 14.7 s when every topic was waited for 10 s)."""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence

from rclpy.publisher import Publisher

from pcaif_ros.topics import TOPICS, resolve

__all__ = ["TIMED_WAIT", "LOCKSTEP_WAIT", "GRAPH_NODES", "expected_readers", "wait_for_readers", "summary_line"]

TIMED_WAIT = 2.0
LOCKSTEP_WAIT = 10.0
GRAPH_NODES = ("visual_pcrnn", "motor_pcrnn", "aif_controller", "arm_sim")


def expected_readers(name: str, namespaces: Sequence[str]) -> tuple[str, ...]:
    """The graph nodes the topic table names as subscribers of ``name`` (published under one of
    ``namespaces``); () for a topic outside the table or read by observers only."""
    for t in TOPICS:
        if any(resolve(t.name, ns) == name for ns in namespaces):
            return tuple(s for s in t.subscribers if s in GRAPH_NODES)
    return ()


def wait_for_readers(pubs: Mapping[str, Publisher], wanted: Sequence[str], timeout: float, spin: Callable[[float], None]) -> list[str]:
    """Spin until every publisher of ``wanted`` (names of ``pubs``) has matched a subscriber, at
    most ``timeout`` s; the names still without one."""
    deadline = time.monotonic() + max(timeout, 0.0)
    while True:
        lonely = [n for n in wanted if pubs[n].get_subscription_count() == 0]
        if not lonely or time.monotonic() >= deadline:
            return lonely
        spin(0.02)


def summary_line(path: str, counts: dict[str, int], seconds: float, waited: float,
                 lonely: Sequence[str] | None = None) -> str:
    """One line: what was played, from where, how long it took (and the wait for subscribers)."""
    total = sum(counts.values())
    line = (f"pcaif bag play: {total} message{'s' * (total != 1)} on {len(counts)} topic{'s' * (len(counts) != 1)} "
            f"from {path} in {seconds:.1f} s")
    if waited >= 0.05:
        line += f" (of which {waited:.1f} s waiting for subscribers)"
    if lonely:
        line += f"; nobody subscribed to {', '.join(lonely)}"
    return line
