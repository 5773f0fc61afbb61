"""The fast CDR readers of the bag series agree with ROS 2's own serialisation for every
alignment case (frame ids and joint names of every length mod 8), and refuse what they cannot read."""

from __future__ import annotations

import numpy as np
import pytest

from pcaif_bag.cdr import stamp_and_values


@pytest.mark.parametrize("frame", ["", "a", "ab", "abc", "abcd", "abcde", "abcdef", "abcdefg", "map"])
def test_point_stamped_and_joint_state_read_as_rclpy_serialises_them(frame):
    from geometry_msgs.msg import PointStamped
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    p = PointStamped()
    p.header.stamp.sec, p.header.stamp.nanosec, p.header.frame_id = 12, 345_678_901, frame
    p.point.x, p.point.y, p.point.z = 1.25, -3.5e-7, 9.0
    stamp, xy = stamp_and_values(serialize_message(p), "geometry_msgs/msg/PointStamped")
    assert stamp == 12_345_678_901 and np.array_equal(xy, [1.25, -3.5e-7])
    for names, pos in ((["j0", "j1", "j2"], [0.1, -0.2, 3e8]), ([frame + "x"], [np.pi]), ([], []),
                       (["a", "bb", "ccc", "dddd", "eeeee"], list(range(5)))):
        j = JointState()
        j.header.stamp.sec, j.header.frame_id = 7, frame
        j.name, j.position, j.velocity = names, [float(v) for v in pos], [1.0] * len(pos)
        stamp, values = stamp_and_values(serialize_message(j), "sensor_msgs/msg/JointState")
        assert stamp == 7 * 10**9 and np.array_equal(values, np.asarray(pos, dtype=float)), (names, frame)


def test_unreadable_buffers_give_none_so_the_full_deserialiser_reports_them():
    from geometry_msgs.msg import PointStamped
    from rclpy.serialization import serialize_message

    good = serialize_message(PointStamped())
    assert stamp_and_values(good[:-4], "geometry_msgs/msg/PointStamped") is None  # truncated
    assert stamp_and_values(b"\x00\x00" + good[2:], "geometry_msgs/msg/PointStamped") is None  # big-endian
    assert stamp_and_values(good, "std_msgs/msg/String") is None  # not a numeric type
    assert stamp_and_values(b"\x00\x01\x00\x00", "sensor_msgs/msg/JointState") is None


def test_the_write_action_types_from_its_action_file_read_as_rclpy_serialises_them():
    """rosbags learns pcaif_interfaces/action/WriteLetter's messages from the installed .action
    file; its CDR reads as rclpy's both ways (up to the padding bytes, which rclpy leaves as they
    were), for every message an action topic carries."""
    from rclpy.serialization import deserialize_message, serialize_message

    from pcaif_bag.typesupport import ensure_type, msg_class, typestore
    from pcaif_interfaces.action import WriteLetter

    store = typestore()
    fb = WriteLetter.Feedback(step=17, sensory_error=0.125, recognized="b", recognized_prob=0.75)
    fbm = WriteLetter.Impl.FeedbackMessage(feedback=fb)
    fbm.goal_id.uuid = list(range(16))
    msgs = {"Goal": WriteLetter.Goal(letter="c", steps=42, episode=3, recognise=True),
            "Result": WriteLetter.Result(episode=3, steps=42, tracking_error=0.0625, recognized="c", recognized_prob=1.0,
                                         first_right_step=5, aborted_reason="cancelled"),
            "Feedback": fb, "FeedbackMessage": fbm}
    for part, msg in msgs.items():
        name = f"pcaif_interfaces/action/WriteLetter_{part}"
        ensure_type(name)
        assert msg_class(name) is type(msg)
        raw = serialize_message(msg)
        decoded = store.deserialize_cdr(raw, name)
        assert len(store.serialize_cdr(decoded, name)) == len(raw), part
        assert deserialize_message(bytes(store.serialize_cdr(decoded, name)), type(msg)) == msg, part
    assert store.deserialize_cdr(serialize_message(fbm), "pcaif_interfaces/action/WriteLetter_FeedbackMessage"
                                 ).feedback.recognized == "b"
    with pytest.raises(Exception, match="WriteLetter_Bogus"):
        ensure_type("pcaif_interfaces/action/WriteLetter_Bogus")
