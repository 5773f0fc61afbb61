"""The joint map: from the motor network's command m to joint angles θ and back, the one place
this conversion lives.

    θⱼ = offsetⱼ + s·tanh(mⱼ),        mⱼ = artanh((θⱼ − offsetⱼ)/s)

so every joint's range is [offsetⱼ − s, offsetⱼ + s]: the motor command is squashed into a bounded
joint range. The arm's kinematics (:mod:`pcaif_model.arm`), every body (:mod:`pcaif_model.body`)
and the nodes convert through it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np

from pcaif_model.validation import check_array, check_finite_scalar

__all__ = ["JointMap", "default_joint_names"]

# the 3-DoF arm's joints; more links: joint4, joint5, … (pcaif_ros.topics.JOINT_NAMES spells the same)
_THREE = ("shoulder", "elbow", "wrist")


def default_joint_names(n: int) -> tuple[str, ...]:
    """The joint names of an arm of ``n`` joints (shoulder, elbow, wrist for three)."""
    return _THREE if n == len(_THREE) else tuple(f"joint{i + 1}" for i in range(n))


@dataclass(frozen=True)
class JointMap:
    """offsets: offsetⱼ (rad); scale: s (rad), the half-width of every joint's range."""

    offsets: tuple[float, ...]
    scale: float

    def __post_init__(self) -> None:
        offsets = tuple(float(v) for v in self.offsets)
        if not offsets:
            raise ValueError("a joint map needs at least one joint")
        check_array("joint_offsets", offsets)
        object.__setattr__(self, "offsets", offsets)
        scale = check_finite_scalar("joint_scale", self.scale)
        if scale <= 0:
            raise ValueError(f"joint_scale must be > 0, got {scale}")
        object.__setattr__(self, "_offsets", np.asarray(offsets))

    @property
    def n_joints(self) -> int:
        return len(self.offsets)

    @property
    def lower(self) -> np.ndarray:
        """The lower end of every joint's range (J,)."""
        return cast(np.ndarray, self._offsets - self.scale)  # type: ignore[attr-defined]

    @property
    def upper(self) -> np.ndarray:
        """The upper end of every joint's range (J,)."""
        return cast(np.ndarray, self._offsets + self.scale)  # type: ignore[attr-defined]

    def to_theta(self, m: np.ndarray) -> np.ndarray:
        """θ = offset + s·tanh(m), for commands m (..., J)."""
        return cast(np.ndarray, self._offsets + self.scale * np.tanh(m))  # type: ignore[attr-defined]

    def dtheta_dm(self, m: np.ndarray) -> np.ndarray:
        """∂θ/∂m = s·(1 − tanh² m), elementwise (..., J)."""
        return cast(np.ndarray, self.scale * (1.0 - np.tanh(m) ** 2))

    def to_m(self, theta: np.ndarray) -> np.ndarray:
        """m = artanh((θ − offset)/s); θ at or beyond a range's end maps to the command of the end
        minus 1e-12 of its range (finite: |m| ≤ 14.2)."""
        u = (np.asarray(theta, dtype=float) - self._offsets) / self.scale  # type: ignore[attr-defined]
        return cast(np.ndarray, np.arctanh(np.clip(u, -1.0 + 1e-12, 1.0 - 1e-12)))

    def clamp(self, theta: np.ndarray) -> tuple[np.ndarray, int]:
        """θ clamped into the joint ranges and how many values were outside them."""
        lo, hi = self.lower, self.upper
        outside = int(np.count_nonzero((theta < lo) | (theta > hi)))
        return (np.clip(theta, lo, hi) if outside else theta), outside
