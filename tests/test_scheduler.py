"""The step scheduler without ROS: which input runs a step, which is stale or foreign, when an
episode begins, ends or times out (pcaif_ros/scheduler.py), on a hand-driven clock. The REALTIME
policy's tests: tests/test_realtime_scheduler.py."""

from __future__ import annotations

import subprocess
import sys

import pytest

from pcaif_ros.episodes import EpisodeInfo
from pcaif_ros.scheduler import AwaitedSteps, JoinedSteps, Policy, Verdict

pytestmark = pytest.mark.unit


class Clock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


FIRST = EpisodeInfo(episode=0, letter="a", steps=3, stamp0_ns=1_000, dt_ns=10)
SECOND = EpisodeInfo(episode=1, letter="b", steps=2, stamp0_ns=1_030, dt_ns=10)


@pytest.mark.parametrize("module", ["pcaif_ros.scheduler", "pcaif_ros.clocked_body"])
def test_the_scheduler_and_the_body_side_load_no_ros(module):
    code = (f"import sys, {module}; "
            "print(sorted(m for m in sys.modules if m.startswith(('rclpy', 'rosidl')) or m.endswith('_msgs')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]", out


def test_an_awaiting_node_runs_only_the_awaited_step_and_ends_the_episode():
    clock = Clock()
    s = AwaitedSteps("m_star", timeout=2.0, clock=clock)
    assert s.offer(1_000).verdict is Verdict.FOREIGN  # before any episode: no stamp of the graph
    s.begin(FIRST)
    assert s.awaited() == 1_000 and s.running
    adm = s.offer(1_000)
    assert adm.verdict is Verdict.READY and adm.step == 0 and adm.key == "m_star"
    assert s.advance() is None and s.awaited() == 1_010
    late = s.offer(1_000)  # a duplicate of the step just run
    assert late.verdict is Verdict.STALE
    ahead = s.offer(1_020)  # the lockstep has not got there: nobody in the graph can have sent it
    assert ahead.verdict is Verdict.FOREIGN and ahead.reason == "stamp 1020 is no step of this node's episodes so far"
    assert s.offer(1_015).verdict is Verdict.FOREIGN  # off the grid
    assert s.offer(1_010).verdict is Verdict.READY and s.advance() is None
    assert s.offer(1_020).step == 2
    assert s.advance() == FIRST and not s.running  # the last step ends the episode
    assert s.offer(1_020).verdict is Verdict.STALE and s.offer(1_030).verdict is Verdict.FOREIGN


def test_an_awaiting_node_times_out_once_and_a_new_begin_drops_the_running_episode():
    clock = Clock()
    s = AwaitedSteps("target", timeout=2.0, clock=clock)
    s.begin(FIRST)
    s.offer(1_000)
    s.advance()
    clock.now += 1.9
    assert s.overdue() is None
    s.touch()  # progress (the arm's tick): counts from now
    clock.now += 1.9
    assert s.overdue() is None
    clock.now += 0.2
    assert s.overdue() == (FIRST, 1) and not s.running
    assert s.overdue() is None  # reported once
    assert s.offer(1_010).verdict is Verdict.STALE  # the aborted episode's leftover
    s.begin(FIRST)
    s.begin(SECOND)  # the first is dropped
    assert s.t == 0 and s.offer(1_030).verdict is Verdict.READY and s.abort() == (SECOND, 0)
    assert s.abort() is None


def test_a_joining_node_completes_steps_by_stamp_and_holds_inputs_ahead_of_their_begin():
    clock = Clock()
    s = JoinedSteps(("o_v", "m", "p"), timeout=1.5, clock=clock)
    assert s.offer("p", 1_000, "p0").verdict is Verdict.WAITING  # before the begin: held
    assert s.offer("m", 1_000, "m0").verdict is Verdict.WAITING
    assert s.starts_episode(1_000)  # the first step past every episode so far
    ready = s.offer("o_v", 1_000, "v0")
    assert ready.verdict is Verdict.READY and ready.inputs == {"p": "p0", "m": "m0", "o_v": "v0"}
    assert ready.step is None  # its episode's begin has not come: the step index is not known yet
    assert s.ran(1_000, 4.0, True) is None and s.tracking.holding  # counted once its begin comes
    assert s.offer("p", 1_005, "x").verdict is Verdict.WAITING  # not yet known to be off the grid
    dropped, done = s.begin(FIRST)
    assert done is None and s.tracking.tally.steps == 1
    assert [(a.verdict, a.key, a.reason) for a in dropped] == [
        (Verdict.FOREIGN, "p", "stamp 1005 is no step of episode 0 or before")]
    again = s.offer("o_v", 1_000, "v0")
    assert again.verdict is Verdict.FOREIGN and again.reason == "stamp 1000 is no step of episode 0 still to control"
    assert s.offer("m", 1_015, "x").verdict is Verdict.FOREIGN  # off the grid
    assert s.offer("m", 1_010, "m1").verdict is Verdict.WAITING
    dup = s.offer("m", 1_010, "m1")
    assert dup.verdict is Verdict.FOREIGN and dup.reason == "two 'm' messages with stamp 1010"
    s.offer("p", 1_010, "p1")
    assert s.offer("o_v", 1_010, "v1").step == 1 and not s.starts_episode(1_010)
    assert s.ran(1_010, 1.0, False) is None
    for key in ("o_v", "m", "p"):
        s.offer(key, 1_020, key)
    done = s.ran(1_020, 1.0, False)
    assert done is not None and done.steps == 3 and done.summary()["active_fraction"] == pytest.approx(1 / 3)
    # an input of the next episode before its begin waits; a late one of the last is stale
    assert s.offer("p", 1_030, "p0").verdict is Verdict.WAITING
    dropped, done = s.begin(SECOND)
    assert dropped == [] and done is None and s.starts_episode(1_030)
    assert s.offer("m", 1_020, "late").verdict is Verdict.STALE


def test_a_joining_node_reports_a_step_missing_inputs_once_and_is_busy_while_inputs_come():
    clock = Clock()
    s = JoinedSteps(("o_v", "m", "p"), timeout=1.5, clock=clock)
    assert s.busy(held=False) is None
    s.begin(FIRST)
    s.offer("p", 1_000, "p0")
    assert s.busy(held=False) == "a step is in progress (episode 0 or the next)"
    clock.now += 1.6
    assert s.busy(held=False) is None  # inputs silent for longer than the timeout hold nothing back
    (late,) = s.overdue()
    assert late.stamp == 1_000 and late.step == 0 and late.episode == FIRST
    assert late.have == ("p",) and late.missing == ("o_v", "m")
    assert s.overdue() == []  # once
    s.offer("o_v", 1_000, "v0")
    assert s.offer("m", 1_000, "m0").verdict is Verdict.READY  # a late input still completes the step
    s.ran(1_000, 0.0, False)
    assert s.busy(held=False) == "episode 0 is running (step 1 of 3)"
    assert s.busy(held=True) == "a step is in progress (episode 0 or the next)"
    assert s.feedback("pen", 1_000).verdict is Verdict.STALE
    assert s.feedback("pen", 7).reason == "stamp 7 is no step this controller commanded"


def test_policies():
    assert Policy.parse("lockstep") is Policy.LOCKSTEP and Policy.parse("realtime") is Policy.REALTIME
    with pytest.raises(ValueError, match="clock must be one of lockstep, realtime, got 'wall'"):
        Policy.parse("wall")
    assert AwaitedSteps("m_star", 1.0, Policy.REALTIME).policy is Policy.REALTIME
