"""What the episode server knows of one goal of the ``write`` action: whether the goal can run,
what the graph has published of its episode (the arm's begin, ‖eₜ‖² and the visual causes by
stamp, the arm's done or aborted event, the controller's summary), the feedback of each next step
once its numbers are in, and the result made of it all. No ROS calls: the server
(:mod:`pcaif_graph.episode_server`) feeds it what its subscriptions take and publishes what it
returns."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pcaif_interfaces.action import WriteLetter
from pcaif_model.data import ALPHABET
from pcaif_model.recognition import first_right_step
from pcaif_ros.episodes import EpisodeInfo
from pcaif_ros.status import StatusEvent, StatusMessage

__all__ = ["WriteEpisode", "empty_result", "goal_problem", "FEEDBACK_GRACE_S"]

# How long after its episode finished (the arm done, the controller's summary in) a goal still waits
# for the ‖eₜ‖² and causes of steps it has no feedback for. They were published before the summary;
# a sample lost on the way is resent at the writer's next heartbeat (0.1 s in the graph's DDS profile).
FEEDBACK_GRACE_S = 2.0


def goal_problem(goal: WriteLetter.Goal, letters: str) -> str | None:
    """Why ``goal`` cannot run on a graph whose models write ``letters`` (None if it can)."""
    if len(goal.letter) != 1 or goal.letter not in ALPHABET:
        return f"letter {goal.letter!r} is not a letter of the data set (it has the 20 letters {ALPHABET})"
    if letters and goal.letter not in letters:
        return f"letter {goal.letter!r} is not among the letters the graph's models know ({letters})"
    if goal.steps <= 0:
        return f"steps must be > 0, got {goal.steps}"
    if goal.episode < -1:
        return f"episode must be ≥ 0 (or -1: the arm's next), got {goal.episode}"
    return None


@dataclass
class WriteEpisode:
    """What the server has seen of the episode of the running goal (the caller holds its lock)."""

    letter: str
    info: EpisodeInfo | None = None
    error_sq: dict[int, float] = field(default_factory=dict)  # stamp -> ‖eₜ‖²
    causes: dict[int, tuple[list[str], list[float]]] = field(default_factory=dict)  # stamp -> (letters, c_v)
    arm_done: StatusMessage | None = None
    summary: StatusMessage | None = None
    aborted: str = ""
    fed: int = 0  # the steps 0 .. fed-1 are dealt with: their feedback sent, or given up (skipped)
    sent: int = 0  # feedback messages sent
    skipped: list[int] = field(default_factory=list)  # steps whose numbers never came (given up)

    @property
    def finished(self) -> bool:
        """The arm is done and the controller has sent its summary."""
        return self.arm_done is not None and self.summary is not None

    def on_begin(self, info: EpisodeInfo, run_id: str) -> None:
        """The arm's begin of this goal's episode (the first one of this run for its letter)."""
        if self.info is None and info.run_id == run_id and info.letter == self.letter:
            self.info = info

    def on_status(self, ev: StatusMessage, run_id: str) -> None:
        """A status event: the arm's done or aborted, the controller's summary, of this episode."""
        if self.info is None or ev.run_id != run_id or ev.episode != self.info.episode:
            return
        if ev.event is StatusEvent.DONE and ev.node == "arm_sim":
            self.arm_done = ev
        elif ev.event is StatusEvent.SUMMARY and ev.node == "aif_controller":
            self.summary = ev
        elif ev.event is StatusEvent.ABORTED and ev.node == "arm_sim":
            self.aborted = str(ev["reason"])

    def next_feedback(self, give_up: bool = False) -> WriteLetter.Feedback | None:
        """The feedback of step :attr:`fed` once its ‖eₜ‖² and causes have arrived (counted as
        sent), None before; steps go in order. ``give_up``: the episode is over and what has not
        come will not (:data:`FEEDBACK_GRACE_S` after it finished): a step without its numbers is
        skipped (listed in :attr:`skipped`) and the next one with them is sent."""
        info = self.info
        while info is not None and self.fed < info.steps:
            stamp = info.stamp_of(self.fed)
            if stamp in self.error_sq and stamp in self.causes:
                break
            if not give_up:
                return None
            self.skipped.append(self.fed)
            self.fed += 1
        if info is None or self.fed >= info.steps:
            return None
        names, c = self.causes[stamp]
        fb = WriteLetter.Feedback(step=self.fed, sensory_error=math.sqrt(self.error_sq[stamp]))
        if c:
            k = int(np.argmax(c))
            fb.recognized, fb.recognized_prob = names[k], c[k]
        self.fed += 1
        self.sent += 1
        return fb

    def result(self, reason: str) -> WriteLetter.Result:
        """The goal's result (``reason``: why it was aborted or cancelled, '' when it ran to its end):
        the controller's tracking error, the letter recognised at the last step with its
        probability, the first step from which it stayed right, the feedback sent."""
        result = empty_result(reason)
        result.feedback_sent = self.sent  # a client holds the result back until it has them all
        info = self.info
        if info is None:
            return result
        result.episode = info.episode
        result.steps = int(self.arm_done["steps"]) if self.arm_done is not None else self.fed
        if self.summary is not None and not reason:
            result.tracking_error = float(self.summary["tracking_error"])
        rows = [self.causes[s] for s in (info.stamp_of(t) for t in range(info.steps)) if s in self.causes]
        if rows and rows[-1][1]:
            names, c = rows[-1]
            k = int(np.argmax(c))
            result.recognized, result.recognized_prob = names[k], c[k]
            label = names.index(self.letter) if self.letter in names else -1
            beliefs = np.array([r[1] for r in rows])[None]
            result.first_right_step = int(first_right_step(beliefs, np.array([label]))[0])
        return result


def empty_result(reason: str) -> WriteLetter.Result:
    """The result of a goal that began no episode."""
    return WriteLetter.Result(episode=-1, steps=0, tracking_error=math.nan, first_right_step=-1, aborted_reason=reason,
                              feedback_sent=0)
