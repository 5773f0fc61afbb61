"""The ``write`` action (pcaif_interfaces/action/WriteLetter) served by the episode server beside
the four node processes: a goal writes a letter with one feedback per step and a result equal to
what the topic protocol carries (the controller's summary, ‖eₜ‖², the visual causes); a cancel
stops the arm mid-episode; bad goals end at once naming the problem, with no episode begun; and
``pcaif graph run`` writes its letters as goals."""

from __future__ import annotations

import json
import math
import subprocess
import time

import numpy as np
import pytest
from action_msgs.msg import GoalStatus

from pcaif_model.paths import default_model
from pcaif_ros.status import StatusEvent

from bag_support import PY, ROOT, ros_env
from graph_util import running_graph

pytestmark = pytest.mark.graph

LETTERS = "abc"


@pytest.fixture(scope="module")
def graph(tmp_path_factory):
    """The four nodes (shipped a, b, c models; the visual node recognises, the arm paced at 100
    steps/s so that a cancel lands mid-episode), the episode server, and a client with a writer."""
    from pcaif_graph.writer import LetterWriter, start_episode_server

    tmp = tmp_path_factory.mktemp("write")
    params = {"visual_pcrnn": {"model": str(default_model("visual", LETTERS)), "mode": "infer"},
              "motor_pcrnn": {"model": str(default_model("motor", LETTERS))}, "aif_controller": {"alpha_m": 0.0},
              "arm_sim": {"rate": 100.0}}
    with running_graph(params, tmp, listen=("error_sq", "c_v")) as (procs, client):
        start_episode_server(procs, client, LETTERS, prefer_install=False)
        client.writer = LetterWriter(client)
        client.writer.wait_ready(procs, 30.0)
        yield procs, client
    codes = procs.exit_codes
    assert codes == {n: 0 for n in codes}, codes  # every node and the server ended cleanly
    assert all(p.poll() is not None for p in procs.procs.values())


def test_a_goal_writes_the_letter_with_feedback_and_the_topics_numbers(graph):
    from pcaif_graph.run import recognition

    procs, client = graph
    client.steps = 30
    r = client.run_episode("b", 7, procs)
    assert r.ok, r.reason
    res, fb = r.result, client.writer.feedback
    assert client.writer.status == GoalStatus.STATUS_SUCCEEDED and res.aborted_reason == ""
    assert res.episode == 7 and res.steps == r.steps == 30
    # one feedback per step, exactly once, in order, all before the result, carrying the step's ‖eₜ‖
    # and the visual node's belief
    assert [f.step for f in fb] == list(range(30)) and res.feedback_sent == 30 and client.writer.missing == 0
    np.testing.assert_array_equal([f.sensory_error for f in fb], np.sqrt(r.signals["error_sq"][:, 0]))
    c = r.signals["c_v"]
    assert [f.recognized for f in fb] == [LETTERS[k] for k in c.argmax(1)]
    np.testing.assert_array_equal([f.recognized_prob for f in fb], c.max(1))
    # the result: the controller's summary and the recognition the runner computes from the causes
    assert res.tracking_error == r.summary["tracking_error"]
    assert res.tracking_error == pytest.approx(np.mean(np.sqrt(r.signals["error_sq"][:, 0])), abs=1e-12)
    rec = recognition([r], tuple(LETTERS))["recognition"][0]
    assert (res.recognized, res.recognized_prob, res.first_right_step) == (
        rec["recognized"], rec["recognized_prob"], rec["first_right_step"])
    assert res.recognized == "b"


def test_a_cancelled_goal_stops_the_arm_mid_episode(graph):
    procs, client = graph
    writer = client.writer
    begins = len(client.begins)
    writer.send("a", 8, steps=600)  # 6 s at 100 steps/s
    deadline = time.monotonic() + 30
    while len(writer.feedback) < 5:
        assert time.monotonic() < deadline, "no feedback"
        client.spin_for(0.02)
    writer.cancel()
    res = writer.wait(15.0)
    assert res is not None and writer.status == GoalStatus.STATUS_CANCELED
    assert "cancelled" in res.aborted_reason and res.episode == 8
    assert 5 <= res.steps < 600 and math.isnan(res.tracking_error)
    # every step's feedback up to the cancel, once, in order, before the result
    assert [f.step for f in writer.feedback] == list(range(res.feedback_sent)) and writer.missing == 0
    assert 5 <= res.feedback_sent <= res.steps
    aborted = [e for e in client.events if e.event is StatusEvent.ABORTED and e.node == "arm_sim" and e.episode == 8]
    assert aborted and "cancelled" in aborted[0]["reason"]
    assert len(client.begins) == begins + 1
    # the graph writes the next letter as usual
    client.steps = 20
    r = client.run_episode("c", 9, procs)
    assert r.ok and r.result.steps == 20 and r.result.aborted_reason == "", r.reason


def test_a_client_busy_while_the_goal_ends_gets_every_feedback_before_the_result(graph):
    """The race of issue 19: the client does not spin while the episode runs, so when it next does
    the result and the feedback are all waiting together. rclpy's action client takes the result
    first and forgets the goal's feedback callback (up to 7 of 40 steps were lost this way on a
    loaded machine); the writer still delivers every step's feedback, once, in order, then the
    result."""
    procs, client = graph
    writer = client.writer
    writer.send("c", 11, steps=30)
    deadline = time.monotonic() + 30
    while not writer.accepted:  # accepted, and the result asked for
        assert writer.poll() is None and time.monotonic() < deadline, "the goal was not accepted"
        client.spin_for(0.005)
    before = len(writer.feedback)
    log = procs.log_dir / "episode_server.log"
    while "episode 11 'c': 30 steps" not in log.read_text():  # the server ended the goal; the client is busy
        assert time.monotonic() < deadline, log.read_text()[-2000:]
        time.sleep(0.02)  # polling the server's log: the client must not spin
    assert before < 30, "the client had every feedback before the result was sent: the race was not exercised"
    res = writer.wait(30.0)
    assert res is not None and writer.status == GoalStatus.STATUS_SUCCEEDED and res.aborted_reason == ""
    assert [f.step for f in writer.feedback] == list(range(30)) and res.feedback_sent == 30 and writer.missing == 0


@pytest.mark.parametrize("letter, steps, episode, why", [
    ("z", 60, -1, "letter 'z' is not among the letters the graph's models know (abc)"),
    ("ab", 60, -1, "letter 'ab' is not a letter of the data set"),
    ("", 60, -1, "letter '' is not a letter of the data set"),
    ("a", 0, -1, "steps must be > 0, got 0"),
    ("a", -3, -1, "steps must be > 0, got -3"),
    ("a", 60, -2, "episode must be ≥ 0 (or -1: the arm's next), got -2"),
])
def test_a_bad_goal_is_refused_naming_the_problem(graph, letter, steps, episode, why):
    procs, client = graph
    begins = len(client.begins)
    client.writer.send(letter, None if episode == -1 else episode, steps)
    res = client.writer.wait(15.0)
    assert res is not None and client.writer.status == GoalStatus.STATUS_ABORTED
    assert res.aborted_reason.startswith("goal refused: ") and why in res.aborted_reason, res.aborted_reason
    assert res.episode == -1 and res.steps == 0 and res.feedback_sent == 0 and client.writer.feedback == []
    client.spin_for(0.3)
    assert len(client.begins) == begins  # no episode began
    assert not procs.dead()


def test_pcaif_graph_run_writes_its_letters_as_goals(tmp_path):
    """The runner's metrics carry each goal's result; it equals the recognition computed from the
    listened causes and the controller's tracking error."""
    r = subprocess.run([PY, "-m", "pcaif_apps.cli", "graph", "run", "--letters", "ac", "--recognize", "--steps", "40",
                        "--metrics", str(tmp_path / "m.json"), "--log-dir", str(tmp_path / "logs")],
                       env=ros_env(), capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 0, r.stdout + r.stderr
    m = json.loads((tmp_path / "m.json").read_text())
    for pe, rec in zip(m["per_episode"], m["recognition"]):
        g = pe["goal_result"]
        assert g["aborted_reason"] == "" and g["steps"] == 40 == pe["steps"]
        assert g["tracking_error"] == pe["tracking_error"]
        assert (g["recognized"], g["recognized_prob"], g["first_right_step"]) == (
            rec["recognized"], rec["recognized_prob"], rec["first_right_step"])
    assert "episode_server" in (tmp_path / "logs" / "episode_server.log").read_text()
    assert f"recognised '{m['recognition'][0]['recognized']}'" in r.stderr
