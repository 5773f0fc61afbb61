"""What the runner's client brings back from one episode (:class:`EpisodeResult`: the arm's done
report, the controller's summary, the signals it listened to by step, what was lost, the write
action's result), and what starts its episodes as goals of the write action
(:class:`EpisodeWriter`, which :class:`pcaif_graph.writer.LetterWriter` is)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from pcaif_interfaces.action import WriteLetter
from pcaif_ros.status import StatusMessage

__all__ = ["EpisodeResult", "EpisodeWriter"]


class EpisodeWriter(Protocol):
    """What starts the client's episodes as goals of the write action
    (:class:`pcaif_graph.writer.LetterWriter`): send one, poll for its result, wait for it."""

    def send(self, letter: str, index: int | None, steps: int, recognise: bool = False) -> None: ...

    def poll(self) -> WriteLetter.Result | None: ...

    def wait(self, timeout: float) -> WriteLetter.Result | None: ...


@dataclass
class EpisodeResult:
    episode: int
    letter: str
    ok: bool
    steps: int = 0
    wall_s: float = 0.0
    latency_us: list[float] = field(default_factory=list)
    reason: str = ""
    events: list[StatusMessage] = field(default_factory=list)
    signals: dict[str, np.ndarray] = field(default_factory=dict)  # key -> (T, k) arrays the client listened to
    lost: int = 0
    lost_by_topic: dict[str, int] = field(default_factory=dict)  # listened key -> messages that did not arrive
    summary: Mapping[str, Any] = field(default_factory=dict)  # the controller's episode summary
    result: WriteLetter.Result | None = None  # the write action's result when the episode was a goal

    def tracking_error(self) -> float | None:
        """Mean ‖eₜ‖ = mean ‖oᵐₜ − T(oᵛₜ)‖: how far the motor prediction is from the visual goal
        (the controller's summary; or from the listened error_sq stream)."""
        if "tracking_error" in self.summary:
            return float(self.summary["tracking_error"])
        e = self.signals.get("error_sq")
        return float(np.mean(np.sqrt(e[:, 0]))) if e is not None and len(e) else None

    def pen_error(self) -> float | None:
        """Mean ‖pen − T(oᵛₜ)‖: what the arm wrote against the goal."""
        pen, goal = self.signals.get("pen"), self.signals.get("goal")
        if pen is None or goal is None or len(pen) != len(goal) or not len(pen):
            return None
        return float(np.mean(np.linalg.norm(pen - goal, axis=1)))
