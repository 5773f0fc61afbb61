"""The controller node's parameters: defaults, ranges and descriptions (the one source of its
declarations, ``config/aif_controller.yaml`` and the docs' table), most of them the model's
(:class:`~pcaif_model.controller.ControllerConfig`, :class:`~pcaif_model.precision.PrecisionConfig`,
:class:`~pcaif_model.sensing.SensingConfig`, :class:`~pcaif_model.arm.ArmConfig`)."""

from __future__ import annotations

from dataclasses import dataclass

from pcaif_model.arm import ArmConfig
from pcaif_model.controller import ControllerConfig
from pcaif_model.forward_model import ADAPTATION_LR, ForwardModelKind
from pcaif_model.latency_dynamics import LATENCY_MARGIN
from pcaif_model.parameters import like, parameter
from pcaif_model.precision import PrecisionConfig
from pcaif_model.sensing import SensingConfig
from pcaif_ros.node_parameters import NodeParameters

__all__ = ["AIFControllerParameters"]


@dataclass(frozen=True)
class AIFControllerParameters(NodeParameters):
    alpha_m: float = like(ControllerConfig, "alpha_m", dynamic=True)
    threshold: float = like(ControllerConfig, "threshold", dynamic=True)
    iterations: int = like(ControllerConfig, "iterations", dynamic=True)
    scale: float = like(ControllerConfig, "scale", dynamic=True)
    rotation: float = like(ControllerConfig, "rotation", dynamic=True)
    weighting: str = like(ControllerConfig, "weighting", dynamic=True)
    precision_tau: float = like(PrecisionConfig, "tau", dynamic=True)
    precision_prior_variance: float = like(PrecisionConfig, "prior_variance", dynamic=True)
    precision_prior_weight: float = like(PrecisionConfig, "prior_weight", dynamic=True)
    timeout: float = parameter(1.5, "seconds to wait for the missing inputs of a step before reporting them",
                               lo=0.0, hi=3600.0, open_low=True)
    forward_model: str = parameter(ForwardModelKind.ANALYTIC, "the controller's f: 'analytic', the arm's kinematics "
                                   "(link_lengths, ...); 'learned', the network of forward_model_file, adapting "
                                   "online from arm/pen; 'dynamics', the kinematics through the body's learned "
                                   "dynamics of forward_model_file, from the latest joint_states")
    forward_model_file: str = parameter("", "forward_model = learned: the learned forward model file (.npz, `pcaif "
                                        "babble`); dynamics: the body dynamics file (.npz, `pcaif babble-body`)")
    latency_compensation: bool = parameter(False, "forward_model = dynamics, clock realtime: predict through the "
                                           "file's model for every latency (pcaif babble-body --latency-aware), "
                                           "from the joints' effort and the time since the state's stamp")
    latency_margin: float = parameter(LATENCY_MARGIN, "latency_compensation: seconds from the start of a step's "
                                      "control to its command reaching the body (added to the time since the "
                                      "state's stamp)", lo=0.0, hi=1.0)
    forward_lr: float = parameter(ADAPTATION_LR, "online learning rate of the learned f̂ from arm/pen (0: frozen)",
                                  lo=0.0, hi=10.0, dynamic=True)
    sensory_source: str = like(SensingConfig, "source")
    delay_compensation: bool = like(SensingConfig, "compensate")
    sensor_delay: int = like(SensingConfig, "delay")
    link_lengths: tuple[float, ...] = like(ArmConfig, "link_lengths")
    base: tuple[float, ...] = like(ArmConfig, "base")
    joint_offsets: tuple[float, ...] = like(ArmConfig, "joint_offsets")
    joint_scale: float = like(ArmConfig, "joint_scale")
