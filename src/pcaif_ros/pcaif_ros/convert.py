"""Message <-> numpy conversion with validation.

Incoming messages are checked before anything uses them: a NaN / inf value, a wrong number of
components, or (for JointState) names that do not match are a :class:`Rejected` error; the node
counts it, logs it and never lets the value into the computation. They are the messages or, on the
nodes' step topics, their views read from the bytes (:mod:`pcaif_ros.cdr`). The step messages a
node sends (:class:`PointOut`, :class:`VectorOut`) are the bytes of the message, written into a
template made once per topic; the others are messages pre-allocated once per topic and refilled
(publishing serialises immediately).
"""

from __future__ import annotations

import array
import importlib
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, PointStamped
from sensor_msgs.msg import JointState
from visualization_msgs.msg import Marker

from pcaif_model.validation import all_finite
from pcaif_ros.cdr import (
    JointStateTemplate,
    JointStateView,
    PointTemplate,
    PointView,
    Stamp,
    StampView,
)
from pcaif_ros.topics import FRAME_ID, JOINT_NAMES, Topic

__all__ = [
    "Rejected",
    "Stamp",
    "as_time",
    "stamp_ns",
    "to_stamp",
    "to_time",
    "PointOut",
    "VectorOut",
    "JointStatesOut",
    "LineStripOut",
    "point_in",
    "vector_in",
    "joint_names",
    "RejectCounter",
    "message_type",
    "values_in",
    "joint_states_in",
    "joint_states_effort_in",
]

NS = 1_000_000_000


class Rejected(ValueError):
    """An incoming message that must not be used (the reason says why)."""


def stamp_ns(stamp: Stamp) -> int:
    return int(stamp.sec) * NS + int(stamp.nanosec)


def as_time(stamp: Stamp) -> Time:
    """A ``builtin_interfaces/msg/Time`` (what a message object's field takes)."""
    return stamp if isinstance(stamp, Time) else Time(sec=stamp.sec, nanosec=stamp.nanosec)


def to_time(ns: int) -> Time:
    return Time(sec=int(ns // NS), nanosec=int(ns % NS))


def to_stamp(ns: int) -> StampView:
    """The stamp ``ns`` for the step messages' writers (:class:`PointOut`, :class:`VectorOut`):
    a fifth of what a ``Time`` costs to make; :func:`as_time` makes it one where a message needs it."""
    sec, nanosec = divmod(int(ns), NS)
    return StampView(sec, nanosec)


def message_type(t: Topic) -> Any:
    """The message class of a topic of the table (``sensor_msgs/msg/JointState`` → JointState)."""
    return getattr(importlib.import_module(f"{t.pkg}.msg"), t.msg)


def joint_names(n: int) -> list[str]:
    return list(JOINT_NAMES) if n == len(JOINT_NAMES) else [f"joint{i + 1}" for i in range(n)]


class PointOut:
    """The bytes of a PointStamped (z = 0) for a planar quantity, from a template."""

    def __init__(self, frame_id: str = FRAME_ID) -> None:
        self._template = PointTemplate(frame_id)

    def fill(self, stamp: Stamp, xy: np.ndarray) -> bytes:
        return self._template.fill(stamp, float(xy[0]), float(xy[1]))


class VectorOut:
    """The bytes of a JointState carrying a named float64 vector in ``position``, from a template
    (one per set of names: :meth:`rename`)."""

    def __init__(self, names: Sequence[str], frame_id: str = "") -> None:
        self._frame_id = frame_id
        self._templates: dict[tuple[str, ...], JointStateTemplate] = {}
        self.rename(names)

    def rename(self, names: Sequence[str]) -> None:
        """Name the components ``names`` from the next message on."""
        key = tuple(names)
        if key not in self._templates:
            self._templates[key] = JointStateTemplate(key, self._frame_id)
        self._template, self.n = self._templates[key], len(key)

    def fill(self, stamp: Stamp, values: np.ndarray) -> bytes:
        return self._template.fill(stamp, values)


class JointStatesOut:
    """A reusable JointState as ros2_control's joint_state_broadcaster sends it: the body's joint
    names with their position, velocity and effort."""

    def __init__(self, names: Sequence[str]) -> None:
        self.msg = JointState()
        self.msg.name = list(names)

    def fill(self, stamp: Stamp, position: np.ndarray, velocity: np.ndarray, effort: np.ndarray) -> JointState:
        self.msg.header.stamp = as_time(stamp)
        for field, v in (("position", position), ("velocity", velocity), ("effort", effort)):
            setattr(self.msg, field, array.array("d", np.ascontiguousarray(v, dtype=np.float64).reshape(-1).tobytes()))
        return self.msg


class LineStripOut:
    """A reusable visualization_msgs/Marker LINE_STRIP that grows by one point per step. The
    points are kept as numbers (:meth:`append`) and made into the message's Points only when it is
    sent (:meth:`message`): a trace that no one reads costs no message objects, and a reader that
    comes during an episode still gets the whole line."""

    def __init__(self, ns: str, marker_id: int, rgb: tuple[float, float, float], width: float = 0.08,
                 frame_id: str = FRAME_ID) -> None:
        m = Marker()
        m.header.frame_id = frame_id
        m.ns = ns
        m.id = marker_id
        m.type = Marker.LINE_STRIP
        m.action = Marker.ADD
        m.pose.orientation.w = 1.0
        m.scale.x = width
        m.color.r, m.color.g, m.color.b, m.color.a = float(rgb[0]), float(rgb[1]), float(rgb[2]), 1.0
        self.msg = m
        self._pending: list[tuple[float, float]] = []  # appended since the last message

    def reset(self) -> None:
        self.msg.points = []
        self._pending = []

    def append(self, xy: np.ndarray) -> None:
        """One more point (x, y) at the end of the line."""
        self._pending.append((float(xy[0]), float(xy[1])))

    def message(self, stamp: Stamp) -> Marker:
        """The line so far, stamped ``stamp``."""
        self.msg.header.stamp = as_time(stamp)
        if self._pending:
            self.msg.points.extend(Point(x=x, y=y, z=0.0) for x, y in self._pending)
            self._pending = []
        return self.msg


def _finite(values: Sequence[float], what: str) -> None:
    for v in values:
        if not math.isfinite(v):
            raise Rejected(f"{what} contains a non-finite value ({v})")


def point_in(msg: PointStamped | PointView, what: str) -> np.ndarray:
    """(2,) array of a planar PointStamped; rejects non-finite coordinates and z ≠ 0."""
    p = msg.point
    _finite((p.x, p.y, p.z), what)
    if p.z != 0.0:
        raise Rejected(f"{what} has z = {p.z}: points of the visual plane have z = 0")
    return np.array([p.x, p.y])


def vector_in(msg: JointState | JointStateView, n: int, what: str, names: Sequence[str] | None = None) -> np.ndarray:
    """(n,) array of a JointState's ``position``; rejects a wrong length, non-finite values, and
    (when ``names`` is given and the message names its components) other names."""
    pos = msg.position
    if len(pos) != n:
        raise Rejected(f"{what} has {len(pos)} values, expected {n}")
    arr = np.frombuffer(pos, dtype=np.float64).copy() if isinstance(pos, array.array) else np.array(pos, dtype=np.float64)
    if not all_finite(arr):
        raise Rejected(f"{what} contains {int((~np.isfinite(arr)).sum())} non-finite value(s)")
    if names is not None and len(msg.name) and list(msg.name) != list(names):
        raise Rejected(f"{what} names {list(msg.name)}, expected {list(names)}")
    return arr


def joint_states_in(msg: JointState | JointStateView, names: Sequence[str], what: str = "joint_states") -> tuple[np.ndarray, np.ndarray]:
    """(position, velocity), each (len(names),) in the order of ``names``, of a ros2_control
    joint_states message that names its joints in any order (others ignored); rejects a joint
    missing, positions or velocities of another length than the names, and non-finite values."""
    position, velocity = _joint_fields(msg, names, what, ("position", "velocity"))
    return position, velocity


def joint_states_effort_in(msg: JointState | JointStateView, names: Sequence[str], what: str = "joint_states"
                           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(position, velocity, effort) as :func:`joint_states_in`, the efforts required too."""
    position, velocity, effort = _joint_fields(msg, names, what, ("position", "velocity", "effort"))
    return position, velocity, effort


def _joint_fields(msg: JointState | JointStateView, names: Sequence[str], what: str, fields: tuple[str, ...]) -> list[np.ndarray]:
    got = list(msg.name)
    missing = [n for n in names if n not in got]
    if missing:
        raise Rejected(f"{what} names {got}, without {missing}")
    order = [got.index(n) for n in names]
    out = []
    for field in fields:
        values = getattr(msg, field)
        if len(values) != len(got):
            raise Rejected(f"{what} has {len(values)} {field} values for {len(got)} joints")
        arr = np.asarray(values, dtype=np.float64)[order]
        if not all_finite(arr):
            raise Rejected(f"{what} {field} contains {int((~np.isfinite(arr)).sum())} non-finite value(s)")
        out.append(arr)
    return out


def values_in(msg: PointStamped | JointState | PointView | JointStateView, what: str,
              names: Sequence[str]) -> np.ndarray:
    """The values a step message carries: the (x, y) of a point, or the vector named ``names``
    of a JointState (validated as by :func:`point_in` and :func:`vector_in`)."""
    if isinstance(msg, PointStamped | PointView):
        return point_in(msg, what)
    return vector_in(msg, len(names), what, names)


class RejectCounter:
    """Counts of rejected (invalid) and stale (wrong stamp) messages per input topic."""

    def __init__(self) -> None:
        self.rejected: dict[str, int] = {}
        self.stale: dict[str, int] = {}

    def reject(self, topic: str) -> int:
        self.rejected[topic] = self.rejected.get(topic, 0) + 1
        return self.rejected[topic]

    def stale_msg(self, topic: str) -> int:
        self.stale[topic] = self.stale.get(topic, 0) + 1
        return self.stale[topic]

    def as_dict(self) -> dict[str, Any]:
        return {"rejected": dict(self.rejected), "stale": dict(self.stale)}
