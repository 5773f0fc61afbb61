"""The visual PC-RNN node's parameters: defaults, ranges and descriptions (the one source of its
declarations, ``config/visual_pcrnn.yaml`` and the docs' table)."""

from __future__ import annotations

from dataclasses import dataclass

from pcaif_model.parameters import like, parameter
from pcaif_model.recognition import InferMethod
from pcaif_model.training_config import VisualTrainingConfig
from pcaif_ros.node_parameters import PCRNNNodeParameters

__all__ = ["VisualPCRNNParameters", "MODES"]

MODES = ("predict", "infer", "learn")


@dataclass(frozen=True)
class VisualPCRNNParameters(PCRNNNodeParameters):
    mode: str = parameter("predict", "predict | infer (recognition: causes start uniform) | learn (local rules)",
                          choices=MODES)
    inference: str = parameter(InferMethod.HYPOTHESES.value, "mode 'infer': hypotheses (one clamped copy per "
                               "letter, belief from their free energies, the model's calibrated α_h) | gradient "
                               "(the paper's gradient descent on the causes with alpha_h, alpha_c)",
                               choices=tuple(m.value for m in InferMethod))
    alpha_h: float = parameter(0.0, "α_h: posterior gain of the hidden state towards the target (the motor→visual "
                               "pathway gain; 0: the visual model runs free)", lo=0.0, hi=10.0, dynamic=True)
    alpha_c: float = parameter(0.0, "α_c: hidden-cause update rate (mode 'infer' only)", lo=0.0, hi=1000.0,
                               dynamic=True)
    lr_out: float = like(VisualTrainingConfig, "lr_out", suffix=" (mode 'learn')")
    lr_rec: float = like(VisualTrainingConfig, "lr_rec", suffix=" (mode 'learn')")
    target_source: str = parameter("controller", "controller: visual/target (oᵐ, motor→visual pathway); teacher: "
                                   "visual/teacher (a demonstration)", choices=("controller", "teacher"))
    publish_markers: bool = parameter(True, "publish visual/prediction_marker")
