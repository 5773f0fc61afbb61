"""The step messages' wire format, written and read by the nodes themselves: CDR (XCDR1, plain) of
``geometry_msgs/msg/PointStamped`` and ``sensor_msgs/msg/JointState``, the two types of every
per-step topic of the lockstep.

Every message of a step topic is still the standard type on the wire, so every other reader and
writer (``ros2 topic echo``, the bag recorder, Foxglove, a user's node) sees and sends what it
did. What changes is inside the four nodes: rclpy builds a Python message object for every message
it takes (a JointState is four objects, with a setter and its checks per field) and converts
one to C for every message it publishes; with a step's handful of small messages that was about a
third of what a node's step cost above the middleware itself (``scripts/bench_floor.py``: four
processes passing the graph's messages on, 845 steps/s as messages and 1,152 as bytes on the loaded
machine of 2026-12-24, 1,518 and 2,362 on the idle one of 2026-12-25). The nodes
publish the bytes of a message (rclpy's ``publish`` of ``bytes``) from a template made once per
topic (the names and the frame never change, so only the stamp and the values are written), and
subscribe with ``raw=True``, reading the bytes into :class:`PointView` and :class:`JointStateView`:
read-only views with the fields of the message that the nodes read, under the message's names.

The reader takes little- and big-endian CDR (encapsulation 0x0001 and 0x0000) and refuses
anything else, a truncated or overlong field, a string that is not NUL-terminated UTF-8 and a
sequence longer than the message, with :class:`pcaif_ros.convert.Rejected` naming the problem.
``tests/test_cdr.py`` checks both directions against rclpy's own serialisation.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

__all__ = ["CdrError", "Stamp", "PointTemplate", "JointStateTemplate", "PointReader", "JointStateReader", "PointView", "JointStateView", "StampView",
           "HeaderView", "PointXYZ", "read_point", "read_joint_state"]

_LE = b"\x00\x01\x00\x00"  # encapsulation: CDR, little-endian, no options
_STAMP, _XY, _XYZ = struct.Struct("<iI"), struct.Struct("<dd"), struct.Struct("<3d")
_EMPTIES = struct.Struct("<II")  # the counts of two empty sequences
_EMPTY = np.zeros(0)
_EMPTY.setflags(write=False)


class CdrError(ValueError):
    """Bytes that are not the CDR of the message they were sent as."""


class Stamp(Protocol):
    """A stamp: ``builtin_interfaces/msg/Time`` or the :class:`StampView` of a message read from
    its bytes."""

    @property
    def sec(self) -> int: ...

    @property
    def nanosec(self) -> int: ...


@dataclass(frozen=True, slots=True)
class StampView:
    """``builtin_interfaces/msg/Time``."""

    sec: int
    nanosec: int


@dataclass(frozen=True, slots=True)
class HeaderView:
    """``std_msgs/msg/Header``."""

    stamp: StampView
    frame_id: str


@dataclass(frozen=True, slots=True)
class PointXYZ:
    """``geometry_msgs/msg/Point``."""

    x: float
    y: float
    z: float


@dataclass(frozen=True, slots=True)
class PointView:
    """A ``geometry_msgs/msg/PointStamped`` read from its CDR."""

    header: HeaderView
    point: PointXYZ


@dataclass(frozen=True, slots=True)
class JointStateView:
    """A ``sensor_msgs/msg/JointState`` read from its CDR (the float64 fields as numpy arrays)."""

    header: HeaderView
    name: tuple[str, ...]
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray


# -- writing -----------------------------------------------------------------------------------
class _Builder:
    """Little-endian CDR of a message body, field by field (offsets from the body's start, which
    is what CDR aligns to)."""

    def __init__(self) -> None:
        self.body = bytearray()

    def align(self, n: int) -> None:
        self.body += b"\x00" * (-len(self.body) % n)

    def u32(self, v: int) -> None:
        self.align(4)
        self.body += struct.pack("<I", v)

    def string(self, s: str) -> None:
        raw = s.encode("utf-8")
        if b"\x00" in raw:
            raise CdrError(f"a ROS string cannot hold a NUL character: {s!r}")
        self.u32(len(raw) + 1)
        self.body += raw + b"\x00"

    def f64s(self, n: int) -> int:
        """A sequence of ``n`` float64 (zeros); the offset of its first value in the message."""
        self.u32(n)
        if n:
            self.align(8)
        at = len(_LE) + len(self.body)
        self.body += b"\x00" * (8 * n)
        return at


class PointTemplate:
    """The CDR of a PointStamped of one frame, z = 0: :meth:`fill` writes the stamp and (x, y)."""

    def __init__(self, frame_id: str) -> None:
        b = _Builder()
        b.body += b"\x00" * 8  # stamp
        b.string(frame_id)
        b.align(8)
        self._xy = len(_LE) + len(b.body)
        b.body += b"\x00" * 24
        self._buf = bytearray(_LE + b.body)

    def fill(self, stamp: Stamp, x: float, y: float) -> bytes:
        _STAMP.pack_into(self._buf, 4, stamp.sec, stamp.nanosec)
        _XY.pack_into(self._buf, self._xy, x, y)
        return bytes(self._buf)


class JointStateTemplate:
    """The CDR of a JointState with fixed names whose ``position`` carries len(names) values
    (velocity and effort empty): :meth:`fill` writes the stamp and the values."""

    def __init__(self, names: Sequence[str], frame_id: str = "") -> None:
        b = _Builder()
        b.body += b"\x00" * 8  # stamp
        b.string(frame_id)
        b.u32(len(names))
        for n in names:
            b.string(n)
        self.n = len(names)
        self._pos = b.f64s(self.n)
        self._values = struct.Struct(f"<{self.n}d")
        b.u32(0)  # velocity
        b.u32(0)  # effort
        self._buf = bytearray(_LE + b.body)

    def fill(self, stamp: Stamp, values: np.ndarray) -> bytes:
        """``values``: n float64 (anything np.asarray makes n values of)."""
        v = np.asarray(values, dtype=np.float64).reshape(-1).tolist()
        if len(v) != self.n:
            raise CdrError(f"{len(v)} values for a JointState of {self.n} names")
        _STAMP.pack_into(self._buf, 4, stamp.sec, stamp.nanosec)
        self._values.pack_into(self._buf, self._pos, *v)
        return bytes(self._buf)


# -- reading -----------------------------------------------------------------------------------
class _Reader:
    def __init__(self, data: bytes, what: str) -> None:
        if len(data) < 4:
            raise CdrError(f"{what}: {len(data)} bytes, less than a CDR header")
        if data[0] != 0 or data[1] not in (0, 1):
            raise CdrError(f"{what}: encapsulation 0x{data[0]:02x}{data[1]:02x} is not plain CDR (0x0000 or 0x0001)")
        self.e = "<" if data[1] == 1 else ">"
        self.b = memoryview(data)[4:]
        self.o = 0
        self.what = what

    def _need(self, n: int, field: str) -> None:
        if self.o + n > len(self.b):
            raise CdrError(f"{self.what}: truncated in {field} ({len(self.b) + 4} bytes)")

    def align(self, n: int) -> None:
        self.o += -self.o % n

    def stamp(self) -> StampView:
        self._need(8, "header.stamp")
        sec, nanosec = struct.unpack_from(self.e + "iI", self.b, self.o)
        self.o += 8
        return StampView(sec, nanosec)

    def u32(self, field: str) -> int:
        self.align(4)
        self._need(4, field)
        (v,) = struct.unpack_from(self.e + "I", self.b, self.o)
        self.o += 4
        return int(v)

    def string(self, field: str) -> str:
        n = self.u32(field)
        if n < 1:
            raise CdrError(f"{self.what}: {field} has length 0 (a CDR string ends with a NUL)")
        self._need(n, field)
        raw = bytes(self.b[self.o : self.o + n])
        self.o += n
        if raw[-1] != 0:
            raise CdrError(f"{self.what}: {field} is not NUL-terminated")
        try:
            return raw[:-1].decode("utf-8")
        except UnicodeDecodeError as exc:
            raise CdrError(f"{self.what}: {field} is not UTF-8 ({exc.reason})") from None

    def f64s(self, field: str) -> np.ndarray:
        n = self.u32(field)
        if n == 0:
            return np.zeros(0)
        self.align(8)
        self._need(8 * n, field)
        v = np.frombuffer(self.b, dtype=self.e + "f8", count=n, offset=self.o).astype(np.float64)
        self.o += 8 * n
        return v

    def f64(self, count: int, field: str) -> tuple[float, ...]:
        self.align(8)
        self._need(8 * count, field)
        v = struct.unpack_from(f"{self.e}{count}d", self.b, self.o)
        self.o += 8 * count
        return tuple(float(x) for x in v)


def read_point(data: bytes, what: str = "PointStamped") -> PointView:
    """A PointStamped from its CDR; :class:`CdrError` naming what is wrong."""
    r = _Reader(data, what)
    header = HeaderView(r.stamp(), r.string("header.frame_id"))
    return PointView(header, PointXYZ(*r.f64(3, "point")))


def read_joint_state(data: bytes, what: str = "JointState") -> JointStateView:
    """A JointState from its CDR; :class:`CdrError` naming what is wrong."""
    r = _Reader(data, what)
    header = HeaderView(r.stamp(), r.string("header.frame_id"))
    count = r.u32("name")
    if 5 * count > len(r.b) - r.o:  # each name takes at least 5 bytes: a count the bytes cannot hold
        raise CdrError(f"{what}: {count} names in {len(data)} bytes")
    names = tuple(r.string(f"name[{i}]") for i in range(count))
    return JointStateView(header, names, r.f64s("position"), r.f64s("velocity"), r.f64s("effort"))


class PointReader:
    """:func:`read_point` for one topic, fast for the layout it saw last: a topic's writer sends
    the same frame every time, so when the bytes after the stamp up to the point are the last
    message's, only the stamp and the point are read."""

    def __init__(self) -> None:
        self._prefix = b""  # encapsulation, then the frame_id's bytes (stamp excluded)
        self._header: tuple[str, int] | None = None  # frame_id, offset of the point

    def __call__(self, data: bytes, what: str = "PointStamped") -> PointView:
        h = self._header
        if h is not None and len(data) >= h[1] + 24 and data[12 : h[1]] == self._prefix and data[:4] == _LE:
            sec, nanosec = _STAMP.unpack_from(data, 4)
            return PointView(HeaderView(StampView(sec, nanosec), h[0]), PointXYZ(*_XYZ.unpack_from(data, h[1])))
        view = read_point(data, what)
        if data[:4] == _LE:
            at = 4 + 8 + 4 + len(view.header.frame_id.encode("utf-8")) + 1
            at += -(at - 4) % 8
            self._prefix, self._header = bytes(data[12:at]), (view.header.frame_id, at)
        return view


class JointStateReader:
    """:func:`read_joint_state` for one topic, fast for the layout it saw last (the same frame and
    names, positions of the same length, velocity and effort empty)."""

    def __init__(self) -> None:
        self._prefix = b""
        self._layout: tuple[HeaderView, tuple[str, ...], int, int] | None = None  # frame, names, at, n

    def __call__(self, data: bytes, what: str = "JointState") -> JointStateView:
        lay = self._layout
        if lay is not None:
            at, n = lay[2], lay[3]
            end = at + 8 * n  # 4-aligned: the counts of velocity and effort follow at once
            if (len(data) >= end + 8 and data[12:at] == self._prefix and data[:4] == _LE
                    and _EMPTIES.unpack_from(data, end) == (0, 0)):
                sec, nanosec = _STAMP.unpack_from(data, 4)
                position = np.frombuffer(data, dtype="<f8", count=n, offset=at).astype(np.float64)
                return JointStateView(HeaderView(StampView(sec, nanosec), lay[0].frame_id), lay[1], position,
                                      _EMPTY, _EMPTY)
        view = read_joint_state(data, what)
        if data[:4] == _LE and len(view.velocity) == 0 and len(view.effort) == 0:
            b = _Builder()
            b.body += b"\x00" * 8
            b.string(view.header.frame_id)
            b.u32(len(view.name))
            for name in view.name:
                b.string(name)
            at = b.f64s(len(view.position))
            prefix = (_LE + b.body)[12:at]
            # the fast path only for bytes laid out as this reader would write them (CDR lets a
            # writer put anything in its padding): else every message of that layout is read in full
            if bytes(data[12:at]) == prefix:
                self._prefix, self._layout = prefix, (view.header, view.name, at, len(view.position))
            else:
                self._prefix, self._layout = b"", None
        else:
            self._prefix, self._layout = b"", None
        return view
