"""The step topics the runner's client listens to, kept by exact stamp: a ``PointStamped`` as its
(x, y), a ``JointState`` as its positions, anything else as the message; an episode's rows come
out in step order with a count of what did not arrive."""

from __future__ import annotations

import importlib
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from rclpy.node import Node

from pcaif_ros import topics
from pcaif_ros.convert import stamp_ns
from pcaif_ros.qos import STEP_QOS

__all__ = ["StepSignals", "message_class"]

# a sample dropped by a full socket buffer is resent after the writer's next heartbeat (Fast DDS:
# every 3 s): the collection gives up only after this long without any progress
PATIENCE_S = 10.0


def message_class(type_: str) -> Any:
    """The rclpy message class of 'pkg/msg/Name'."""
    pkg, _, name = type_.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


class StepSignals:
    """Subscriptions on ``node`` to the step topics ``keys`` of the topic table."""

    def __init__(self, node: Node, keys: Sequence[str]) -> None:
        self.keys = tuple(keys)
        self._buf: dict[str, dict[int, Any]] = {k: {} for k in self.keys}
        for key in self.keys:
            t = topics.topic(key)
            node.create_subscription(message_class(t.type), t.name, self._collector(key, t.type), STEP_QOS)

    def _collector(self, key: str, type_: str) -> Callable[[Any], None]:
        buf = self._buf[key]
        if type_.endswith("PointStamped"):
            def cb(msg: Any) -> None:
                buf[stamp_ns(msg.header.stamp)] = np.array([msg.point.x, msg.point.y])
        elif type_.endswith("JointState"):
            def cb(msg: Any) -> None:
                buf[stamp_ns(msg.header.stamp)] = np.array(msg.position, dtype=np.float64)
        else:
            def cb(msg: Any) -> None:
                buf[stamp_ns(msg.header.stamp)] = msg
        return cb

    def clear(self) -> None:
        for buf in self._buf.values():
            buf.clear()

    def count(self, stamps: Sequence[int]) -> int:
        """How many of ``stamps`` have arrived, over every key."""
        return sum(1 for k in self.keys for s in stamps if s in self._buf[k])

    def wait(self, stamps: Sequence[int], spin: Callable[[], None]) -> None:
        """Spin (``spin()``) until every key has every one of ``stamps``, or nothing new arrived for
        :data:`PATIENCE_S` s: a loaded machine delivers late, not never."""
        have, deadline = -1, 0.0
        while True:
            now_have = self.count(stamps)
            if now_have == len(stamps) * len(self.keys):
                return
            if now_have > have:
                have, deadline = now_have, time.monotonic() + PATIENCE_S
            elif time.monotonic() > deadline:
                return
            spin()

    def rows(self, key: str, stamps: Sequence[int]) -> tuple[np.ndarray, int]:
        """(the rows of ``key`` at ``stamps`` that arrived, in step order; how many did not)."""
        rows = [self._buf[key][s] for s in stamps if s in self._buf[key]]
        return (np.array(rows) if rows else np.zeros((0,))), len(stamps) - len(rows)
