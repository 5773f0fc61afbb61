"""A timer that fires just after each step boundary of an episode on the wall clock (clock
realtime): the moments a network or the controller must look for a step past its deadline
(:meth:`pcaif_ros.scheduler.AwaitedSteps.due`, :meth:`~pcaif_ros.scheduler.JoinedSteps.due`).
A poll at a fixed rate would find a missed step up to a period late, and the next step's inputs
with it: one missed step would make the next late too. One timer runs to the first deadline
(step 1's stamp), then one of period dt from there."""

from __future__ import annotations

from collections.abc import Callable

from rclpy.timer import Timer

from pcaif_ros.episodes import EpisodeInfo
from pcaif_ros.node_base import GraphNode

__all__ = ["BoundaryTimer", "MARGIN_NS"]

MARGIN_NS = 200_000  # fire this long after each boundary (the deadline is passed, not just reached)


class BoundaryTimer:
    """Calls ``callback`` just after each boundary of the episode given to :meth:`start`."""

    def __init__(self, node: GraphNode, callback: Callable[[], None]) -> None:
        self.node, self.callback = node, callback
        self.timer: Timer | None = None
        self.period = 0.0

    def start(self, info: EpisodeInfo) -> None:
        """Fire after each deadline of ``info`` from step 1's stamp on (until :meth:`stop`)."""
        self.stop()
        self.period = info.dt_ns / 1e9
        delay = (info.stamp_of(1) + MARGIN_NS - self.node.wall_ns()) / 1e9
        self.timer = self.node.create_timer(max(delay, 1e-4), self._first)

    def _first(self) -> None:
        self.stop()
        self.timer = self.node.create_timer(self.period, self.callback)
        self.callback()

    def stop(self) -> None:
        if self.timer is not None:
            self.timer.cancel()
            self.node.destroy_timer(self.timer)
            self.timer = None
