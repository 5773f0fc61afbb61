"""The motor PC-RNN node's parameters: defaults, ranges and descriptions (the one source of its
declarations, ``config/motor_pcrnn.yaml`` and the docs' table). The gain and the learning rates
are the offline training's (:class:`~pcaif_model.training_config.MotorTrainingConfig`, the
authors' notebook)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from pcaif_model.parameters import like, parameter
from pcaif_model.training_config import MotorTrainingConfig
from pcaif_ros.node_parameters import PCRNNNodeParameters

__all__ = ["MotorPCRNNParameters", "MODES"]

MODES = ("predict", "learn")


@dataclass(frozen=True)
class MotorPCRNNParameters(PCRNNNodeParameters):
    renamed: ClassVar[dict[str, str]] = {
        "learn": "learning is spelled mode:=learn on both PC-RNN nodes (learn:=false is mode:=predict)"}

    mode: str = parameter("predict", "predict | learn (online from the targets m* with the local rules)",
                          choices=MODES)
    alpha_h: float = like(MotorTrainingConfig, "alpha_h", dynamic=True)
    lr_out: float = like(MotorTrainingConfig, "lr_out", suffix=" (mode 'learn')")
    lr_rec: float = like(MotorTrainingConfig, "lr_rec", suffix=" (mode 'learn')")
