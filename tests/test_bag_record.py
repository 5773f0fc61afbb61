"""The recorder node, as real processes on real files: publishers in another process, the bag read
back with the rosbags reader, every message compared with what was published."""

from __future__ import annotations

import resource
import signal
import sys
import time

import numpy as np
import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy

from pcaif_bag.typesupport import msg_class
from pcaif_ros.process import RosProcess

from bag_publisher import topic_name, topic_type
from bag_support import (
    PUBLISHER,
    PY,
    ROOT,
    cleanup,
    publish,
    ros_env,
    spawn,
    start_recorder,
    stop,
)

pytestmark = pytest.mark.graph


@pytest.fixture(autouse=True)
def _end_processes():
    yield
    cleanup()


def _listen_until(env: dict, names: list[str], count: int, procs: list, timeout: float = 60.0) -> None:
    """Subscribe to ``names`` (the bag publisher's topics) in ``env``'s domain and return once each
    has delivered ``count`` messages (the publisher waits for this listener and the recorder)."""
    seen = dict.fromkeys(names, 0)

    def counter(name: str):
        def cb(_msg) -> None:
            seen[name] += 1
        return cb

    with RosProcess(domain_id=int(env["ROS_DOMAIN_ID"]), signals=False, watch_parent=False) as proc:
        node = proc.node("bag_test_listener")
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        for j, name in enumerate(names):
            node.create_subscription(msg_class(topic_type(j)), name, counter(name), qos)
        deadline = time.monotonic() + timeout
        while min(seen.values()) < count:
            assert all(p.poll() is None for p in procs), "the recorder or the publisher ended"
            assert time.monotonic() < deadline, f"messages seen: {seen}"
            proc.spin_once(0.05)


def _expected(j: int, i: int):

    sys.path.insert(0, str(ROOT / "tests"))
    from bag_publisher import make_message

    return make_message(j, i)


def _same(rclpy_msg, rosbags_msg) -> bool:
    """Field-by-field equality of an rclpy message and a rosbags-deserialised one."""
    for name in rclpy_msg.get_fields_and_field_types():
        a, b = getattr(rclpy_msg, name), getattr(rosbags_msg, name)
        if hasattr(a, "get_fields_and_field_types"):
            if not _same(a, b):
                return False
        elif isinstance(b, np.ndarray):
            if not np.array_equal(np.asarray(a, dtype=b.dtype), b):
                return False
        elif isinstance(a, list) and a and hasattr(a[0], "get_fields_and_field_types"):
            if len(a) != len(b) or not all(_same(x, y) for x, y in zip(a, b)):
                return False
        elif list(a) != list(b) if isinstance(a, (list, tuple)) else a != b:
            return False
    return True


def _read(bag):
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    per_topic: dict[str, list] = {}
    with Reader(bag) as r:
        meta_counts = {c.topic: c.msgcount for c in r.connections}
        types = {c.topic: c.msgtype for c in r.connections}
        qos = {c.topic: c.ext.offered_qos_profiles for c in r.connections}
        for conn, ts, data in r.messages():
            per_topic.setdefault(conn.topic, []).append((ts, store.deserialize_cdr(data, conn.msgtype)))
        total = r.message_count
    return per_topic, meta_counts, types, qos, total


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_record_full_speed_every_message_deserialises_to_what_was_published(tmp_path, storage):
    """mcap: 15 topics × 1,000 messages at 1 kHz per topic (15,000 msgs/s offered), all topics by
    regex, receive times. sqlite3: an explicit topic list (a fourth topic is published but not
    asked for) with header stamps. Nothing lost, every message equal to the published one, counts,
    types and offered QoS in metadata.yaml."""
    from bag_publisher import topic_name, topic_type

    env = ros_env()
    bag = tmp_path / "run"
    if storage == "mcap":
        topics, count, listed = 15, 1000, 15
        rec = start_recorder(env, bag, "storage:=mcap", "regex:=^/bagtest/")
        summary = publish(env, "--topics", topics, "--count", count, "--rate", 1000)
    else:
        topics, count, listed = 4, 300, 3
        rec = start_recorder(env, bag, "storage:=sqlite3", "stamp:=header",
                             "topics:=['/bagtest/t0','/bagtest/t1','/bagtest/t2']")
        summary = publish(env, "--topics", topics, "--count", count, "--rate", 1000, "--wait-only", listed)
    code, out, err = stop(rec)
    assert code == 0, err
    per_topic, meta_counts, types, qos, total = _read(bag)
    assert total == listed * count, err
    assert sorted(per_topic) == sorted(topic_name(j) for j in range(listed))
    for j in range(listed):
        name = topic_name(j)
        assert meta_counts[name] == summary["published"][name] == count
        assert types[name] == topic_type(j)
        assert qos[name] and qos[name][0].reliability.name == "RELIABLE"
        msgs = per_topic[name]
        assert len(msgs) == count
        for i, (ts, m) in enumerate(msgs):  # in publication order, each equal to what was sent
            assert _same(_expected(j, i), m), (name, i, m)
            if storage == "sqlite3" and hasattr(m, "header"):  # log time = header stamp
                assert ts == (1000 + i // 1000) * 10**9 + (i % 1000) * 10**6 == \
                    m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
            else:  # receive time (String has no header)
                assert ts > 1.6e18
    meta = (bag / "metadata.yaml").read_text()
    assert f"storage_identifier: {storage}" in meta and f"message_count: {listed * count}" in meta
    print(f"{storage}: offered {summary['rate']:.0f} msgs/s over {topics} topics; recorded {total} of {listed * count}")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signal_mid_stream_leaves_a_complete_valid_bag(tmp_path, sig):
    from pcaif_bag.bagio import Bag

    env = ros_env()
    bag = tmp_path / "cut"
    rec = start_recorder(env, bag, "regex:=^/bagtest/")
    # the publisher starts once the recorder and this test's listener both subscribe to its 3 topics
    pub = spawn([PY, PUBLISHER, "--topics", "3", "--count", "100000", "--rate", "1000", "--wait-subscribers", "2"], env)
    try:
        _listen_until(env, [topic_name(j) for j in range(3)], 300, [rec, pub])  # mid-stream: 300 of 100000 each
        code, _, err = stop(rec, sig)
    finally:
        pub.kill()
        pub.communicate()
    assert code == 0, err
    with Bag(bag) as b:
        counts = b.verify()  # every message read and deserialised, counts equal to metadata.yaml
        assert set(counts) == {"/bagtest/t0", "/bagtest/t1", "/bagtest/t2"}
        assert min(counts.values()) > 100, counts
    assert "messages written of" in err and "NOT written" not in err


def test_refuses_to_overwrite_an_existing_bag(tmp_path):
    bag = tmp_path / "exists"
    bag.mkdir()
    (bag / "precious.txt").write_text("keep me")
    rec = start_recorder(ros_env(), bag)
    rec.wait(timeout=30)
    _, err = rec.communicate()
    assert rec.returncode == 2
    assert "refusing to overwrite" in err and str(bag) in err
    assert "Traceback" not in err
    assert (bag / "precious.txt").read_text() == "keep me" and len(list(bag.iterdir())) == 1


def test_unwritable_directory_is_a_clear_error(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")
    rec = start_recorder(ros_env(), blocker / "bag")
    rec.wait(timeout=30)
    _, err = rec.communicate()
    assert rec.returncode == 2
    assert "cannot create the directory" in err and str(blocker) in err and "Traceback" not in err


def test_full_disk_is_a_clear_error(tmp_path):
    """The file-size limit (EFBIG) stands in for a full disk (ENOSPC): the same write failure path."""
    limit = 300_000

    def small_disk():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    env = ros_env()
    bag = tmp_path / "full"
    rec = start_recorder(env, bag, "regex:=^/bagtest/", preexec_fn=small_disk)
    pub = spawn([PY, PUBLISHER, "--topics", "4", "--count", "20000", "--rate", "2000"], env)
    try:
        rec.wait(timeout=60)
    finally:
        pub.kill()
        pub.communicate()
    _, err = rec.communicate()
    assert rec.returncode == 2, err
    assert "file size limit" in err and str(bag) in err and "Traceback" not in err
