"""What the controller publishes after each step: one writer per output topic of the table
(``pcaif_ros.topics``), each message stamped with the step it belongs to."""

from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PointStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState

from pcaif_model.controller import ControlOutput
from pcaif_model.precision import PRECISION_NAMES, TRUST_NAMES
from pcaif_ros import topics
from pcaif_ros.convert import PointOut, VectorOut
from pcaif_ros.qos import STEP_QOS

__all__ = ["ControllerOutputs"]


class ControllerOutputs:
    """The writers of motor/target (m*ₜ, the visual→motor pathway), visual/target (T⁻¹(oᵐₜ), the
    motor→visual pathway) and of the controller's own topics (oᵐₜ, the goal T(oᵛₜ), eₜ, ‖eₜ‖²,
    whether control fired, the precisions and the pathways' trust)."""

    def __init__(self, node: Node, joint_names: list[str]) -> None:
        # each topic key of the table is also the field of ControlOutput its message carries
        outputs: dict[str, tuple[type, PointOut | VectorOut]] = {
            "m_star": (JointState, VectorOut(joint_names)), "visual_target": (PointStamped, PointOut()),
            "o_m": (PointStamped, PointOut()), "goal": (PointStamped, PointOut()),
            "error": (PointStamped, PointOut()), "error_sq": (JointState, VectorOut(["error_sq"])),
            "active": (JointState, VectorOut(["active"])), "precision": (JointState, VectorOut(list(PRECISION_NAMES))),
            "trust": (JointState, VectorOut(list(TRUST_NAMES)))}
        self._writers = {key: (node.create_publisher(msg_type, topics.topic(key).name, STEP_QOS), out)
                         for key, (msg_type, out) in outputs.items()}

    def publish(self, stamp: Time, ctrl: ControlOutput) -> None:
        """Publish step ``stamp``'s outputs (batch row 0)."""
        for key, (pub, out) in self._writers.items():
            value = np.asarray(getattr(ctrl, key), dtype=np.float64)
            pub.publish(out.fill(stamp, value.reshape(value.shape[0], -1)[0]))
