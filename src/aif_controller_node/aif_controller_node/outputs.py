"""What the controller publishes after each step: one writer per topic the table
(``pcaif_ros.topics``) says the controller publishes, each message stamped with the step it
belongs to."""

from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from std_msgs.msg import Float64MultiArray

from pcaif_model.controller import ControlOutput
from pcaif_model.joint_map import JointMap
from pcaif_model.precision import PRECISION_NAMES, TRUST_NAMES
from pcaif_ros import topics
from pcaif_ros.convert import PointOut, VectorOut
from pcaif_ros.node_base import GraphNode

__all__ = ["ControllerOutputs"]

FIRST = ("m_star", "visual_target")  # published first (with the commands): the next step waits for them


class ControllerOutputs:
    """The writers of motor/target (m*ₜ, the visual→motor pathway), visual/target (T⁻¹(oᵐₜ), the
    motor→visual pathway) and of the controller's own topics (oᵐₜ, the goal T(oᵛₜ), eₜ, ‖eₜ‖²,
    whether control fired, the precisions and the pathways' trust), and of ros2_control's
    forward_position_controller/commands: the joint positions θ(m*ₜ) of the joint map."""

    def __init__(self, node: GraphNode, joint_names: list[str], joint_map: JointMap) -> None:
        # the names of the vectors carried in JointState; each topic key of the table is also the
        # field of ControlOutput its message carries
        names = {"m_star": joint_names, "error_sq": ["error_sq"], "active": ["active"],
                 "precision": list(PRECISION_NAMES), "trust": list(TRUST_NAMES)}
        self._writers = {t.key: (node.publisher(t.key), VectorOut(names[t.key]) if t.type == topics.JSTATE else PointOut())
                         for t in topics.published_by(topics.C) if not t.event and t.key not in ("commands", "diagnostics")}
        self._commands, self._joint_map = node.publisher("commands"), joint_map

    def publish(self, stamp: Time, ctrl: ControlOutput) -> None:
        """Publish step ``stamp``'s outputs (batch row 0): first what the next step waits for (m*ₜ
        to the arm and the motor network, the commands to a body behind ros2_control, T⁻¹(oᵐₜ) to
        the visual network: in real time each publish before them delays them), then the rest."""
        self._publish(stamp, ctrl, "m_star")
        if self._commands.heard:
            theta = self._joint_map.to_theta(np.asarray(ctrl.m_star, dtype=np.float64)[0])
            self._commands.publish(Float64MultiArray(data=[float(v) for v in theta]))
        self._publish(stamp, ctrl, "visual_target")
        for key in self._writers:
            if key not in FIRST:
                self._publish(stamp, ctrl, key)

    def _publish(self, stamp: Time, ctrl: ControlOutput, key: str) -> None:
        pub, out = self._writers[key]
        if pub.heard:
            value = np.asarray(getattr(ctrl, key), dtype=np.float64)
            pub.send(out, stamp, value.reshape(value.shape[0], -1)[0])
