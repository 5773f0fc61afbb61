"""pcaif_model: the model of the PC-RNN / active-inference visuomotor architecture.

Pure Python, numpy and scipy: no ROS, no plotting, no progress bars, no network, no command line
(those are :mod:`pcaif_apps`'s). See docs/model.md for the equations and :mod:`pcaif_model.episode`
for the step protocol that the ROS nodes share.
"""

from pcaif_model.arm import Arm, ArmConfig
from pcaif_model.controller import (
    ActiveInferenceController,
    ControllerConfig,
    ControlOutput,
)
from pcaif_model.episode import (
    ArmSimulator,
    EpisodeRunner,
    PCRNNUnit,
    PerturbationConfig,
    ReplayUnit,
    Trace,
)
from pcaif_model.learning import LearningRates, LocalLearner
from pcaif_model.models import ModelFile, load_model, save_model
from pcaif_model.pcrnn import PCRNN
from pcaif_model.pcrnn_parameters import PCRNNConfig, PCRNNWeights

__version__ = "0.1.0"

__all__ = [
    "Arm",
    "ArmConfig",
    "ActiveInferenceController",
    "ControllerConfig",
    "ControlOutput",
    "ArmSimulator",
    "EpisodeRunner",
    "PCRNNUnit",
    "PerturbationConfig",
    "ReplayUnit",
    "Trace",
    "LearningRates",
    "LocalLearner",
    "ModelFile",
    "load_model",
    "save_model",
    "PCRNN",
    "PCRNNConfig",
    "PCRNNWeights",
]
