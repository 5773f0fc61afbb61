"""The controller's per-episode tracking statistics, reported on episode/status when an episode's
last step is controlled: the tracking error (mean ‖eₜ‖ = mean ‖oᵐₜ − T(oᵛₜ)‖), the mean ‖eₜ‖²
and the fraction of steps on which intermittent control fired.

A step is counted for the episode its stamp belongs to. The begin of an episode and the inputs of
its steps come from different writers, so a step can be controlled before its episode's begin has
arrived: it is held, and counted when that begin comes."""

from __future__ import annotations

import math
from dataclasses import dataclass

from pcaif_ros.episodes import EpisodeInfo

__all__ = ["EpisodeTally", "EpisodeTracking"]


@dataclass
class EpisodeTally:
    """The sums over the steps of one episode controlled so far."""

    steps: int = 0
    error_norm: float = 0.0
    error_sq: float = 0.0
    active: int = 0

    def add(self, error_sq: float, active: bool) -> None:
        self.steps += 1
        self.error_norm += math.sqrt(error_sq)
        self.error_sq += error_sq
        self.active += int(active)

    def summary(self) -> dict[str, float]:
        """The episode's means (the fields of its summary report)."""
        n = max(self.steps, 1)
        return {"tracking_error": self.error_norm / n, "mean_error_sq": self.error_sq / n,
                "active_fraction": self.active / n}


class EpisodeTracking:
    """The tally of the current episode, and the steps held for an episode still to begin."""

    HELD_MAX = 10_000  # the steps held at most (an episode that never begins holds no more)

    def __init__(self) -> None:
        self.tally = EpisodeTally()
        self._held: list[tuple[int, float, bool]] = []

    @property
    def holding(self) -> bool:
        """Some controlled steps wait for their episode's begin."""
        return bool(self._held)

    def begin(self, info: EpisodeInfo) -> EpisodeTally | None:
        """Episode ``info`` begins: its tally starts from zero and counts its steps controlled
        before; the tally, if that completes the episode."""
        self.tally = EpisodeTally()
        held, self._held = self._held, []
        done = None
        for stamp, error_sq, active in held:
            done = self.account(info, stamp, error_sq, active) or done
        return done

    def account(self, info: EpisodeInfo | None, stamp: int, error_sq: float,
                active: bool) -> EpisodeTally | None:
        """Count the step at ``stamp`` (of episode ``info``, the latest begun); the tally when it
        was the episode's last step."""
        if info is None or stamp >= info.end_ns:
            self._held.append((stamp, error_sq, active))
            del self._held[:-self.HELD_MAX]
            return None
        if info.step_of(stamp) is None:
            return None
        self.tally.add(error_sq, active)
        return self.tally if self.tally.steps == info.steps else None
