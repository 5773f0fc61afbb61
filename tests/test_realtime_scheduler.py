"""The REALTIME policy without ROS, on a hand-driven wall clock (ns): the networks' and the
controller's deadlines (pcaif_ros/scheduler.py), the body's ticks, windows, latencies and misses
(pcaif_ros/clocked_body.py), the body run on a clock and late by a latency (pcaif_model/plant.py)."""

from __future__ import annotations

import numpy as np
import pytest

from pcaif_model.arm import Arm
from pcaif_model.episode import ArmSimulator
from pcaif_model.mujoco_body import MujocoBody, MujocoBodyConfig
from pcaif_model.plant import ClockedPlant, LateBody
from pcaif_ros.clocked_body import ClockedSteps
from pcaif_ros.episodes import EpisodeInfo
from pcaif_ros.scheduler import AwaitedSteps, JoinedSteps, Policy, Verdict

pytestmark = pytest.mark.unit

MS = 1_000_000
EP = EpisodeInfo(episode=0, letter="a", steps=4, stamp0_ns=1_000 * MS, dt_ns=10 * MS)  # steps at 1000, 1010, ... ms
NEXT = EpisodeInfo(episode=1, letter="b", steps=2, stamp0_ns=1_100 * MS, dt_ns=10 * MS)


class Wall:
    def __init__(self, ms: float = 990.0) -> None:
        self.ns = int(ms * MS)

    def at(self, ms: float) -> None:
        self.ns = int(ms * MS)

    def __call__(self) -> int:
        return self.ns


def test_a_network_runs_a_step_on_time_with_its_target_and_without_it_after_its_deadline():
    wall = Wall()
    s = AwaitedSteps("target", timeout=0.001, policy=Policy.REALTIME, wall=wall)
    s.begin(EP)
    wall.at(1_005)
    adm = s.offer(EP.stamp_of(0))  # step 0's target within its window: run with it
    assert adm.verdict is Verdict.READY and adm.step == 0
    s.advance()
    wall.at(1_019.9)
    assert s.due() is None  # step 1 is still in its window
    wall.at(1_020.1)
    missed = s.due()  # step 1's deadline (step 2's stamp) passed without its target: run it without
    assert missed is not None and missed.verdict is Verdict.MISSED and missed.step == 1 and s.misses == 1
    s.advance()
    assert s.offer(EP.stamp_of(1)).verdict is Verdict.STALE  # its target, late: not used
    wall.at(1_031)
    late = s.offer(EP.stamp_of(2))  # the target of step 2 after its deadline: the step runs without it
    assert late.verdict is Verdict.MISSED and late.step == 2 and s.misses == 2
    s.advance()
    assert s.overdue() is None  # no timeout abort in real time, however long the silence
    wall.at(1_100)
    last = s.due()  # the last step, missed too
    assert last is not None and last.step == 3 and s.misses == 3
    assert s.advance() == EP and not s.running
    s.begin(NEXT)
    assert s.misses == 0  # counted per episode


def test_the_lockstep_never_misses_whatever_the_clock():
    wall = Wall(5_000)
    s = AwaitedSteps("target", timeout=2.0, policy=Policy.LOCKSTEP, wall=wall)
    s.begin(EP)
    assert s.due() is None and s.offer(EP.stamp_of(0)).verdict is Verdict.READY
    j = JoinedSteps(("o_v", "m", "p"), timeout=1.0, wall=wall)
    j.begin(EP)
    assert j.due() == [] and j.offer("p", EP.stamp_of(0), 1).verdict is Verdict.WAITING


def test_the_controller_runs_a_late_step_on_the_latest_inputs_and_nothing_waits_for_it():
    wall = Wall()
    j = JoinedSteps(("o_v", "m", "p"), timeout=1.0, policy=Policy.REALTIME, wall=wall)
    j.begin(EP)
    wall.at(1_001)
    for key in ("o_v", "m"):
        assert j.offer(key, EP.stamp_of(0), f"{key}0").verdict is Verdict.WAITING
    ready = j.offer("p", EP.stamp_of(0), "p0")
    assert ready.verdict is Verdict.READY and ready.inputs == {"o_v": "o_v0", "m": "m0", "p": "p0"}
    j.ran(EP.stamp_of(0), 0.0, False)
    wall.at(1_012)
    assert j.offer("p", EP.stamp_of(1), "p1").verdict is Verdict.WAITING  # step 1 waits for the networks
    assert j.due() == []  # within its window
    wall.at(1_020.5)
    (missed,) = j.due()  # its deadline passed: run on what came and the latest of the rest
    assert missed.verdict is Verdict.MISSED and missed.step == 1 and j.misses == 1
    assert missed.inputs == {"o_v": "o_v0", "m": "m0", "p": "p1"}
    j.ran(missed.stamp, 0.0, False)
    assert j.offer("o_v", EP.stamp_of(1), "late").verdict is Verdict.MISSED  # late: not used
    assert j.due() == []  # resolved once
    wall.at(1_035)  # step 2 passes without any input: it runs on the latest
    steps = j.due()
    assert [a.step for a in steps] == [2] and j.misses == 2
    assert steps[0].inputs == {"o_v": "o_v0", "m": "m0", "p": "p1"}
    tally = j.ran(steps[0].stamp, 0.0, False)
    assert tally is None
    wall.at(1_040.1)
    (last,) = j.due()
    assert last.step == 3 and j.ran(last.stamp, 0.0, False).steps == 4  # the summary comes: 4 steps accounted
    assert j.overdue() == []  # no timeout reports in real time


def test_a_later_step_that_completes_first_resolves_the_earlier_ones_as_missed():
    wall = Wall(1_021)
    j = JoinedSteps(("o_v", "m", "p"), timeout=1.0, policy=Policy.REALTIME, wall=wall)
    j.begin(EP)
    wall.at(1_009)
    j.offer("m", EP.stamp_of(0), "m0")  # step 0 never completes
    wall.at(1_011)
    for key in ("o_v", "m", "p"):
        adm = j.offer(key, EP.stamp_of(1), key)
    assert adm.verdict is Verdict.READY
    (earlier,) = j.due(before=adm.stamp)
    assert earlier.step == 0 and earlier.inputs["m"] == "m0" and j.misses == 1


def test_steps_of_the_next_episode_run_ahead_of_its_begin_leave_the_finished_one_alone():
    wall = Wall(1_001)
    j = JoinedSteps(("o_v", "m", "p"), timeout=1.0, policy=Policy.REALTIME, wall=wall)
    j.begin(EP)
    for t in range(EP.steps):
        wall.at(1_001 + 10 * t)
        for key in ("o_v", "m", "p"):
            adm = j.offer(key, EP.stamp_of(t), key)
        assert adm.verdict is Verdict.READY
        j.ran(adm.stamp, 0.0, False)
    wall.at(1_101)  # the next episode's first step completes before its begin arrives: it runs
    for key in ("o_v", "m", "p"):
        adm = j.offer(key, NEXT.stamp_of(0), key)
    assert adm.verdict is Verdict.READY
    j.ran(adm.stamp, 0.0, False)
    wall.at(1_111)
    for key in ("o_v", "m", "p"):
        adm = j.offer(key, NEXT.stamp_of(1), key)
    assert adm.verdict is Verdict.READY
    assert j.due(before=adm.stamp) == [] and j.misses == 0  # the finished episode is not run again


def test_the_body_ticks_on_the_clock_times_each_command_and_counts_the_missed_steps():
    wall = Wall()
    b = ClockedSteps("m_star", wall=wall)
    assert b.offer(EP.stamp_of(0)).verdict is Verdict.FOREIGN  # no episode yet
    b.begin(EP)
    assert b.ticks() == []  # before step 0
    wall.at(1_000.2)
    (tick0,) = b.ticks()
    assert tick0.t == 0 and tick0.closed is None and not tick0.last
    assert b.offer(EP.stamp_of(1)).verdict is Verdict.FOREIGN  # not ticked yet: no one can have sent it
    wall.at(1_003.2)
    adm = b.offer(EP.stamp_of(0))
    assert adm.verdict is Verdict.READY and b.latency_ns[0] == 3 * MS
    assert b.offer(EP.stamp_of(0)).verdict is Verdict.STALE  # a second command of the step
    wall.at(1_010.1)
    (tick1,) = b.ticks()
    assert tick1.closed.step == 0 and not tick1.closed.missed and tick1.closed.latency_ns == 3 * MS
    wall.at(1_020.05)  # step 1's command not in its window; the body never waited for it
    assert b.offer(EP.stamp_of(1)).verdict is Verdict.MISSED and b.late == 1  # came after its window closed
    (tick2,) = b.ticks()
    assert tick2.closed.missed and b.misses == 1
    wall.at(1_045)  # a stall of the node: every boundary passed comes at once, in order
    rest = b.ticks()
    assert [x.t for x in rest] == [3, 4] and rest[-1].last and b.misses == 3 and not b.running
    assert [x.misses for x in rest] == [2, 3]  # each boundary's count, not the call's
    assert b.offer(EP.stamp_of(3)).verdict is Verdict.MISSED and b.late == 2  # after the end
    assert b.offer(EP.stamp_of(3) + 1).verdict is Verdict.FOREIGN  # off the grid


def test_the_clocked_plant_runs_the_body_to_each_time_under_the_command_it_holds():
    arm = Arm()
    body = MujocoBody(arm, MujocoBodyConfig(kp=100.0))
    clocked = ClockedPlant(ArmSimulator(arm, body=body, step_period=0.01), physics_step=0.001)
    rest = clocked.begin([0], 5).position.copy()
    u = np.array([[0.5, -0.3, 0.2]])
    clocked.command(u, 0.0035)  # the body holds its rest posture for the first 3 ms (3 whole physics steps)
    assert clocked.steps == 3
    np.testing.assert_allclose(clocked.plant.state.position, rest, atol=1e-12)
    clocked.advance_to(0.0135)
    assert clocked.steps == 13 and clocked.time == pytest.approx(0.013)
    # the same as a lockstep body that held rest 3 ms, then the command 10 ms
    ref = MujocoBody(arm, MujocoBodyConfig(kp=100.0))
    ref.reset(1)
    ref.advance(0.003)
    ref.command(arm.joint_map.to_theta(u))
    np.testing.assert_array_equal(clocked.plant.state.position, ref.advance(0.010).position)
    before = clocked.plant.state
    assert clocked.advance_to(0.010) is before  # never back in time


def test_a_late_body_takes_each_command_its_latency_into_the_step():
    arm = Arm()
    late = LateBody(MujocoBody(arm, MujocoBodyConfig(kp=100.0)), latency=0.003)
    ref = MujocoBody(arm, MujocoBodyConfig(kp=100.0))
    late.reset(1)
    ref.reset(1)
    theta = arm.joint_map.to_theta(np.array([[0.5, -0.3, 0.2]]))
    late.command(theta)
    got = late.advance(0.01)
    ref.advance(0.003)  # the rest posture held 3 ms, then the command 7 ms
    ref.command(theta)
    np.testing.assert_array_equal(got.position, ref.advance(0.007).position)
    np.testing.assert_array_equal(late.advance(0.01).position, ref.advance(0.01).position)  # no new command: held
    late.command(theta)
    with pytest.raises(ValueError, match="not within the step"):
        late.advance(0.002)
