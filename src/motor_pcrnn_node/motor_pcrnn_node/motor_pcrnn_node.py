"""motor_pcrnn node: the motor PC-RNN of the paper as a ROS 2 node (a thin adapter over
``pcaif_model.episode.PCRNNUnit``, batch 1).

Publishes, per step t: motor/prediction (mₜ, prior), motor/error (εᵐₜ = mₜ − m*ₜ),
motor/causes (cᵐₜ). Subscribes: episode/begin, motor/target (m*ₜ from the controller: the end of
the visual→motor pathway). In ``mode`` learn it learns with the paper's local rules while it
writes (online after every step, or once per episode).
"""

from __future__ import annotations

import numpy as np
from sensor_msgs.msg import JointState

from motor_pcrnn_node.parameters import MotorPCRNNParameters
from pcaif_ros import topics
from pcaif_ros.convert import Stamp, VectorOut, joint_names, vector_in
from pcaif_ros.node_base import run_node
from pcaif_ros.rnn_node import PCRNNNodeBase, require


class MotorPCRNNNode(PCRNNNodeBase):
    kind = "motor"
    prior_key, error_key, causes_key = "m", "eps_m", "c_m"
    target_key = "m_star"

    def __init__(self) -> None:
        super().__init__("motor_pcrnn")
        P = self.params
        v = P.read(MotorPCRNNParameters)  # the notebook's gain and rates, as `pcaif train-motor`
        path = self.declare_model(v)
        alpha_h, self.learning, schedule, lr_out, lr_rec = v.alpha_h, v.mode == "learn", v.schedule, v.lr_out, v.lr_rec
        self.timeout, self.save_path = v.timeout, v.save_model
        mf = self._load(path)
        model = mf.model if mf else None
        learner = self._learner(self.learning, schedule, lr_out, lr_rec, model)
        unit = self._build_unit(mf, alpha_h, 0.0, learner) if mf else None
        self.mf, self.unit = require(self, mf, unit)
        self.names = joint_names(self.mf.model.config.n_out)
        self.prior_out, self.error_out = VectorOut(self.names), VectorOut(self.names)
        self._common_io()
        self.get_logger().info(f"α_h={alpha_h}" + (f", learning {schedule} λ_out={lr_out} λ_r={lr_rec}"
                                                   if self.learning else ", not learning"))
        self.allow_dynamic()

    def target_in(self, msg: JointState) -> np.ndarray:
        return vector_in(msg, len(self.names), topics.topic("m_star").name, self.names)

    def publish_prior(self, stamp: Stamp, x: np.ndarray) -> None:
        self.prior_pub.send(self.prior_out, stamp, x)

    def publish_error(self, stamp: Stamp, eps: np.ndarray) -> None:
        self.error_pub.send(self.error_out, stamp, eps)


MotorPCRNNNode.node_name = "motor_pcrnn"


def main(args: list[str] | None = None) -> int:
    return run_node(MotorPCRNNNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
