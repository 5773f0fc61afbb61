"""The body the architecture drives: position set-points θ in, joint states and the pen out.

Every body (the kinematic arm here, the MuJoCo arm in :mod:`pcaif_model.mujoco_body`, a robot
behind ros2_control's topics) is a :class:`Body`::

    state = body.reset(batch)        B arms at rest (θ = the joint offsets, m = 0: the pen at the letters' start)
    body.command(theta)              position set-points θ (B, J) in rad, clamped to the joint ranges (counted)
    state = body.advance(dt)         the body runs for dt seconds towards its set-points

A :class:`BodyState` holds the body's time and, per arm, the joint positions, velocities and
efforts (B, J) and the pen (B, 2) in canvas units. The conversion between the motor network's m
and θ lives in the body's :class:`~pcaif_model.joint_map.JointMap`.

:class:`KinematicBody` is today's arm: it executes its set-point exactly and at once (the pen is
f(θ) the moment it is commanded), so its numbers are the kinematic arm's to the last bit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from pcaif_model.arm import Arm
from pcaif_model.joint_map import JointMap, default_joint_names
from pcaif_model.validation import check_array, check_finite_scalar, check_positive_int

__all__ = ["ArmBody", "Body", "BodyState", "JointMap", "KinematicBody", "check_dt"]


@dataclass(frozen=True)
class BodyState:
    """time (s, the body's clock); position θ, velocity θ̇ (rad/s), effort (N·m) (B, J); pen (B, 2)."""

    time: float
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray
    pen: np.ndarray


class Body(Protocol):
    """A body driven by joint position set-points (see the module's docstring)."""

    @property
    def joint_names(self) -> tuple[str, ...]: ...

    @property
    def joint_map(self) -> JointMap: ...

    @property
    def clamped(self) -> int:
        """Set-point values clamped into the joint ranges since construction."""
        ...

    def reset(self, batch: int = 1) -> BodyState: ...

    def command(self, theta: np.ndarray) -> None: ...

    def advance(self, dt: float) -> BodyState: ...


def check_dt(dt: float) -> float:
    dt = check_finite_scalar("dt", dt)
    if dt <= 0:
        raise ValueError(f"dt must be > 0 s, got {dt}")
    return dt


class ArmBody:
    """What every body of an :class:`Arm` shares: its joint names, its joint map (the arm's) and
    the count of set-points clamped into the joint ranges (:meth:`_checked`)."""

    def __init__(self, arm: Arm | None = None) -> None:
        self.arm = Arm() if arm is None else arm
        self._names = default_joint_names(self.arm.n_joints)
        self._clamped = 0

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self._names

    @property
    def joint_map(self) -> JointMap:
        return self.arm.joint_map

    @property
    def clamped(self) -> int:
        return self._clamped

    def _checked(self, theta: np.ndarray, batch: int | None) -> np.ndarray:
        """θ (B, J) validated (shape, finite; B = ``batch`` unless None) and clamped into the joint
        ranges, the values clamped counted."""
        theta = check_array("joint set-point theta", theta, (batch, len(self.joint_names)))
        theta, n = self.joint_map.clamp(theta)
        self._clamped += n
        return theta


class KinematicBody(ArmBody):
    """The kinematic arm as a body: position = the set-point, pen = f(θ), both at once; the
    velocity is the set-point's change over dt, the effort 0."""

    def __init__(self, arm: Arm | None = None) -> None:
        super().__init__(arm)
        self._time = 0.0
        self._position: np.ndarray | None = None
        self._target: np.ndarray | None = None

    def reset(self, batch: int = 1) -> BodyState:
        batch = check_positive_int("batch", batch)
        self._time = 0.0
        self._position = np.tile(np.asarray(self.joint_map.offsets), (batch, 1))
        self._target = None
        zero = np.zeros_like(self._position)
        return BodyState(0.0, self._position, zero, zero, self.arm.pen(self._position))

    def command(self, theta: np.ndarray) -> None:
        self._target = self._checked(theta, None if self._position is None else self._position.shape[0])

    def advance(self, dt: float) -> BodyState:
        dt = check_dt(dt)
        if self._target is None:
            if self._position is None:
                raise RuntimeError("command() the kinematic body before advancing it")
            self._target = self._position
        previous = self._target if self._position is None else self._position
        self._time += dt
        self._position = self._target
        velocity = (self._position - previous) / dt
        return BodyState(self._time, self._position, velocity, np.zeros_like(velocity), self.arm.pen(self._position))
