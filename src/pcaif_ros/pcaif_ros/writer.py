"""The nodes' writers: a message reaches the middleware only while some reader is matched."""

from __future__ import annotations

import time
from typing import Any

from rclpy.publisher import Publisher

__all__ = ["HEARD_REFRESH_S", "Writer"]

HEARD_REFRESH_S = 0.1  # how long a writer trusts its last count of matched readers


class Writer:
    """A writer of one topic that hands a message to the middleware only while some reader is
    matched. With the graph's volatile QoS a message written with no matched reader reaches
    nobody, so skipping it loses nothing, and it saves the conversion and serialisation
    (25–30 µs of CPU for a small message here, ~120 µs for a 60-point Marker) of every per-step
    topic that no one listens to: every topic stays available to whoever subscribes.

    The count of matched readers is asked of the middleware at most every
    :data:`HEARD_REFRESH_S` (a few µs each time, for every writer of a node on every step
    otherwise) and again after :meth:`refresh`, which the nodes call at each episode's begin: a
    reader matched before an episode begins gets all of it, one that matches during an episode
    gets its messages from at most 0.1 s later, about as long as its discovery takes."""

    __slots__ = ("pub", "_heard", "_until")

    def __init__(self, pub: Publisher) -> None:
        self.pub = pub
        self._heard = False
        self._until = 0.0  # time.monotonic() until which _heard holds

    @property
    def heard(self) -> bool:
        """Whether some reader is matched (as of at most :data:`HEARD_REFRESH_S` ago)."""
        now = time.monotonic()
        if now >= self._until:
            self._heard = self.pub.get_subscription_count() > 0
            self._until = now + HEARD_REFRESH_S
        return self._heard

    def refresh(self) -> None:
        """Count the matched readers again before the next message."""
        self._until = 0.0

    def publish(self, msg: Any) -> None:
        if self.heard:
            self.pub.publish(msg)
