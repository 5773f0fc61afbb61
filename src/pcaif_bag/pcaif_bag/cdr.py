"""Fast readers of the two numeric message types of the graph straight from their CDR bytes:
(header stamp, values) of a ``geometry_msgs/PointStamped`` (x, y) and of a
``sensor_msgs/JointState`` (``position``). Reading a long bag's series is ~20× faster than full
deserialisation; anything unexpected (big-endian data, a truncated buffer) returns None and the
caller falls back to the full deserialiser, which names the problem."""

from __future__ import annotations

import struct

import numpy as np

__all__ = ["stamp_and_values"]

_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")
_XY = struct.Struct("<dd")
NS_PER_S = 1_000_000_000


def _align(off: int, n: int) -> int:
    return off + (-off) % n


def _skip_string(buf: bytes | memoryview, off: int) -> int:
    off = _align(off, 4)
    (length,) = _U32.unpack_from(buf, off)
    return off + 4 + int(length)


def _header(buf: bytes | memoryview) -> tuple[int, int]:
    """(stamp in ns, offset after std_msgs/Header) of a little-endian CDR payload."""
    sec, nsec = _STAMP.unpack_from(buf, 0)
    return sec * NS_PER_S + nsec, _skip_string(buf, 8)


def stamp_and_values(data: bytes | memoryview, msgtype: str) -> tuple[int, np.ndarray] | None:
    """(stamp ns, values) of a serialized PointStamped or JointState; None when not readable here."""
    raw = bytes(data)
    if len(raw) < 16 or raw[0:2] != b"\x00\x01":  # CDR_LE encapsulation only
        return None
    buf = memoryview(raw)[4:]  # alignment counts from the end of the encapsulation header
    try:
        stamp, off = _header(buf)
        if msgtype == "geometry_msgs/msg/PointStamped":
            off = _align(off, 8)
            if off + 24 != len(buf):
                return None
            return stamp, np.array(_XY.unpack_from(buf, off))
        if msgtype == "sensor_msgs/msg/JointState":
            off = _align(off, 4)
            (names,) = _U32.unpack_from(buf, off)
            off += 4
            for _ in range(names):
                off = _skip_string(buf, off)
            off = _align(off, 4)
            (n,) = _U32.unpack_from(buf, off)
            off = _align(off + 4, 8) if n else off + 4
            if off + 8 * n > len(buf):
                return None
            return stamp, np.frombuffer(buf, dtype="<f8", count=n, offset=off).astype(np.float64)
    except struct.error:
        return None
    return None
