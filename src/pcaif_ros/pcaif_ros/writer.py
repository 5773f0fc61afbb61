"""The nodes' writers: a message reaches the middleware only while some reader is matched."""

from __future__ import annotations

from typing import Any

from rclpy.publisher import Publisher

__all__ = ["Writer"]


class Writer:
    """A writer of one topic that hands a message to the middleware only while some reader is
    matched. With the graph's volatile QoS a message written with no matched reader reaches
    nobody, so skipping it loses nothing, and it saves the conversion and serialisation
    (25–30 µs of CPU for a small message here, ~120 µs for a 60-point Marker) of every per-step
    topic that no one listens to: every topic stays available to whoever subscribes."""

    __slots__ = ("pub",)

    def __init__(self, pub: Publisher) -> None:
        self.pub = pub

    @property
    def heard(self) -> bool:
        """Whether some reader is matched now (~1 µs)."""
        return self.pub.get_subscription_count() > 0

    def publish(self, msg: Any) -> None:
        if self.pub.get_subscription_count() > 0:
            self.pub.publish(msg)
