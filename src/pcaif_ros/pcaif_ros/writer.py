"""The nodes' writers: a message reaches the middleware only while some reader is matched."""

from __future__ import annotations

import time
from typing import Any, Protocol

from rclpy.publisher import Publisher

__all__ = ["HEARD_REFRESH_S", "Template", "Writer"]

HEARD_REFRESH_S = 0.1  # how long a writer trusts its last count of matched readers


class Template(Protocol):
    """What makes a step topic's message from its stamp and values (``pcaif_ros.convert``'s
    PointOut, VectorOut)."""

    def fill(self, stamp: Any, values: Any) -> Any: ...


class Writer:
    """A writer of one topic that hands a message to the middleware only while some reader is
    matched. With the graph's volatile QoS a message written with no matched reader reaches
    nobody, so skipping it loses nothing, and it saves the conversion and serialisation
    (25–30 µs of CPU for a small message here, ~120 µs for a 60-point Marker) of every per-step
    topic that no one listens to: every topic stays available to whoever subscribes.

    A per-step topic's writer (``trust_s`` = :data:`HEARD_REFRESH_S`) asks the middleware for the
    count of matched readers at most every 0.1 s (a few µs each time, for every writer of a node
    on every step otherwise) and again after :meth:`refresh`, which the nodes call at each
    episode's begin: a reader matched before an episode begins gets all of it, one that matches
    during an episode gets its messages from at most 0.1 s later, about as long as its discovery
    takes. An event topic's writer (``trust_s`` = 0: status, begin) asks every time."""

    __slots__ = ("pub", "_heard", "_until", "_trust_s")

    def __init__(self, pub: Publisher, trust_s: float = HEARD_REFRESH_S) -> None:
        self.pub = pub
        self._heard = False
        self._until = 0.0  # time.monotonic() until which _heard holds
        self._trust_s = trust_s

    @property
    def heard(self) -> bool:
        """Whether some reader is matched (as of at most ``trust_s`` ago)."""
        now = time.monotonic()
        if now >= self._until:
            self._heard = self.pub.get_subscription_count() > 0
            self._until = now + self._trust_s
        return self._heard

    def refresh(self) -> None:
        """Count the matched readers again before the next message."""
        self._until = 0.0

    def publish(self, msg: Any) -> None:
        if self.heard:
            self.pub.publish(msg)

    def send(self, out: Template, stamp: Any, values: Any) -> None:
        """Step ``stamp``'s ``values`` made into a message by ``out`` and published, while some
        reader is matched (made into nothing otherwise)."""
        if self.heard:
            self.pub.publish(out.fill(stamp, values))
