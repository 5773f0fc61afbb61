"""Every feedback of an action goal, delivered before its result.

rclpy's :class:`rclpy.action.ActionClient` forgets a goal's feedback callback as soon as it has
taken the goal's result (ros2/rclpy#927: ``_remove_pending_result_request``); the feedback and the
result travel on different DDS entities (the ``<action>/_action/feedback`` topic and the
``get_result`` service's reply), and one executor wake-up takes the result before the feedback.
So the feedback of the last steps, still on the way or waiting in the reader when the result
comes, is dropped: up to 7 of 40 on a loaded machine.

:class:`GoalFeedback` reads the action's feedback topic with a subscription of its own (the
topic is part of the action's public interface, what ``ros2 bag record`` and a live view read),
so nothing forgets it, and keeps the feedback of the one goal it follows, in arrival order. The
goal's result says how many feedback messages its server sent (``feedback_sent`` of
``pcaif_interfaces/action/WriteLetter``'s result): a client holds the result back until
:meth:`GoalFeedback.drained` says that many arrived, so a caller sees every feedback, once, then
the result.
"""

from __future__ import annotations

import time
import uuid
from collections.abc import Callable
from typing import Any

from rclpy.node import Node
from rclpy.qos import QoSProfile
from unique_identifier_msgs.msg import UUID

__all__ = ["DRAIN_TIMEOUT", "GoalFeedback", "feedback_topic", "new_goal_id"]

# a sample lost on the way is resent after the writer's next heartbeat (0.1 s in the graph, 3 s by
# Fast DDS's default): a client gives up on feedback only after this long without any arriving
DRAIN_TIMEOUT = 10.0


def feedback_topic(action_name: str) -> str:
    """The feedback topic of an action (resolved by the node as the action's name is)."""
    return f"{action_name.rstrip('/')}/_action/feedback"


def new_goal_id() -> UUID:
    """A random goal id, made by the client so that its feedback is recognised from the first one
    (which may arrive before the goal's acceptance)."""
    return UUID(uuid=list(uuid.uuid4().bytes))


class GoalFeedback:
    """A subscription to ``action_name``'s feedback on ``node``; :meth:`follow` a goal id, then
    :attr:`received` holds that goal's feedback (the ``feedback`` field of each message) in
    arrival order, and ``on_feedback(feedback)`` is called for each as it arrives."""

    def __init__(self, node: Node, action_type: Any, action_name: str, qos: QoSProfile,
                 on_feedback: Callable[[Any], None] | None = None) -> None:
        self.on_feedback = on_feedback
        self.received: list[Any] = []
        self._goal: bytes | None = None
        self._last = time.monotonic()
        self.subscription = node.create_subscription(action_type.Impl.FeedbackMessage, feedback_topic(action_name),
                                                     self._on_message, qos)

    def follow(self, goal_id: UUID) -> None:
        """Keep the feedback of ``goal_id`` from now on (and forget the previous goal's)."""
        self._goal, self.received, self._last = bytes(goal_id.uuid), [], time.monotonic()

    def _on_message(self, msg: Any) -> None:
        if self._goal is None or bytes(msg.goal_id.uuid) != self._goal:
            return
        self.received.append(msg.feedback)
        self._last = time.monotonic()
        if self.on_feedback is not None:
            self.on_feedback(msg.feedback)

    def drained(self, sent: int, since: float, timeout: float = DRAIN_TIMEOUT) -> bool:
        """Whether the goal's feedback is complete: ``sent`` messages arrived, or none came for
        ``timeout`` s after the later of ``since`` (the :func:`time.monotonic` at which the result
        arrived) and the last feedback (then :meth:`missing` is how many did not)."""
        return len(self.received) >= sent or time.monotonic() - max(since, self._last) > timeout

    def missing(self, sent: int) -> int:
        return max(0, sent - len(self.received))
