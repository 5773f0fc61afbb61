"""The runner's side of the ``write`` action: the episode server started as one more process of
the graph, and the action client through which ``pcaif graph run`` writes each letter."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TYPE_CHECKING

from rclpy.action import ActionClient

from pcaif_graph.episode_server import ACTION_NAME, EpisodeServer
from pcaif_graph.observer import start_observer
from pcaif_graph.processes import (
    EPISODE_SERVER,
    GraphError,
    GraphProcesses,
    node_command,
)
from pcaif_interfaces.action import WriteLetter
from pcaif_ros import topics
from pcaif_ros.goal_feedback import GoalFeedback, new_goal_id
from pcaif_ros.qos import FEEDBACK_QOS

if TYPE_CHECKING:
    from pcaif_graph.client import GraphClient

__all__ = ["LetterWriter", "start_episode_server"]

# what the server reads: it must have matched every node's writer of these before the first goal
SERVER_READS = ("begin", "status", "error_sq", "c_v")


def start_episode_server(procs: GraphProcesses, client: GraphClient, letters: str, prefer_install: bool,
                         timeout: float = 30.0) -> None:
    """Start the episode server beside the nodes (same namespace and run id; goals for a letter
    outside ``letters`` are refused) and wait until it reads the graph and serves ``write``."""
    pkg, exe, module = EPISODE_SERVER
    argv, where = node_command(pkg, exe, module, prefer_install=prefer_install)
    name = EpisodeServer.node_name
    argv += ["--ros-args", "-r", f"__ns:={procs.namespace}", "-r", f"__node:={name}",
             "-p", f"run_id:={procs.run_id}", "-p", f"letters:={letters}"]
    names = [topics.resolve(topics.topic(k).name, procs.namespace) for k in SERVER_READS]
    start_observer(procs, client, name, argv, where, names, "episode server", timeout)


class LetterWriter:
    """An action client of ``<namespace>/write`` on the runner's node: one goal at a time."""

    def __init__(self, client: GraphClient) -> None:
        self.client = client
        self.action = ActionClient(client.node, WriteLetter, ACTION_NAME, feedback_sub_qos_profile=FEEDBACK_QOS)
        # the goal's feedback, read by a subscription of its own: rclpy's client drops what comes after the result
        self._feedback = GoalFeedback(client.node, WriteLetter, ACTION_NAME, FEEDBACK_QOS, self._on_feedback)
        self._on_step: Callable[[WriteLetter.Feedback], None] | None = None
        self._goal = None  # the send_goal future
        self._result = None  # the get_result future
        self._result_at = 0.0  # when the result arrived (the feedback drains from then on)
        self.status = 0  # the last goal's final GoalStatus (0: unknown / not finished)
        self.missing = 0  # feedback messages of the last goal that never arrived (0: it got every one)

    @property
    def feedback(self) -> list[WriteLetter.Feedback]:
        """The feedback of the running (or last) goal, in arrival order: one per step, in step order."""
        return self._feedback.received

    def _on_feedback(self, feedback: WriteLetter.Feedback) -> None:
        if self._on_step is not None:
            self._on_step(feedback)

    def wait_ready(self, procs: GraphProcesses | None, timeout: float = 30.0) -> None:
        deadline = time.monotonic() + timeout
        # the feedback reader too: a feedback written before it matched would be lost (volatile)
        while not self.action.server_is_ready() or self._feedback.subscription.get_publisher_count() < 1:
            if procs is not None:
                procs.check_alive()
            if time.monotonic() > deadline:
                raise GraphError(f"the episode server's {self.client.namespace}/{ACTION_NAME} did not come up within "
                                 f"{timeout} s")
            self.client.spin_for(0.05)

    def send(self, letter: str, index: int | None, steps: int, recognise: bool = False,
             on_feedback: Callable[[WriteLetter.Feedback], None] | None = None) -> None:
        goal = WriteLetter.Goal(letter=letter, steps=int(steps), episode=-1 if index is None else int(index),
                                recognise=recognise)
        self.goal_id = goal_id = new_goal_id()  # the current goal's (its feedback and result carry it)
        self._feedback.follow(goal_id)
        self.status, self.missing, self._on_step, self._result_at = 0, 0, on_feedback, 0.0
        self._goal, self._result = self.action.send_goal_async(goal, goal_uuid=goal_id), None

    @property
    def accepted(self) -> bool:
        """The server accepted the running goal (and :meth:`poll` has asked for its result)."""
        return self._result is not None

    def poll(self) -> WriteLetter.Result | None:
        """The goal's result once it and every feedback its server sent have arrived (None before;
        spin the client's executor meanwhile). Feedback that did not come within
        :data:`~pcaif_ros.goal_feedback.DRAIN_TIMEOUT` s of the result is counted in :attr:`missing`."""
        if self._goal is None or not self._goal.done():
            return None
        if self._result is None:
            handle = self._goal.result()
            if not handle.accepted:
                return WriteLetter.Result(episode=-1, first_right_step=-1, aborted_reason="the episode server "
                                          "rejected the goal")
            self._result = handle.get_result_async()
        if not self._result.done():
            return None
        result = self._result.result().result
        if not self._result_at:
            self._result_at = time.monotonic()
        if not self._feedback.drained(result.feedback_sent, since=self._result_at):
            return None
        self.status, self.missing = self._result.result().status, self._feedback.missing(result.feedback_sent)
        return result

    def cancel(self) -> None:
        """Ask the server to cancel the running goal (its result then says where it stopped)."""
        if self._goal is None or not self._goal.done():
            raise GraphError("no goal has been accepted yet")
        self._goal.result().cancel_goal_async()

    def wait(self, timeout: float) -> WriteLetter.Result | None:
        """The result within ``timeout`` s, after every feedback (None if it did not come)."""
        deadline = time.monotonic() + timeout
        while True:
            result = self.poll()
            if result is not None or time.monotonic() > deadline:
                return result
            self.client.spin_once(0.01)
