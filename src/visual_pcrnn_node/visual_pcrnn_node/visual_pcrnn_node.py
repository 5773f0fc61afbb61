"""visual_pcrnn node: the visual PC-RNN of the paper as a ROS 2 node (a thin adapter over
``pcaif_model.episode.PCRNNUnit``, batch 1).

Publishes, per step t (all stamped with step t's stamp):
  visual/prediction (oᵛₜ, prior)   visual/error (εᵛₜ)   visual/causes (cᵛₜ)
  visual/recognized (the letter of the largest cause and its value)
  visual/prediction_marker (LINE_STRIP of oᵛ₀..ₜ)
Subscribes: episode/begin, and its target: visual/target (T⁻¹(oᵐₜ) from the controller, the
motor→visual pathway) or visual/teacher (a demonstration) when target_source is 'teacher'.

Modes: predict (causes clamped to the letter, α_c = 0), infer (recognition: causes start uniform;
with ``inference`` 'hypotheses', the default, they are the belief of
``pcaif_model.recognition.HypothesisUnit`` over the letters, with the model file's calibrated α_h;
with 'gradient', the paper's update with α_h, α_c, clipped and renormalised), learn (causes
clamped, the paper's local rules, online or per episode). α_h is the gain of the motor→visual
pathway (0: the visual model runs free).
"""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import PointStamped

from pcaif_model.episode import PCRNNUnit
from pcaif_model.learning import LocalLearner
from pcaif_model.models import ModelFile, calibration_of
from pcaif_model.pcrnn import Posterior
from pcaif_model.recognition import HypothesisUnit, InferMethod
from pcaif_ros import topics
from pcaif_ros.convert import LineStripOut, PointOut, Stamp, VectorOut, point_in
from pcaif_ros.node_base import run_node
from pcaif_ros.rnn_node import PCRNNNodeBase, StepUnit, require
from visual_pcrnn_node.parameters import VisualPCRNNParameters


class VisualPCRNNNode(PCRNNNodeBase):
    kind = "visual"
    prior_key, error_key, causes_key = "o_v", "eps_v", "c_v"

    def __init__(self) -> None:
        super().__init__("visual_pcrnn")
        P = self.params
        v = P.read(VisualPCRNNParameters)
        path = self.declare_model(v)
        self.mode, self.inference, alpha_h, alpha_c = v.mode, v.inference, v.alpha_h, v.alpha_c
        schedule, lr_out, lr_rec, source = v.schedule, v.lr_out, v.lr_rec, v.target_source
        self.timeout, self.save_path, self.markers = v.timeout, v.save_model, v.publish_markers
        try:
            self.check_gains(alpha_h, alpha_c)
        except ValueError as exc:
            P.errors.append(str(exc))
        mf = self._load(path)
        self.learning = self.mode == "learn"
        model = mf.model if mf else None
        learner = self._learner(self.learning, schedule, lr_out, lr_rec, model)
        self.project = self.mode == "infer"
        unit = self._build_unit(mf, alpha_h, alpha_c, learner) if mf else None
        self.mf, self.unit = require(self, mf, unit)
        self.prior_out, self.error_out = PointOut(), PointOut()
        self.marker = LineStripOut("visual_prediction", 0, (0.1, 0.4, 0.9))
        self.marker_pub = self.publisher("visual_marker")
        self.recognized_out = VectorOut([""])
        self.recognized_pub = self.publisher("recognized")
        self.target_key = "visual_target" if source == "controller" else "teacher"
        self._common_io()
        self.get_logger().info(f"mode {self.mode}" + (f" ({self.inference})" if self.mode == "infer" else "")
                               + f", α_h={alpha_h}, α_c={alpha_c}"
                               + (f", learning {schedule} λ_out={lr_out} λ_r={lr_rec}" if self.learning else ""))
        self.allow_dynamic()

    dynamic_names = ("model", "alpha_h", "alpha_c")

    def check_gains(self, alpha_h: float, alpha_c: float) -> None:
        if self.mode != "infer" and alpha_c != 0.0:
            raise ValueError(f"alpha_c: is only used in mode 'infer' (causes are clamped in mode {self.mode!r}), "
                             f"got {alpha_c}")
        if self.hypotheses and (alpha_h != 0.0 or alpha_c != 0.0):
            raise ValueError(f"alpha_h/alpha_c: inference 'hypotheses' uses the model file's calibrated α_h and no "
                             f"cause gradient; leave both at 0 (got {alpha_h}, {alpha_c}) or set inference:=gradient")

    @property
    def hypotheses(self) -> bool:
        return self.mode == "infer" and self.inference == InferMethod.HYPOTHESES.value

    def make_unit(self, mf: ModelFile, alpha_h: float, alpha_c: float, learner: LocalLearner | None) -> StepUnit:
        if self.hypotheses:
            return HypothesisUnit(mf.model, calibration_of(mf))
        return PCRNNUnit(mf.model, alpha_h=alpha_h, alpha_c=alpha_c, project=self.project, learner=learner)

    def on_posterior(self, stamp: Stamp, post: Posterior) -> None:
        if self.recognized_pub.heard:  # the letter named only for a reader
            c = post.c[0]
            k = int(np.argmax(c))
            self.recognized_out.rename([self.mf.letters[k]])
            self.recognized_pub.send(self.recognized_out, stamp, c[k : k + 1])

    def causes_for(self, letter: str) -> np.ndarray:
        if self.mode == "infer":
            return self.mf.model.uniform_causes(1)
        return super().causes_for(letter)

    def target_in(self, msg: PointStamped) -> np.ndarray:
        return point_in(msg, topics.topic(self.target_key).name)

    def on_reset(self) -> None:
        self.marker.reset()

    def publish_prior(self, stamp: Stamp, x: np.ndarray) -> None:
        self.prior_pub.send(self.prior_out, stamp, x)
        if self.markers:
            self.marker.append(x)
            if self.marker_pub.heard:
                self.marker_pub.publish(self.marker.message(stamp))

    def publish_error(self, stamp: Stamp, eps: np.ndarray) -> None:
        self.error_pub.send(self.error_out, stamp, eps)


def main(args: list[str] | None = None) -> int:
    return run_node(VisualPCRNNNode, args)


VisualPCRNNNode.node_name = "visual_pcrnn"

if __name__ == "__main__":
    raise SystemExit(main())
