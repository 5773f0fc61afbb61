"""What the controller takes from the arm besides a step's tick, only where it uses it (else the
arm would send it, and the node be woken by it, every step for nothing): arm/pen with a learned f̂,
arm/pen_measured with the measured sensory error, and ros2_control's joint_states with the
forward model through the body's dynamics (:mod:`aif_controller_node.pen_feedback`,
:mod:`aif_controller_node.body_states`). Each message is validated (a bad one rejected and
counted) and kept; then the step held back for it, if any, runs."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from geometry_msgs.msg import PointStamped
from sensor_msgs.msg import JointState

from aif_controller_node.pen_feedback import PenFeedback
from pcaif_ros import topics
from pcaif_ros.convert import (
    Rejected,
    joint_states_effort_in,
    joint_states_in,
    point_in,
    stamp_ns,
)
from pcaif_ros.node_base import GraphNode
from pcaif_ros.scheduler import JoinedSteps
from pcaif_ros.status import StatusEvent

__all__ = ["ArmInputs"]


class ArmInputs:
    """The node's subscriptions to arm/pen, arm/pen_measured and joint_states (as ``feedback``
    needs them); what they bring is kept in ``feedback``, then ``release_held`` runs the step
    ``schedule`` held back for it."""

    def __init__(self, node: GraphNode, feedback: PenFeedback, schedule: JoinedSteps,
                 release_held: Callable[[], None]) -> None:
        self.node, self.feedback, self.schedule, self.release_held = node, feedback, schedule, release_held
        if feedback.learning is not None:
            node.subscribe("pen", self._on_pen)
        if feedback.sensing is not None:
            node.subscribe("pen_measured", self._on_measured)
        if feedback.body is not None:
            node.subscribe("joint_states", self._on_joint_states)

    def _on_pen(self, msg: PointStamped) -> None:
        """The pen of a step this controller commanded: f̂ learns from it, then a held step may run."""
        node, learning = self.node, self.feedback.learning
        if learning is None:  # the analytic forward model learns nothing
            return
        pen = self._point("pen", msg)
        if pen is None:
            return
        stamp = stamp_ns(msg.header.stamp)
        try:
            learning.observe(stamp, pen)
        except KeyError:
            node.not_used(self.schedule.feedback("pen", stamp))
            return
        except ValueError as exc:  # f̂ diverged: it keeps its last weights
            node.get_logger().error(str(exc))
            node.status(StatusEvent.ERROR, reason=str(exc))
        self.release_held()

    def _on_measured(self, msg: PointStamped) -> None:
        """A pen reading (stamped with the step it belongs to): kept for the step that needs it."""
        node, sensing = self.node, self.feedback.sensing
        if sensing is None:  # the forward model's sensory error reads no sensor
            return
        y = self._point("pen_measured", msg)
        if y is None:
            return
        stamp = stamp_ns(msg.header.stamp)
        if stamp > self.schedule.done_stamp:
            node.not_used(self.schedule.feedback("pen_measured", stamp))
            return
        sensing.error.received(stamp, y[None, :])
        self.release_held()

    def _on_joint_states(self, msg: JointState) -> None:
        """The body's joints (by the names of the dynamics file): kept by stamp for the step they start."""
        node, body = self.node, self.feedback.body
        if body is None:
            return
        try:
            what = topics.topic("joint_states").name
            joints = (joint_states_effort_in(msg, body.joint_names, what) if body.efforts
                      else joint_states_in(msg, body.joint_names, what))
        except Rejected as exc:
            node.rejected("joint_states", exc)
            return
        body.received(stamp_ns(msg.header.stamp), *joints)
        self.release_held()

    def _point(self, key: str, msg: PointStamped) -> np.ndarray | None:
        """The (x, y) of a pen message on the topic ``key``; None when it is rejected (counted)."""
        try:
            return point_in(msg, topics.topic(key).name)
        except Rejected as exc:
            self.node.rejected(key, exc)
            return None
