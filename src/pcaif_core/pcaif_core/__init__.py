"""pcaif_core: the numerical core of the PC-RNN / active-inference visuomotor architecture.

Pure Python and numpy; no ROS import anywhere in this package. See the README for the equations
and :mod:`pcaif_core.episode` for the step protocol that the ROS nodes share.
"""

from pcaif_core.arm import Arm, ArmConfig
from pcaif_core.controller import ActiveInferenceController, ControllerConfig, ControlOutput
from pcaif_core.episode import ArmSimulator, EpisodeRunner, PCRNNUnit, PerturbationConfig, ReplayUnit, Trace
from pcaif_core.learning import LearningRates, LocalLearner
from pcaif_core.models import ModelFile, load_model, save_model
from pcaif_core.pcrnn import PCRNN
from pcaif_core.pcrnn_parameters import PCRNNConfig, PCRNNWeights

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
