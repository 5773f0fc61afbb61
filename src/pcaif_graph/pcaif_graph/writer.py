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
        self._goal = None  # the send_goal future
        self._result = None  # the get_result future
        self.feedback: list = []  # feedback of the running goal
        self.status = 0  # the last goal's final GoalStatus (0: unknown / not finished)

    def wait_ready(self, procs: GraphProcesses | None, timeout: float = 30.0) -> None:
        deadline = time.monotonic() + timeout
        while not self.action.server_is_ready():
            if procs is not None:
                procs.check_alive()
            if time.monotonic() > deadline:
                raise GraphError(f"the episode server's {self.client.namespace}/{ACTION_NAME} did not come up within "
                                 f"{timeout} s")
            self.client.spin_for(0.05)

    def send(self, letter: str, index: int | None, steps: int, recognise: bool = False,
             on_feedback: Callable | None = None) -> None:
        goal = WriteLetter.Goal(letter=letter, steps=int(steps), episode=-1 if index is None else int(index),
                                recognise=recognise)
        self.feedback, self.status = [], 0

        def keep(msg) -> None:
            self.feedback.append(msg.feedback)
            if on_feedback is not None:
                on_feedback(msg.feedback)

        self._goal, self._result = self.action.send_goal_async(goal, feedback_callback=keep), None

    def poll(self) -> WriteLetter.Result | None:
        """The goal's result once it has one (None before); spin the client's executor meanwhile."""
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
        self.status = self._result.result().status
        return self._result.result().result

    def cancel(self) -> None:
        """Ask the server to cancel the running goal (its result then says where it stopped)."""
        if self._goal is None or not self._goal.done():
            raise GraphError("no goal has been accepted yet")
        self._goal.result().cancel_goal_async()

    def wait(self, timeout: float) -> WriteLetter.Result | None:
        """The result within ``timeout`` s (None if it did not come)."""
        deadline = time.monotonic() + timeout
        while True:
            result = self.poll()
            if result is not None or time.monotonic() > deadline:
                return result
            self.client.executor.spin_once(timeout_sec=0.01)
