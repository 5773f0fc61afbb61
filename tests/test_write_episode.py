"""What the episode server knows of a goal (pcaif_graph.write_episode, no ROS): feedback in step
order once each step's numbers are in, and, once the episode is over, past a step whose numbers
never came (a real-time graph under load) instead of waiting for the goal's timeout."""

import math

import pytest

from pcaif_graph.write_episode import WriteEpisode
from pcaif_ros.episodes import EpisodeInfo

pytestmark = pytest.mark.unit

INFO = EpisodeInfo(episode=3, letter="b", steps=4, stamp0_ns=1_000, dt_ns=10, run_id="r")


def _episode(steps_with_numbers: list[int]) -> WriteEpisode:
    ep = WriteEpisode("b")
    ep.on_begin(INFO, "r")
    for t in steps_with_numbers:
        ep.error_sq[INFO.stamp_of(t)] = float(t + 1) ** 2
        ep.causes[INFO.stamp_of(t)] = (["a", "b"], [0.2, 0.8])
    return ep


def _drain(ep: WriteEpisode, give_up: bool = False) -> list[int]:
    steps = []
    while (fb := ep.next_feedback(give_up)) is not None:
        steps.append(fb.step)
        assert math.isclose(fb.sensory_error, fb.step + 1) and fb.recognized == "b"
    return steps


def test_feedback_goes_in_step_order_and_waits_for_a_missing_step():
    ep = _episode([0, 1, 3])
    assert _drain(ep) == [0, 1]  # step 2's numbers are not in: step 3 waits behind it
    assert ep.fed == 2 and ep.sent == 2
    ep.error_sq[INFO.stamp_of(2)] = 9.0
    ep.causes[INFO.stamp_of(2)] = (["a", "b"], [0.2, 0.8])
    assert _drain(ep) == [2, 3] and ep.skipped == [] and ep.result("").feedback_sent == 4


def test_once_given_up_a_step_that_never_came_is_skipped_and_the_result_counts_what_was_sent():
    ep = _episode([0, 2, 3])
    assert _drain(ep) == [0]
    assert _drain(ep, give_up=True) == [2, 3]
    assert ep.skipped == [1] and ep.fed == INFO.steps
    result = ep.result("")
    assert result.feedback_sent == 3  # the client waits for this many feedback messages
    assert result.recognized == "b" and result.episode == 3


def test_giving_up_skips_missing_last_steps_too():
    ep = _episode([0, 1])
    assert _drain(ep, give_up=True) == [0, 1]
    assert ep.skipped == [2, 3] and ep.fed == INFO.steps and ep.result("").feedback_sent == 2
