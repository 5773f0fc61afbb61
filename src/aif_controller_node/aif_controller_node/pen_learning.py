"""The controller's learned forward model f̂, adapting online from the pen the arm reports.

Per step t the controller sends m*ₜ (stamp sₜ) and the arm answers with arm/pen yₜ = f(m*ₜ) at
the same stamp; f̂ then takes one SGD step on ½‖f̂(m*ₜ) − yₜ‖², exactly as ``EpisodeRunner`` does
with its ``forward_learner``. So that step t + 1 is controlled with the f̂ that has learned
from step t (as in-process), a step whose inputs are joined before the pen of the previous step
arrived is held until it does (the arm publishes the tick pₜ₊₁ before yₜ).
"""

from __future__ import annotations

import time
from typing import Any, Optional

import numpy as np

from pcaif_core.forward_model import LearnedForwardModel

__all__ = ["PenLearning"]


class PenLearning:
    """The commands sent, the pen awaited and the step held back until it comes."""

    def __init__(self, model: LearnedForwardModel) -> None:
        self.model = model
        self.sent: dict[int, np.ndarray] = {}  # stamp -> m* sent with it (the last few)
        self.awaiting: Optional[int] = None  # stamp of the step whose pen f̂ has not learned from yet
        self.held: Optional[tuple[Any, dict[str, np.ndarray]]] = None  # (stamp msg, joined inputs)
        self.held_since = 0.0
        self.learned = 0

    def sent_command(self, stamp: int, m_star: np.ndarray) -> None:
        self.sent[stamp] = np.array(m_star, dtype=np.float64)
        for old in sorted(self.sent)[:-8]:
            del self.sent[old]
        self.awaiting = stamp

    def must_wait(self) -> bool:
        """Whether a step has to wait for the pen of the previous one."""
        return self.awaiting is not None

    def hold(self, stamp: Any, inputs: dict[str, np.ndarray]) -> None:
        self.held = (stamp, inputs)
        self.held_since = time.monotonic()

    def observe(self, stamp: int, pen: np.ndarray) -> Optional[tuple[Any, dict[str, np.ndarray]]]:
        """Learn from the pen of step ``stamp``; returns the step held back for it, if any.
        Raises KeyError for a stamp this controller sent no command with."""
        u = self.sent.pop(stamp)
        self.model.learn(u[None, :], pen[None, :])
        self.learned += 1
        if self.awaiting is not None and stamp >= self.awaiting:
            self.awaiting = None
        held, self.held = self.held, None
        return held

    def give_up(self) -> Optional[tuple[Any, dict[str, np.ndarray]]]:
        """The pen did not come (an aborted episode): stop waiting; returns the held step."""
        self.awaiting = None
        held, self.held = self.held, None
        return held
