"""Position commands as a body behind ros2_control takes them (forward_position_controller/
commands: joint positions θ in rad, one value per joint, no header): each command offered is
either taken, clamped into the joint ranges (counted), or rejected (wrong length, NaN or
infinite; counted) and the body holds its last command. Before any command the body holds its
rest posture, θ = the joint offsets (m = 0)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pcaif_model.joint_map import JointMap

__all__ = ["CommandOutcome", "PositionCommands"]


@dataclass(frozen=True)
class CommandOutcome:
    """The set-point the body holds after a command (J,), how many of its values were clamped, and
    why it was rejected (None: taken)."""

    theta: np.ndarray
    clamped: int
    rejected: str | None


class PositionCommands:
    """The set-point a body holds, from the position commands it is offered (see the module)."""

    def __init__(self, joint_map: JointMap) -> None:
        self.joint_map = joint_map
        self.rejected = 0  # commands rejected so far
        self.clamped = 0  # values clamped into the joint ranges so far
        self.held = np.asarray(joint_map.offsets, dtype=np.float64)

    def reset(self) -> None:
        """Hold the rest posture again (a new episode); the counts go on."""
        self.held = np.asarray(self.joint_map.offsets, dtype=np.float64)

    def offer(self, values: Sequence[float]) -> CommandOutcome:
        theta = np.asarray(list(values), dtype=np.float64)
        n = self.joint_map.n_joints
        reason = None
        if theta.shape != (n,):
            reason = f"{theta.size} values for a body of {n} joints"
        elif not np.all(np.isfinite(theta)):
            reason = f"non-finite set-point {theta.tolist()}"
        if reason is not None:
            self.rejected += 1
            return CommandOutcome(self.held, 0, reason)
        theta, outside = self.joint_map.clamp(theta)
        self.clamped += outside
        self.held = theta
        return CommandOutcome(theta, outside, None)
