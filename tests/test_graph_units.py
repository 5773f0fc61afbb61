"""The shared parts of the graph without processes: the topic table, message validation, the
exact-stamp join, episode stamps, the controller's per-episode tally, the readiness condition."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest

from pcaif_apps.cli import main
from pcaif_ros import topics

from graph_util import assert_nothing_left

ROOT = Path(__file__).resolve().parents[1]
STANDARD = ("std_msgs/", "geometry_msgs/", "sensor_msgs/", "visualization_msgs/", "diagnostic_msgs/")


def test_topic_table_covers_every_signal_with_standard_relative_topics():
    from pcaif_model.episode import TRACE_SIGNALS

    traced = {t.trace for t in topics.TOPICS if t.trace}
    assert traced == set(TRACE_SIGNALS), set(TRACE_SIGNALS) ^ traced
    names = [t.name for t in topics.TOPICS]
    assert len(set(names)) == len(names)
    for t in topics.TOPICS:
        # relative names, but /diagnostics: the ROS convention's one absolute topic (diagnostic aggregators read it)
        assert (not t.name.startswith("/") or t.name == "/diagnostics") and t.type.startswith(STANDARD), t
        assert t.type.count("/") == 2 and t.pkg and t.msg
    assert topics.resolve("arm/pen", "/pcaif") == "/pcaif/arm/pen" == topics.resolve("arm/pen", "pcaif/")
    assert topics.resolve("arm/pen", "") == "/arm/pen"
    full = dict(topics.graph_topics("/left"))
    assert full["/left/visual/prediction"] == "geometry_msgs/msg/PointStamped"
    assert "/left/visual/teacher" not in full
    assert {"visual_marker", "pen_marker"} <= set(topics.BY_KEY)


def test_readme_table_is_the_generated_one():
    readme = (ROOT / "src" / "pcaif_graph" / "README.md").read_text()
    assert topics.markdown_table() in readme, "regenerate the table: pcaif graph topics"


def test_messages_are_validated_before_use():
    from geometry_msgs.msg import PointStamped
    from sensor_msgs.msg import JointState

    from pcaif_ros.cdr import read_joint_state, read_point
    from pcaif_ros.convert import (
        PointOut,
        Rejected,
        VectorOut,
        point_in,
        stamp_ns,
        to_time,
        vector_in,
    )

    names = ["shoulder", "elbow", "wrist"]
    out = read_joint_state(VectorOut(names).fill(to_time(123_000_000_456), np.array([0.1, -0.2, 0.3])))
    np.testing.assert_array_equal(vector_in(out, 3, "m", names), [0.1, -0.2, 0.3])
    assert stamp_ns(out.header.stamp) == 123_000_000_456
    with pytest.raises(Rejected, match="has 2 values, expected 3"):
        vector_in(JointState(position=[1.0, 2.0]), 3, "m")
    with pytest.raises(Rejected, match="non-finite"):
        vector_in(JointState(position=[1.0, math.nan, 2.0]), 3, "m")
    with pytest.raises(Rejected, match="names"):
        vector_in(JointState(name=["a", "b", "c"], position=[1.0, 2.0, 3.0]), 3, "m", names)
    p = read_point(PointOut().fill(to_time(5), np.array([1.5, -2.0])))
    np.testing.assert_array_equal(point_in(p, "o_v"), [1.5, -2.0])
    bad = PointStamped()
    bad.point.y = math.inf
    with pytest.raises(Rejected, match="non-finite"):
        point_in(bad, "o_v")
    bad = PointStamped()
    bad.point.z = 1.0
    with pytest.raises(Rejected, match="z = 1.0"):
        point_in(bad, "o_v")


def test_a_line_strip_sent_from_the_middle_of_an_episode_holds_the_whole_line():
    from pcaif_ros.convert import LineStripOut, to_stamp

    line = LineStripOut("pen_trace", 1, (0.9, 0.2, 0.1))
    xy = np.array([[0.0, 1.0], [2.0, 3.0], [4.0, 5.0]])
    line.append(xy[0])
    line.append(xy[1])  # no reader yet: kept as numbers
    first = line.message(to_stamp(7))
    assert [(p.x, p.y, p.z) for p in first.points] == [(0.0, 1.0, 0.0), (2.0, 3.0, 0.0)]
    line.append(xy[2])
    msg = line.message(to_stamp(9))
    assert np.array_equal([[p.x, p.y] for p in msg.points], xy) and msg.header.stamp.nanosec == 9
    line.reset()
    assert list(line.message(to_stamp(10)).points) == []


def test_exact_stamp_join_and_timeouts():
    from pcaif_ros.join import StampJoin

    j = StampJoin(("o_v", "m", "p"))
    assert j.add("p", 10, "p10") is None
    assert j.add("o_v", 20, "v20") is None  # another step: no mix-up
    assert j.add("m", 10, "m10") is None
    assert j.add("o_v", 10, "v10") == {"p": "p10", "m": "m10", "o_v": "v10"}
    with pytest.raises(ValueError, match="two 'o_v' messages"):
        j.add("o_v", 20, "again")
    assert len(j) == 1
    time.sleep(0.02)
    (stamp, have, missing), = j.expired(0.01)
    assert stamp == 20 and have == ["o_v"] and missing == ["m", "p"]
    assert j.expired(0.01) == []  # reported once
    j.add("m", 20, "m20")
    assert j.add("p", 20, "p20") == {"o_v": "v20", "m": "m20", "p": "p20"}  # late inputs still complete it
    j.add("m", 5, 1)
    assert j.drop_before(6) == 1 and len(j) == 0
    j.add("m", 7, 1)
    time.sleep(0.02)
    assert j.expired(0.01, remove=True) and len(j) == 0


def test_episode_stamps_and_start_messages():
    from pcaif_ros.episodes import EpisodeInfo, EpisodeStamps, StartRequest

    info = EpisodeInfo(episode=3, letter="b", steps=60, stamp0_ns=1_000, dt_ns=10)
    assert info.stamp_of(0) == 1_000 and info.stamp_of(59) == 1_590 and info.end_ns == 1_600
    assert info.step_of(1_590) == 59 and info.step_of(1_600) is None and info.step_of(1_005) is None
    assert EpisodeInfo.from_json(info.to_json()) == info
    with pytest.raises(ValueError, match="malformed"):
        EpisodeInfo.from_json('{"episode": 1}')
    assert StartRequest.parse("a") == StartRequest("a") and StartRequest.parse(" c 12 ") == StartRequest("c", 12)
    assert StartRequest.parse("b 4 run=3f2a") == StartRequest("b", 4, "3f2a") == StartRequest.parse("b run=3f2a 4")
    for req in (StartRequest("a"), StartRequest("b", 4), StartRequest("c", 0, "ab_12-x")):
        assert StartRequest.parse(req.to_text()) == req
    for bad in ("", "ab", "a b", "a -1", "a 1 2", "a 1 run=", "a run=x run=y", "a run=bad/id"):
        with pytest.raises(ValueError):
            StartRequest.parse(bad)
    owned = EpisodeInfo(episode=0, letter="a", steps=3, stamp0_ns=0, dt_ns=1, run_id="r1")
    assert EpisodeInfo.from_json(owned.to_json()).run_id == "r1"
    # stamps a lockstep node may see: leftovers of its episodes are stale, anything else is foreign
    stamps = EpisodeStamps()
    assert stamps.foreign(1_000, None, 0)  # before any episode
    stamps.begin(info)
    assert not stamps.foreign(1_010, info, 3)  # an earlier step of the current episode
    assert stamps.foreign(1_050, info, 3) and stamps.foreign(1_015, info, 3)  # ahead of the lockstep; off the grid
    assert stamps.foreign(0, info, 3) and stamps.foreign(2_000, info, 3)
    later = EpisodeInfo(episode=4, letter="a", steps=60, stamp0_ns=5_000, dt_ns=10)
    stamps.begin(later)
    assert not stamps.foreign(1_590, later, 0) and stamps.foreign(1_595, later, 0)


def test_controller_tracking_counts_each_step_for_its_episode_and_holds_early_ones():
    """The controller's per-episode summary: mean ‖e‖, mean ‖e‖², fraction active, reported once
    at the episode's last step; steps controlled before their episode's begin arrived count for it."""
    from pcaif_ros.episodes import EpisodeInfo
    from pcaif_ros.tally import EpisodeTracking

    first = EpisodeInfo(episode=0, letter="a", steps=3, stamp0_ns=0, dt_ns=10)
    second = EpisodeInfo(episode=1, letter="b", steps=2, stamp0_ns=30, dt_ns=10)
    tr = EpisodeTracking()
    assert tr.begin(first) is None
    assert tr.account(first, 0, 4.0, True) is None and tr.account(first, 5, 1.0, True) is None  # 5: off the grid
    assert tr.account(first, 10, 1.0, False) is None
    assert tr.account(first, 30, 9.0, True) is None and tr.holding  # episode 1's first step, before its begin
    done = tr.account(first, 20, 0.0, False)
    assert done is not None and done.steps == 3
    assert done.summary() == pytest.approx({"tracking_error": 1.0, "mean_error_sq": 5 / 3, "active_fraction": 1 / 3})
    assert tr.begin(second) is None and not tr.holding and tr.tally.steps == 1  # the held step counted
    done = tr.account(second, 40, 16.0, False)
    assert done is not None and done.summary() == pytest.approx(
        {"tracking_error": 3.5, "mean_error_sq": 12.5, "active_fraction": 0.5})
    assert tr.account(second, 40, 16.0, False) is None  # reported once: a step more does not complete it again
    # an episode all of whose steps came before its begin is complete when the begin arrives
    third = EpisodeInfo(episode=2, letter="c", steps=2, stamp0_ns=50, dt_ns=10)
    assert tr.account(second, 50, 1.0, True) is None and tr.account(second, 60, 1.0, True) is None
    done = tr.begin(third)
    assert done is not None and done.steps == 2 and done.summary()["active_fraction"] == 1.0
    # an episode that never begins holds at most HELD_MAX steps
    for k in range(tr.HELD_MAX + 5):
        tr.account(third, 10**6 + 10 * k, 0.0, False)
    late = EpisodeInfo(episode=3, letter="a", steps=tr.HELD_MAX + 5, stamp0_ns=10**6, dt_ns=10)
    assert tr.begin(late) is None and tr.tally.steps == tr.HELD_MAX  # the 5 oldest were dropped


@pytest.mark.graph  # an rclpy context of its own
def test_the_graph_is_up_only_when_the_nodes_writers_have_matched_the_runner_too():
    """wait_for_graph's condition, on endpoint reports: a writer must count every reader the other
    nodes have on its topic and the runner's own (its begin and status readers, and what it listens to)."""
    from pcaif_graph.client import GraphClient
    from pcaif_ros.status import StatusEvent, StatusMessage

    client = GraphClient(listen=("pen",), domain_id=232, name="endpoint_units_client")
    try:
        def report(node, publishers, subscriptions):
            client.events.append(StatusMessage(node, StatusEvent.ENDPOINTS,
                                               {"publishers": publishers, "subscriptions": subscriptions}))

        begin, pen = "/pcaif/episode/begin", "/pcaif/arm/pen"
        report("arm_sim", {begin: 1, pen: 1}, {})
        report("visual_pcrnn", {}, {begin: 1})
        # the visual node's begin reader is matched on both sides, the runner's is not yet (its pen
        # reader is: the one reader of arm/pen)
        unmatched = client._unmatched_endpoints(("arm_sim", "visual_pcrnn"))
        assert unmatched == [f"arm_sim writes {begin} to 1 of 2 readers"], unmatched
        report("arm_sim", {begin: 2, pen: 0}, {})
        unmatched = client._unmatched_endpoints(("arm_sim", "visual_pcrnn"))
        assert unmatched == [f"arm_sim writes {pen} to 0 of 1 readers"], unmatched
        report("arm_sim", {begin: 2, pen: 1}, {})
        assert client._unmatched_endpoints(("arm_sim", "visual_pcrnn")) == []
        assert client._unmatched_endpoints(("arm_sim", "visual_pcrnn", "motor_pcrnn")) == [
            "motor_pcrnn: no endpoint report yet"]
    finally:
        client.close()


def test_user_params_files_are_merged_per_node(tmp_path):
    from pcaif_graph.params_file import merge_user_params

    f = tmp_path / "p.yaml"
    f.write_text("/**:\n  ros__parameters:\n    timeout: 3.0\n/pcaif/arm_sim:\n  ros__parameters:\n    sigma2: 0.4\n"
                 "visual_pcrnn:\n  ros__parameters:\n    mode: infer\n")
    declared = {"arm_sim": {"timeout", "sigma2", "steps"}, "visual_pcrnn": {"timeout", "mode"},
                "motor_pcrnn": {"timeout"}, "aif_controller": {"alpha_m"}}
    per = merge_user_params(str(f), declared)
    assert per["arm_sim"] == {"timeout": 3.0, "sigma2": 0.4}
    assert per["visual_pcrnn"] == {"timeout": 3.0, "mode": "infer"} and per["motor_pcrnn"] == {"timeout": 3.0}
    assert per["aif_controller"] == {}  # a /** value goes only to the nodes that declare it
    f.write_text("arm_sim: {steps: 3}\n")
    with pytest.raises(ValueError, match="no ros__parameters"):
        merge_user_params(str(f), declared)


def test_graph_run_names_letters_no_model_knows_before_starting_anything(capsys, tmp_path):
    """Letters outside the data set, or outside the motor model given, are refused with the letters
    named, before any node starts (exit 2)."""
    outputs = ["--log-dir", str(tmp_path / "logs"), "--bag", str(tmp_path / "bag"), "--metrics", str(tmp_path / "m.json")]
    assert main(["graph", "run", "--letters", "a,x", "--quiet", *outputs]) == 2
    assert "letters x are not letters of the data set" in capsys.readouterr().err
    assert_nothing_left(tmp_path / "logs", tmp_path / "bag", tmp_path / "m.json")
    assert main(["graph", "run", "--letters", "a,z", "--motor", str(ROOT / "models" / "motor_abc.npz"), "--quiet",
                 *outputs]) == 2
    assert "letters z are not among the motor model's abc" in capsys.readouterr().err
    assert_nothing_left(tmp_path / "logs", tmp_path / "bag", tmp_path / "m.json")


@pytest.mark.parametrize("value,why", [("nan", "the value must be a finite number"), (".inf", "the value must be a finite number"),
                                       ("-Infinity", "the value must be a finite number"), ("[", "not a YAML value")])
def test_a_set_value_that_no_node_can_take_is_refused_before_anything_starts(value, why, capsys, tmp_path):
    t0 = time.monotonic()
    outputs = ["--log-dir", str(tmp_path / "logs"), "--bag", str(tmp_path / "bag"), "--metrics", str(tmp_path / "m.json")]
    assert main(["graph", "run", "--letters", "a", "--set", f"aif_controller.alpha_m={value}", "--quiet", *outputs]) == 2
    err = capsys.readouterr().err
    assert f"--set aif_controller.alpha_m={value}: {why}" in err, err
    assert time.monotonic() - t0 < 5  # refused while parsing: no node was started and waited for
    assert_nothing_left(tmp_path / "logs", tmp_path / "bag", tmp_path / "m.json")
