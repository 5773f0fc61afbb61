"""The nodes' own CDR of the step messages (pcaif_ros/cdr.py) is the standard messages' wire
format: what the templates write, rclpy reads as the same message, and what rclpy writes, the
readers read back field for field; bytes that are not a message's CDR are refused by name."""

from __future__ import annotations

import array
import struct

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PointStamped
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState

from pcaif_ros.cdr import (
    CdrError,
    JointStateReader,
    JointStateTemplate,
    JointStateView,
    PointReader,
    PointTemplate,
    read_joint_state,
    read_point,
)

RNG = np.random.default_rng(7)
NAMES = (["shoulder", "elbow", "wrist"], ["a"], [], ["joint1", "j2", "écrit", "x" * 13], ["", "b"])


def _stamp() -> Time:
    return Time(sec=int(RNG.integers(-2**31, 2**31)), nanosec=int(RNG.integers(0, 10**9)))


@pytest.mark.parametrize("names", NAMES, ids=lambda n: f"{len(n)}names")
@pytest.mark.parametrize("frame_id", ["", "canvas", "wörld_frame"])
def test_joint_state_template_is_what_rclpy_reads(names: list[str], frame_id: str) -> None:
    template = JointStateTemplate(names, frame_id)
    for _ in range(5):  # the template is refilled: nothing of the last message stays
        stamp, values = _stamp(), RNG.normal(size=len(names)) * 10.0 ** RNG.integers(-300, 300, size=len(names))
        msg = deserialize_message(template.fill(stamp, values), JointState)
        assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (stamp.sec, stamp.nanosec)
        assert msg.header.frame_id == frame_id and list(msg.name) == names
        np.testing.assert_array_equal(np.array(msg.position), values)
        assert len(msg.velocity) == 0 and len(msg.effort) == 0


@pytest.mark.parametrize("frame_id", ["", "canvas", "a" * 7, "b" * 8])
def test_point_template_is_what_rclpy_reads(frame_id: str) -> None:
    template = PointTemplate(frame_id)
    for _ in range(5):
        stamp, (x, y) = _stamp(), RNG.normal(size=2)
        msg = deserialize_message(template.fill(stamp, x, y), PointStamped)
        assert (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id) == (stamp.sec, stamp.nanosec,
                                                                                         frame_id)
        assert (msg.point.x, msg.point.y, msg.point.z) == (x, y, 0.0)


@pytest.mark.parametrize("names", NAMES, ids=lambda n: f"{len(n)}names")
def test_what_rclpy_writes_reads_back(names: list[str]) -> None:
    for k in range(4):
        msg = JointState(name=names)
        msg.header.stamp, msg.header.frame_id = _stamp(), "f" * k
        msg.position = array.array("d", RNG.normal(size=len(names)))
        msg.velocity = array.array("d", RNG.normal(size=k))
        msg.effort = array.array("d", RNG.normal(size=(len(names) if k % 2 else 0)))
        view = read_joint_state(serialize_message(msg))
        assert (view.header.stamp.sec, view.header.stamp.nanosec) == (msg.header.stamp.sec, msg.header.stamp.nanosec)
        assert view.header.frame_id == msg.header.frame_id and list(view.name) == names
        for field in ("position", "velocity", "effort"):
            np.testing.assert_array_equal(getattr(view, field), np.array(getattr(msg, field)))
    p = PointStamped()
    p.header.stamp, p.header.frame_id = _stamp(), "canvas"
    p.point.x, p.point.y, p.point.z = 1.5, -2.25, 3.0
    v = read_point(serialize_message(p))
    assert (v.header.frame_id, v.point.x, v.point.y, v.point.z) == ("canvas", 1.5, -2.25, 3.0)
    assert (v.header.stamp.sec, v.header.stamp.nanosec) == (p.header.stamp.sec, p.header.stamp.nanosec)


def test_big_endian_cdr_reads() -> None:
    body = struct.pack(">iI", 12, 34) + struct.pack(">I", 3) + b"ab\x00" + b"\x00" + struct.pack(">3d", 1.0, -2.0, 0.0)
    v = read_point(b"\x00\x00\x00\x00" + body)
    assert (v.header.stamp.sec, v.header.stamp.nanosec, v.header.frame_id) == (12, 34, "ab")
    assert (v.point.x, v.point.y, v.point.z) == (1.0, -2.0, 0.0)


def test_bytes_that_are_not_a_message_are_refused_by_name() -> None:
    good = JointStateTemplate(["shoulder", "elbow", "wrist"]).fill(Time(sec=1, nanosec=2), np.ones(3))
    for n in range(len(good)):  # every truncation
        with pytest.raises(CdrError, match="JointState"):
            read_joint_state(good[:n])
    point = PointTemplate("canvas").fill(Time(sec=1, nanosec=2), 1.0, 2.0)
    for n in range(len(point)):
        with pytest.raises(CdrError, match="PointStamped"):
            read_point(point[:n])
    with pytest.raises(CdrError, match="encapsulation 0x0006"):
        read_point(b"\x00\x06\x00\x00" + point[4:])
    with pytest.raises(CdrError, match="not NUL-terminated"):
        read_point(point[:22] + b"X" + point[23:])  # the NUL after "canvas"
    bad_utf8 = bytearray(point)
    bad_utf8[16] = 0xFF
    with pytest.raises(CdrError, match="not UTF-8"):
        read_point(bytes(bad_utf8))
    huge = bytearray(good)
    struct.pack_into("<I", huge, 4 + 8 + 8, 2**31)  # the names' count
    with pytest.raises(CdrError, match="names in"):
        read_joint_state(bytes(huge), "motor/target")
    with pytest.raises(CdrError, match="3 values for a JointState of 2 names"):
        JointStateTemplate(["a", "b"]).fill(Time(), np.ones(3))
    with pytest.raises(CdrError, match="NUL"):
        JointStateTemplate(["a\x00b"])


def _same_joint_state(a: JointStateView, b: JointStateView) -> bool:
    return (a.header == b.header and a.name == b.name
            and all(np.array_equal(getattr(a, f), getattr(b, f)) for f in ("position", "velocity", "effort")))


def test_a_topics_reader_reads_what_the_full_reader_reads_whatever_comes() -> None:
    """The per-topic readers' fast path (the layout of the last message) gives the full reading
    for a stream that keeps its layout, changes it, and breaks it."""
    reader, point_reader = JointStateReader(), PointReader()
    three, two = JointStateTemplate(["shoulder", "elbow", "wrist"]), JointStateTemplate(["a", "b"], "f")
    stream = [three.fill(_stamp(), RNG.normal(size=3)) for _ in range(3)] + [two.fill(_stamp(), RNG.normal(size=2))]
    msg = JointState(name=["shoulder", "elbow", "wrist"], position=[1.0, 2.0, 3.0], velocity=[4.0, 5.0, 6.0])
    stream += [three.fill(_stamp(), RNG.normal(size=3)), serialize_message(msg), three.fill(_stamp(), np.ones(3))]
    for data in stream:
        assert _same_joint_state(reader(data), read_joint_state(data))
    for n in range(len(stream[-1])):  # the cached layout does not let a truncated message through
        with pytest.raises(CdrError, match="motor/target"):
            reader(stream[-1][:n], "motor/target")
    # a writer that puts something into a padding byte (CDR allows it): the message after it, of
    # its names with plain padding, is not read with the names of the one before
    renamed = JointStateTemplate(["shoulder", "elbow", "wrisT"]).fill(_stamp(), np.full(3, 2.0))
    def is_padding(i: int) -> bool:
        try:
            return _same_joint_state(read_joint_state(renamed[:i] + b"\x55" + renamed[i + 1:]), read_joint_state(renamed))
        except CdrError:
            return False

    padding = next(i for i in range(4, len(renamed)) if renamed[i] == 0 and is_padding(i))
    for data in (stream[0], renamed[:padding] + b"\x55" + renamed[padding + 1:], renamed):
        assert _same_joint_state(reader(data), read_joint_state(data))
    assert reader(renamed).name == ("shoulder", "elbow", "wrisT")
    canvas, other = PointTemplate("canvas"), PointTemplate("other")
    points = [canvas.fill(_stamp(), 1.0, 2.0), canvas.fill(_stamp(), 3.0, 4.0), other.fill(_stamp(), 5.0, 6.0),
              canvas.fill(_stamp(), 7.0, 8.0)]
    for data in points:
        assert point_reader(data) == read_point(data)
    for n in range(len(points[-1])):
        with pytest.raises(CdrError, match="visual/target"):
            point_reader(points[-1][:n], "visual/target")
