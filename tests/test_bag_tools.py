"""`pcaif bag` from-dataset, info, export, plot, play, and the errors on bad bags: real files,
real processes."""

from __future__ import annotations

import csv
import json
import re
import shutil
import subprocess
import time

import numpy as np
import pytest

from bag_support import (
    ROOT,
    cleanup,
    pcaif,
    publish,
    ros_env,
    spawn,
    start_recorder,
    stop,
)

pytestmark = pytest.mark.graph  # several of these start ROS 2 processes



@pytest.fixture(autouse=True)
def _end_processes():
    yield
    cleanup()


@pytest.fixture(scope="module")
def demo_bag(tmp_path_factory, data_path):
    out = tmp_path_factory.mktemp("demo") / "abc"
    r = pcaif("bag", "from-dataset", "--letters", "a,b,c", "--per-letter", "2", "--out", out, "--data", data_path)
    assert r.returncode == 0, r.stderr
    assert "6 episodes" in r.stdout
    return out


@pytest.fixture(scope="module")
def recorded_bag(tmp_path_factory):
    """A bag recorded from a publisher process (4 topics × 200 messages)."""
    env = ros_env()
    out = tmp_path_factory.mktemp("rec") / "pub"
    rec = start_recorder(env, out, "regex:=^/bagtest/")
    publish(env, "--topics", 4, "--count", 200, "--rate", 400)
    code, _, err = stop(rec)
    assert code == 0, err
    return out


def test_from_dataset_round_trip(demo_bag, data_path):
    from pcaif_bag.bagio import Bag, episodes
    from pcaif_bag.dataset import dataset_trajectories
    from pcaif_bag.inspection import episode_series
    from pcaif_bag.recorded_episodes import recorded_episodes, restamp, stamp_of

    want = dataset_trajectories(("a", "b", "c"), data_path, per_letter=2)
    with Bag(demo_bag) as bag:
        assert bag.topics == {"/pcaif/episode/start": "std_msgs/msg/String",
                              "/pcaif/visual/teacher": "geometry_msgs/msg/PointStamped"}
        eps = episodes(bag)
        assert [e["letter"] for e in eps] == ["a", "a", "b", "b", "c", "c"]
        assert [e["episode"] for e in eps] == list(range(6))
        series = episode_series(bag, ["teacher"])
        # what the lockstep replay plays: per start request, its 60 steps of one teacher point each
        replayed = recorded_episodes(bag, "/pcaif/episode/start", {"/pcaif/visual/teacher"}, None, pytest.fail)
        assert [e.label.split()[0] for e in replayed] == ["a", "a", "b", "b", "c", "c"]
        assert all(len(e.steps) == 60 and all(len(step) == 1 for step in e.steps) for e in replayed)
        first = replayed[0].steps[0][0]
        moved = restamp(first.data, 12_345_000_000_007)
        assert stamp_of(moved) == 12_345_000_000_007 and moved[12:] == bytes(first.data)[12:]
        np.testing.assert_array_equal([stamp_of(step[0].data) for step in replayed[1].steps], series[1]["stamps"])
    for (letter, traj), e in zip(want, series):
        assert e["letter"] == letter
        assert e["teacher"].shape == (60, 2)
        np.testing.assert_array_equal(e["teacher"], traj)  # exact: float64 through CDR
        assert np.all(np.diff(e["stamps"]) > 0)


def test_info_reports_topics_counts_episodes_letters(demo_bag, recorded_bag):
    r = pcaif("bag", "info", demo_bag, "--json")
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    assert info["letters"] == ["a", "b", "c"] and len(info["episodes"]) == 6
    counts = {t["topic"]: t["count"] for t in info["topics"]}
    assert counts == {"/pcaif/episode/start": 6, "/pcaif/visual/teacher": 360}
    assert info["messages"] == 366 and info["duration_s"] > 0 and info["storage"] == "mcap"
    r = pcaif("bag", "info", recorded_bag)
    assert r.returncode == 0, r.stderr
    assert "messages:  800" in r.stdout and "/bagtest/t3" in r.stdout and "visualization_msgs/msg/Marker" in r.stdout


@pytest.mark.parametrize("fmt", ["csv", "npz"])
def test_export_matches_the_bag(demo_bag, recorded_bag, tmp_path, fmt, data_path):
    from pcaif_bag.dataset import dataset_trajectories

    out = tmp_path / "export"
    r = pcaif("bag", "export", demo_bag, "--format", fmt, "--out", out)
    assert r.returncode == 0, r.stderr
    index = json.loads((out / "index.json").read_text())["topics"]
    teacher = out / index["/pcaif/visual/teacher"]["file"]
    if fmt == "csv":
        with teacher.open() as f:
            rows = list(csv.DictReader(f))
        xy = np.array([[float(r["point.x"]), float(r["point.y"])] for r in rows])
        stamps = np.array([int(r["stamp_ns"]) for r in rows])
    else:
        d = np.load(teacher)
        xy = np.stack([d["point.x"], d["point.y"]], axis=1)
        stamps = d["stamp_ns"]
    want = np.concatenate([t for _, t in dataset_trajectories(("a", "b", "c"), data_path, per_letter=2)])
    np.testing.assert_array_equal(xy, want)
    assert np.all(np.diff(stamps) > 0)
    # variable-length fields (Marker points) are padded; a second export into the same place is refused
    r = pcaif("bag", "export", recorded_bag, "--format", fmt, "--out", tmp_path / "rec")
    assert r.returncode == 0, r.stderr
    idx = json.loads((tmp_path / "rec" / "index.json").read_text())["topics"]
    assert idx["/bagtest/t3"]["messages"] == 200 and "points[4].x" in idx["/bagtest/t3"]["columns"]
    r = pcaif("bag", "export", recorded_bag, "--format", fmt, "--out", tmp_path / "rec")
    assert r.returncode == 2 and "refusing to overwrite" in r.stderr


def test_plot_writes_a_figure(demo_bag, tmp_path):
    fig = tmp_path / "fig.png"
    r = pcaif("bag", "plot", demo_bag, "--out", fig)
    assert r.returncode == 0, r.stderr
    assert fig.stat().st_size > 10_000 and fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# -- errors ---------------------------------------------------------------------------------------------
def _fails_clearly(r, *needles):
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    assert "Traceback" not in r.stderr, r.stderr
    for n in needles:
        assert str(n) in r.stderr, (n, r.stderr)


def test_truncated_bag(demo_bag, tmp_path):
    bag = tmp_path / "cut"
    shutil.copytree(demo_bag, bag)
    f = bag / "abc.mcap"
    data = f.read_bytes()
    f.write_bytes(data[: len(data) // 2])
    for cmd in ("info", "export", "plot", "play"):
        extra = ["--out", tmp_path / f"o_{cmd}"] if cmd in ("export", "plot") else []
        _fails_clearly(pcaif("bag", cmd, bag, *extra), f, "truncated")


def test_corrupt_bag(demo_bag, tmp_path):
    bag = tmp_path / "corrupt"
    shutil.copytree(demo_bag, bag)
    f = bag / "abc.mcap"
    data = bytearray(f.read_bytes())
    data[200:4000] = b"\xff" * 3800  # inside the first chunk, footer intact
    f.write_bytes(bytes(data))
    for cmd in ("info", "export", "play"):
        extra = ["--out", tmp_path / f"o_{cmd}"] if cmd == "export" else []
        r = pcaif("bag", cmd, bag, *extra)
        # the file and the byte offset of the damage, not the MCAP reader's internal exception
        _fails_clearly(r, f"{f}: corrupt MCAP data after 0 messages: in the chunk at byte ", " (opcode 0xff) claims ")
        assert "ssize_t" not in r.stderr and "OverflowError" not in r.stderr, r.stderr
        assert not (tmp_path / f"o_{cmd}").exists() or not any((tmp_path / f"o_{cmd}").iterdir())
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: [not, a, mapping")
    _fails_clearly(pcaif("bag", "info", bag), bag / "metadata.yaml")
    (bag / "metadata.yaml").unlink()
    _fails_clearly(pcaif("bag", "info", bag), "metadata.yaml", "never finalised")


def test_bag_without_the_expected_topics(recorded_bag, tmp_path):
    _fails_clearly(pcaif("bag", "plot", recorded_bag, "--out", tmp_path / "f.png"), recorded_bag, "no episodes")
    _fails_clearly(pcaif("bag", "play", recorded_bag, "--topics", "/nope"), recorded_bag, "/nope")
    _fails_clearly(pcaif("bag", "play", recorded_bag, "--lockstep"), recorded_bag, "episode/start")


def test_unknown_message_type(tmp_path):
    from rosbags.rosbag2 import Writer

    bad = tmp_path / "unknown"
    with Writer(bad, version=9) as w:  # sqlite3, a type nobody defines, with a broken definition
        c = w.add_connection("/x", "nosuch_msgs/msg/Thing", msgdef="this is not ; a definition [", rihs01="RIHS01_00")
        w.write(c, 1, b"\x00\x01\x00\x00\x01\x02\x03\x04")
    _fails_clearly(pcaif("bag", "info", bad), "unknown message type", "nosuch_msgs/msg/Thing", bad)
    # a type that the bag defines but no Python package provides: readable, but cannot be replayed
    good_def = tmp_path / "defined"
    with Writer(good_def, version=9) as w:
        c = w.add_connection("/y", "mine_msgs/msg/Pair", msgdef="float64 a\nfloat64 b\n", rihs01="RIHS01_00")
        import struct

        w.write(c, 1, b"\x00\x01\x00\x00" + struct.pack("<dd", 1.5, -2.0))
    r = pcaif("bag", "export", good_def, "--format", "csv", "--out", tmp_path / "e")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "e" / "y.csv").read_text().splitlines()[1] == "1,1.5,-2.0"
    _fails_clearly(pcaif("bag", "play", good_def), "unknown message type", "mine_msgs/msg/Pair")


# -- play -----------------------------------------------------------------------------------------------
def _bag_bytes(path):
    from rosbags.rosbag2 import Reader

    out: dict[str, list[bytes]] = {}
    with Reader(path) as r:
        for c, _ts, d in r.messages():
            out.setdefault(c.topic, []).append(bytes(d))
    return out


def test_play_fast_with_selection_and_remap_rerecorded(recorded_bag, tmp_path):
    """play → a recorder in another process: the selected topics arrive unchanged, remapped."""
    env = ros_env()
    again = tmp_path / "again"
    rec = start_recorder(env, again, "regex:=^/(bagtest|moved)/")
    r = pcaif("bag", "play", recorded_bag, "--fast", "--topics", "/bagtest/t0", "/bagtest/t3",
              "--remap", "/bagtest/t3:=/moved/t3", "--wait-for", "/bagtest/t0", "/bagtest/t3", "--wait-subscribers", "20",
              "--json", env=env)
    code, _, err = stop(rec)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["published"] == {"/bagtest/t0": 200, "/moved/t3": 200}
    assert code == 0, err
    orig, replay = _bag_bytes(recorded_bag), _bag_bytes(again)
    assert sorted(replay) == ["/bagtest/t0", "/moved/t3"]
    assert replay["/bagtest/t0"] == orig["/bagtest/t0"] and replay["/moved/t3"] == orig["/bagtest/t3"]


def test_play_keeps_the_original_timing_scaled_by_rate(recorded_bag, tmp_path):
    from pcaif_bag.bagio import Bag

    with Bag(recorded_bag) as b:
        span = b.duration / 1e9
    assert span > 0.4
    env = ros_env()
    again = tmp_path / "timed"
    rec = start_recorder(env, again, "topics:=['/bagtest/t1']")
    t0 = time.monotonic()
    r = pcaif("bag", "play", recorded_bag, "--rate", "2", "--topics", "/bagtest/t1", "--wait-for", "/bagtest/t1",
              "--wait-subscribers", "20", env=env)
    elapsed = time.monotonic() - t0
    code, _, err = stop(rec)
    assert span / 2 * 0.9 < elapsed < span / 2 + 25.0, (span, elapsed)  # plus start-up and discovery
    summary = r.stdout.strip()
    assert re.fullmatch(rf"pcaif bag play: \d+ messages on 1 topic from {re.escape(str(recorded_bag))} in [0-9.]+ s"
                        r"( \(of which [0-9.]+ s waiting for subscribers\))?", summary), summary
    assert r.returncode == 0 and code == 0, (r.stderr, err)
    with Bag(recorded_bag) as a, Bag(again) as b:
        ta = np.array([m.timestamp for m in a.messages(["/bagtest/t1"])]) / 1e9
        tb = np.array([m.timestamp for m in b.messages(["/bagtest/t1"])]) / 1e9
    assert len(tb) == len(ta)
    np.testing.assert_allclose(tb - tb[0], (ta - ta[0]) / 2, atol=0.05)  # the timing, halved


def test_play_step_by_step(recorded_bag, tmp_path):
    env = ros_env()
    again = tmp_path / "steps"
    # through the project's ros2 shim: `ros2 bag record` starts the recorder node
    rec = spawn([ROOT / "scripts" / "ros2", "bag", "record", "-o", again, "-s", "sqlite3", "/bagtest/t2"], env)
    r = pcaif("bag", "play", recorded_bag, "--step", "--topics", "/bagtest/t2", "--wait-for", "/bagtest/t2",
              "--wait-subscribers", "20", "--json", env=env, input="\n" * 7)
    code, _, err = stop(rec)
    assert r.returncode == 0 and code == 0, (r.stderr, err)
    assert json.loads(r.stdout)["messages"] == 7
    assert _bag_bytes(again)["/bagtest/t2"] == _bag_bytes(recorded_bag)["/bagtest/t2"][:7]
    r = subprocess.run([ROOT / "scripts" / "ros2", "bag", "info", again], capture_output=True, text=True, env=env)
    assert r.returncode == 0 and "sqlite3" in r.stdout and "messages:  7" in r.stdout, r.stdout + r.stderr


def test_play_waits_only_for_the_subscribers_it_expects(demo_bag, recorded_bag):
    """Played into an empty graph: topics outside the table are published at once; episode/start
    and the teacher stream, which the table says the arm and the visual node read, are waited for
    the documented 2 s and named in the one-line summary. Either way every message is published and the exit is 0."""
    from pcaif_bag.play_wait import TIMED_WAIT

    env = ros_env()
    r = pcaif("bag", "play", recorded_bag, "--fast", env=env)
    assert r.returncode == 0, r.stderr
    assert re.fullmatch(rf"pcaif bag play: 800 messages on 4 topics from {re.escape(str(recorded_bag))} in [0-9.]+ s",
                        r.stdout.strip()), r.stdout
    r = pcaif("bag", "play", demo_bag, "--fast", env=env)
    assert r.returncode == 0, r.stderr
    m = re.fullmatch(rf"pcaif bag play: (\d+) messages on 2 topics from {re.escape(str(demo_bag))} in [0-9.]+ s "
                     r"\(of which ([0-9.]+) s waiting for subscribers\); nobody subscribed to /pcaif/episode/start, "
                     r"/pcaif/visual/teacher",
                     r.stdout.strip())
    assert m, r.stdout
    assert int(m.group(1)) == 6 * 60 + 6 and TIMED_WAIT <= float(m.group(2)) < TIMED_WAIT + 1.0, r.stdout
    assert "no subscriber after 2.0 s on ['/pcaif/episode/start', '/pcaif/visual/teacher']: publishing anyway" in r.stderr


def test_info_marks_interrupted_and_aborted_episodes(tmp_path):
    """A graph bag whose recording stopped within its third episode, the second aborted: `bag info`
    counts them as such (from the arm's done / aborted events on episode/status)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    from pcaif_ros.episodes import EpisodeInfo
    from pcaif_ros.status import StatusEvent, StatusMessage

    store = get_typestore(Stores.ROS2_JAZZY)
    String = store.types["std_msgs/msg/String"]
    path = tmp_path / "cut_short"
    with Writer(path, version=8, storage_plugin=StoragePlugin.MCAP) as w:
        begin = w.add_connection("/pcaif/episode/begin", "std_msgs/msg/String", typestore=store)
        status = w.add_connection("/pcaif/episode/status", "std_msgs/msg/String", typestore=store)
        t = 1_000_000_000

        def put(conn, text):
            nonlocal t
            t += 1_000_000
            w.write(conn, t, store.serialize_cdr(String(data=text), "std_msgs/msg/String"))

        for k, letter in enumerate("abc"):
            put(begin, EpisodeInfo(k, letter, 60, t, 16_666_667, "r1").to_json())
            if k == 0:
                put(status, StatusMessage.now("arm_sim", StatusEvent.DONE, "r1", episode=0, steps=60).to_json())
            if k == 1:
                put(status, StatusMessage.now("arm_sim", StatusEvent.ABORTED, "r1", episode=1,
                                              reason="episode 1 ('b') aborted at step 7: cancelled").to_json())
    r = pcaif("bag", "info", path)
    assert r.returncode == 0, r.stderr
    assert "episodes:  3 (1 interrupted, 1 aborted)  letters: a,b,c" in r.stdout, r.stdout
    assert "order: a b (aborted: episode 1 ('b') aborted at step 7: cancelled) c (interrupted)" in r.stdout, r.stdout
    info = json.loads(pcaif("bag", "info", path, "--json").stdout)
    assert [e["state"] for e in info["episodes"]] == ["complete", "aborted: episode 1 ('b') aborted at step 7: "
                                                      "cancelled", "interrupted"]
