"""The arm itself in Foxglove's 3D panel: from each ``joint_states`` message (the body's measured
joints θ, ros2_control's joint_state_broadcaster topic), the arm's posture by forward kinematics
(:meth:`pcaif_model.arm.Arm.joint_points`: base, every joint and the pen) and the pen's trace of
the current episode, drawn as one ``foxglove.SceneUpdate`` in frame ``canvas``:

- entity ``arm``: the links as one LINE_STRIP (base → joint 2 → … → pen), a sphere at the base and
  at every joint, and a red sphere at the pen;
- entity ``pen_trace``: the pen's positions since the episode began (``episode/begin``'s
  ``stamp0_ns``), one per ``joint_states`` message, as a LINE_STRIP (the latest
  :data:`MAX_TRACE` of them).

Both carry the joint state's header stamp, so the 3D panel shows the arm at the step it was in.

The same joint state as a ``foxglove.FrameTransforms``, the arm's frames as robot_state_publisher
would give them: ``canvas`` → ``shoulder`` (at the base, rotated by θ₀), each joint's frame → the
next (at the link's length along x, rotated by the next θ), the last joint's → ``pen`` (at the
last link's length, not rotated); x along each link, z out of the canvas.
The geometry (link lengths, base) is the bridge's ``link_lengths`` and ``base`` parameters, the
arm's defaults unless set: the same as the arm's when the graph runs with its defaults."""

from __future__ import annotations

import bisect
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from foxglove.messages import (
    Color,
    FrameTransform,
    FrameTransforms,
    LinePrimitive,
    LinePrimitiveLineType,
    Point3,
    Pose,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    SpherePrimitive,
    Timestamp,
    Vector3,
)

from pcaif_model.arm import Arm

__all__ = ["SCENE_TOPIC", "TRANSFORMS_TOPIC", "PEN_FRAME", "ArmPosture", "ArmScene", "scene_update",
           "frame_transforms"]

# relative, under the bridge's namespace: Foxglove channels, not ROS topics
SCENE_TOPIC = "arm/scene"
TRANSFORMS_TOPIC = "arm/transforms"
PEN_FRAME = "pen"
NS_PER_S = 1_000_000_000

MAX_TRACE = 10_000  # pens kept in the trace (the latest): a body that publishes for long between begins
LINK_COLOR = Color(r=0.35, g=0.35, b=0.4, a=1.0)
JOINT_COLOR = Color(r=0.15, g=0.15, b=0.2, a=1.0)
PEN_COLOR = Color(r=0.9, g=0.2, b=0.1, a=1.0)
LINK_WIDTH, JOINT_SIZE, PEN_SIZE, TRACE_WIDTH = 0.25, 0.45, 0.5, 0.08  # canvas units


@dataclass(frozen=True)
class ArmPosture:
    """One joint state drawn: ``theta`` (J,) its joint angles in the arm's order; ``points``
    (J + 1, 2) the base, the joints and the pen; ``trace`` (K, 2) the pen's positions in the
    episode so far (the last one is this pen), also as the scene's points (``trace_points``,
    made once per pen: a drawing costs no Python object per point of a long trace)."""

    stamp_ns: int
    theta: np.ndarray
    points: np.ndarray
    trace_points: tuple[Point3, ...]
    trace_pens: tuple[np.ndarray, ...]

    @property
    def pen(self) -> np.ndarray:
        return np.asarray(self.points[-1])

    @property
    def trace(self) -> np.ndarray:
        return np.array(self.trace_pens, dtype=np.float64).reshape(-1, 2)


class ArmScene:
    """Joint states in, postures out: the joints put in the arm's order by name, forward
    kinematics, and the trace of the episode that ``begin`` announced."""

    def __init__(self, arm: Arm, joint_names: Sequence[str]) -> None:
        if len(joint_names) != arm.n_joints:
            raise ValueError(f"{len(joint_names)} joint names {list(joint_names)} for an arm of {arm.n_joints} links")
        self.arm = arm
        self.joint_names = tuple(joint_names)
        self._stamp0 = -1
        self._stamps: list[int] = []  # the trace: the pens' stamps and the pens, as the scene's points
        self._pens: list[np.ndarray] = []
        self._points: list[Point3] = []

    def set_arm(self, arm: Arm, joint_names: Sequence[str]) -> None:
        """Draw another arm from the next joint state on (a change of body; the trace drawn so far stays)."""
        if len(joint_names) != arm.n_joints:
            raise ValueError(f"{len(joint_names)} joint names {list(joint_names)} for an arm of {arm.n_joints} links")
        self.arm, self.joint_names = arm, tuple(joint_names)

    def begin(self, stamp0_ns: int) -> None:
        """An episode begins at ``stamp0_ns``: the trace keeps only the pens stamped from then on."""
        self._stamp0 = int(stamp0_ns)
        keep = bisect.bisect_left(self._stamps, self._stamp0)  # the stamps rise along the trace
        del self._stamps[:keep], self._pens[:keep], self._points[:keep]

    def update(self, names: Sequence[str], positions: Sequence[float], stamp_ns: int) -> ArmPosture:
        """The posture of one joint state (``names`` empty: the positions are in the arm's order);
        ValueError naming a joint the message lacks, or a value that is not finite."""
        theta = np.asarray(positions, dtype=np.float64)
        if len(names):
            index = {n: i for i, n in enumerate(names)}
            missing = [n for n in self.joint_names if n not in index]
            if missing or len(names) != len(theta):
                raise ValueError(f"joint_states names {list(names)} with {len(theta)} positions: "
                                 f"need {list(self.joint_names)}")
            theta = theta[[index[n] for n in self.joint_names]]
        elif len(theta) != self.arm.n_joints:
            raise ValueError(f"joint_states has {len(theta)} positions and no names for an arm of {self.arm.n_joints}")
        if not np.all(np.isfinite(theta)):
            raise ValueError(f"joint_states positions are not finite: {theta.tolist()}")
        points = self.arm.joint_points(theta[None])[0]
        stamp = int(stamp_ns)
        if stamp >= self._stamp0:  # (a late joint state of the episode before is drawn, not traced)
            cut = bisect.bisect_left(self._stamps, stamp)  # stamps that went back: the trace from here on
            del self._stamps[cut:], self._pens[cut:], self._points[cut:]
            self._stamps.append(stamp)
            self._pens.append(points[-1])
            self._points.append(_point(points[-1]))
            del self._stamps[:-MAX_TRACE], self._pens[:-MAX_TRACE], self._points[:-MAX_TRACE]
        # (a drawing makes no Python object per point of the trace: its points are made once, as they come)
        return ArmPosture(stamp, theta, points, tuple(self._points), tuple(self._pens))


def _point(xy: np.ndarray) -> Point3:
    return Point3(x=float(xy[0]), y=float(xy[1]), z=0.0)


def _sphere(xy: np.ndarray, size: float, color: Color) -> SpherePrimitive:
    return SpherePrimitive(pose=Pose(position=Vector3(x=float(xy[0]), y=float(xy[1]), z=0.0),
                                     orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)),
                           size=Vector3(x=size, y=size, z=size), color=color)


def _strip(points: np.ndarray | tuple[Point3, ...], width: float, color: Color) -> LinePrimitive:
    return LinePrimitive(type=LinePrimitiveLineType.LineStrip, thickness=width, scale_invariant=False,
                         points=list(points) if isinstance(points, tuple) else [_point(p) for p in points], color=color,
                         pose=Pose(position=Vector3(x=0.0, y=0.0, z=0.0), orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)))


def _stamp(ns: int) -> Timestamp:
    return Timestamp(ns // NS_PER_S, ns % NS_PER_S)


def frame_transforms(posture: ArmPosture, arm: Arm, joint_names: Sequence[str], frame_id: str) -> FrameTransforms:
    """The arm's frames at one posture (see the module docstring), stamped with it."""
    stamp = _stamp(posture.stamp_ns)
    lengths = arm.config.link_lengths
    parents = [frame_id, *joint_names]
    children = [*joint_names, PEN_FRAME]
    origins = [arm.config.base, *((length, 0.0) for length in lengths)]
    angles = [*(float(t) for t in posture.theta), 0.0]
    return FrameTransforms(transforms=[
        FrameTransform(timestamp=stamp, parent_frame_id=parent, child_frame_id=child,
                       translation=Vector3(x=float(xy[0]), y=float(xy[1]), z=0.0),
                       rotation=Quaternion(x=0.0, y=0.0, z=float(np.sin(a / 2)), w=float(np.cos(a / 2))))
        for parent, child, xy, a in zip(parents, children, origins, angles)])


def scene_update(posture: ArmPosture, frame_id: str) -> SceneUpdate:
    """The SceneUpdate of one posture (entities ``arm`` and ``pen_trace``, replacing the last ones)."""
    stamp = _stamp(posture.stamp_ns)
    arm = SceneEntity(timestamp=stamp, frame_id=frame_id, id="arm",
                      lines=[_strip(posture.points, LINK_WIDTH, LINK_COLOR)],
                      spheres=[_sphere(p, JOINT_SIZE, JOINT_COLOR) for p in posture.points[:-1]]
                      + [_sphere(posture.pen, PEN_SIZE, PEN_COLOR)])
    trace = SceneEntity(timestamp=stamp, frame_id=frame_id, id="pen_trace",
                        lines=[_strip(posture.trace_points, TRACE_WIDTH, PEN_COLOR)])
    return SceneUpdate(entities=[arm, trace])
