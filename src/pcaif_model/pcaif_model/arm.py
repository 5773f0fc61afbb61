"""Planar serial arm: the forward model f of the paper, batched forward kinematics and Jacobian.

Joint j's angle is θⱼ = offsetⱼ + s·tanh(mⱼ) (s = π/4 by default: the motor command m is squashed
into a bounded joint range; the conversion is the arm's :class:`~pcaif_model.joint_map.JointMap`),
and angles accumulate along the chain: φⱼ = θ₀ + … + θⱼ. The pen is

    f(m) = base + Σⱼ Lⱼ·(cos φⱼ, sin φⱼ).

Defaults follow the authors' notebook: links (6, 4, 2), base (−6, −6), offsets (0, π/2, 0), so that
f(0) = (0, 0), where every letter starts. (The paper's text gives the base as (−6, 6).)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal, overload

import numpy as np

from pcaif_model.joint_map import JointMap
from pcaif_model.parameters import parameter
from pcaif_model.validation import check_array, check_finite_scalar

__all__ = ["ArmConfig", "Arm"]


@dataclass(frozen=True)
class ArmConfig:
    """Geometry of the arm; any number of links."""

    link_lengths: tuple[float, ...] = parameter((6.0, 4.0, 2.0), "arm link lengths (canvas units), one per joint")
    base: tuple[float, float] = parameter((-6.0, -6.0), "arm base position (x, y) in the canvas frame", length=2)
    joint_offsets: tuple[float, ...] = parameter((0.0, np.pi / 2, 0.0),
                                                 "joint angle offsets (rad): θⱼ = offsetⱼ + s·tanh(mⱼ)")
    joint_scale: float = parameter(np.pi / 4, "s in θⱼ = offsetⱼ + s·tanh(mⱼ) (rad)", lo=0.0, hi=10.0,
                                   open_low=True)

    def __post_init__(self) -> None:
        lengths = tuple(float(v) for v in self.link_lengths)
        offsets = tuple(float(v) for v in self.joint_offsets)
        object.__setattr__(self, "link_lengths", lengths)
        object.__setattr__(self, "joint_offsets", offsets)
        object.__setattr__(self, "base", tuple(float(v) for v in self.base))
        if not lengths:
            raise ValueError("the arm needs at least one link")
        check_array("link_lengths", lengths)
        check_array("joint_offsets", offsets)
        check_array("base", self.base, (2,))
        if min(lengths) <= 0:
            raise ValueError(f"link lengths must be > 0, got {lengths}")
        if len(offsets) != len(lengths):
            raise ValueError(f"{len(offsets)} joint offsets for {len(lengths)} links")
        scale = check_finite_scalar("joint_scale", self.joint_scale)
        if scale <= 0:
            raise ValueError(f"joint_scale must be > 0, got {scale}")

    @property
    def joint_map(self) -> JointMap:
        return JointMap(self.joint_offsets, self.joint_scale)

    @property
    def n_joints(self) -> int:
        return len(self.link_lengths)

    def to_dict(self) -> dict[str, Any]:
        return {
            "link_lengths": list(self.link_lengths),
            "base": list(self.base),
            "joint_offsets": list(self.joint_offsets),
            "joint_scale": float(self.joint_scale),
        }


@dataclass
class Arm:
    """Forward kinematics f(m) and its Jacobian ∂f/∂m for commands m of shape (B, J)."""

    config: ArmConfig = field(default_factory=ArmConfig)

    def __post_init__(self) -> None:
        self.joint_map = self.config.joint_map
        self._lengths = np.asarray(self.config.link_lengths)
        self._offsets = np.asarray(self.config.joint_offsets)
        self._base = np.asarray(self.config.base)
        # upper-triangular ones: φ = θ @ _cum accumulates angles along the chain
        self._cum = np.triu(np.ones((self.config.n_joints, self.config.n_joints)))

    @property
    def n_joints(self) -> int:
        return self.config.n_joints

    def joint_angles(self, m: np.ndarray) -> np.ndarray:
        """θ (B, J): the relative joint angles for motor commands m."""
        m = check_array("motor command m", m, (None, self.n_joints))
        return self.joint_map.to_theta(m)

    def link_points(self, m: np.ndarray) -> np.ndarray:
        """(B, J + 1, 2): the base, every joint and the pen, for drawing the arm at commands m."""
        return self.joint_points(self.joint_angles(m))

    def joint_points(self, theta: np.ndarray) -> np.ndarray:
        """(B, J + 1, 2): the base, every joint and the pen at joint angles θ (B, J) (a body's
        measured joints): link j runs from point j to point j + 1."""
        theta = check_array("joint angles theta", theta, (None, self.n_joints))
        phi = theta @ self._cum
        steps = self._lengths[:, None] * np.stack([np.cos(phi), np.sin(phi)], axis=-1)
        pts = np.cumsum(steps, axis=1) + self._base
        base = np.broadcast_to(self._base, (theta.shape[0], 1, 2))
        return np.concatenate([base, pts], axis=1)

    def pen(self, theta: np.ndarray) -> np.ndarray:
        """The pen (B, 2) for joint angles θ (B, J) (a body's measured joints, say)."""
        theta = check_array("joint angles theta", theta, (None, self.n_joints))
        return self._pen_theta(theta, None)[0]

    def pen_and_jacobian(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The pen (B, 2) and ∂pen/∂θ (B, 2, J) for joint angles θ (B, J)."""
        theta = check_array("joint angles theta", theta, (None, self.n_joints))
        pos, jac = self._pen_theta(theta, 1.0)
        assert jac is not None
        return pos, jac

    def forward(self, m: np.ndarray) -> np.ndarray:
        """oᵐ = f(m): pen position (B, 2)."""
        pos, _ = self.forward_and_jacobian(m, jacobian=False)
        return pos

    @overload
    def forward_and_jacobian(self, m: np.ndarray, jacobian: Literal[True] = ...) -> tuple[np.ndarray, np.ndarray]: ...

    @overload
    def forward_and_jacobian(self, m: np.ndarray, jacobian: Literal[False]) -> tuple[np.ndarray, None]: ...

    def forward_and_jacobian(self, m: np.ndarray, jacobian: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
        """f(m) (B, 2) and, if asked, ∂f/∂m (B, 2, J)."""
        m = check_array("motor command m", m, (None, self.n_joints))
        th = np.tanh(m)
        return self._pen(th, self.config.joint_scale * (1.0 - th**2) if jacobian else None)

    def _pen(self, u: np.ndarray, dtheta: np.ndarray | float | None) -> tuple[np.ndarray, np.ndarray | None]:
        """The pen (B, 2) for squashed commands u = tanh m ∈ [−1, 1] and, unless ``dtheta`` is
        None, the Jacobian with respect to whatever θ was differentiated by: dθ/dm = s·(1 − u²)
        gives ∂f/∂m, s gives ∂f/∂u (B, 2, J)."""
        return self._pen_theta(self._offsets + self.config.joint_scale * u, dtheta)

    def _pen_theta(self, theta: np.ndarray, dtheta: np.ndarray | float | None) -> tuple[np.ndarray, np.ndarray | None]:
        phi = theta @ self._cum
        # the link vectors (B, 2, J), x then y, written in place (np.stack costs more than the
        # arithmetic at the graph's batch of one)
        links = np.empty((phi.shape[0], 2, phi.shape[1]))
        np.multiply(self._lengths, np.cos(phi), out=links[:, 0])
        np.multiply(self._lengths, np.sin(phi), out=links[:, 1])
        pos = self._base + links.sum(axis=2)
        if dtheta is None:
            return pos, None
        # ∂φⱼ/∂θᵢ = 1 for j ≥ i: tail sums of the link vectors, times dθᵢ
        tails = np.cumsum(links[:, :, ::-1], axis=2)[:, :, ::-1]
        jac = np.empty_like(links)
        np.multiply(-tails[:, 1], dtheta, out=jac[:, 0])
        np.multiply(tails[:, 0], dtheta, out=jac[:, 1])
        return pos, jac
