"""The arm simulator node's parameters: defaults, ranges and descriptions (the one source of its
declarations, ``config/arm_sim.yaml`` and the docs' table), most of them the model's
(:class:`~pcaif_model.episode.PerturbationConfig`, :class:`~pcaif_model.sensing.SensorConfig`,
:class:`~pcaif_model.arm.ArmConfig`, :class:`~pcaif_model.mujoco_config.MujocoBodyConfig`)."""

from __future__ import annotations

from dataclasses import dataclass

from pcaif_model.arm import ArmConfig
from pcaif_model.episode import PerturbationConfig
from pcaif_model.mujoco_config import MujocoBodyConfig
from pcaif_model.parameters import like, parameter
from pcaif_model.sensing import SensorConfig
from pcaif_ros.node_parameters import NodeParameters

__all__ = ["ArmSimParameters"]


@dataclass(frozen=True)
class ArmSimParameters(NodeParameters):
    steps: int = parameter(60, "T, steps per episode", lo=1, hi=1_000_000, dynamic=True)
    sigma2: float = like(PerturbationConfig, "sigma2", dynamic=True)
    t0: int = like(PerturbationConfig, "t0", dynamic=True)
    seed: int = like(PerturbationConfig, "seed", dynamic=True)
    perturbation: str = like(PerturbationConfig, "kind", dynamic=True)
    rate: float = parameter(0.0, "real-time pacing: ticks per second (0: as fast as the lockstep allows)", lo=0.0,
                            hi=100000.0)
    step_period: float = parameter(1.0 / 60.0, "dt: stamp increment per step (s), and the time the body runs per "
                                   "step; with rate = 1/dt the stamps follow the wall clock; body mujoco: a whole "
                                   "number of physics_step (refused at start otherwise); clock realtime: the "
                                   "letter's rate, each step's deadline", lo=0.0, hi=3600.0, open_low=True)
    control_rate: float = parameter(200.0, "clock realtime: the body's control rate (Hz): it steps its physics on "
                                    "the wall clock (physics_step) and publishes joint_states this often, and ticks "
                                    "each step at the first control tick at or after its stamp (a multiple of "
                                    "1/step_period keeps them on time)", lo=1.0, hi=10000.0)
    timeout: float = parameter(2.0, "seconds to wait for m*ₜ before aborting the episode", lo=0.0, hi=3600.0,
                               open_low=True)
    publish_markers: bool = parameter(True, "publish arm/pen_trace")
    sensor_sigma: float = like(SensorConfig, "sigma", dynamic=True)
    sensor_delay: int = like(SensorConfig, "delay", dynamic=True)
    sensor_seed: int = like(SensorConfig, "seed", dynamic=True)
    link_lengths: tuple[float, ...] = like(ArmConfig, "link_lengths", dynamic=True,
                                           suffix="; may change between episodes (a change of body)")
    base: tuple[float, ...] = like(ArmConfig, "base")
    joint_offsets: tuple[float, ...] = like(ArmConfig, "joint_offsets")
    joint_scale: float = like(ArmConfig, "joint_scale")
    body: str = parameter("kinematic", "what executes the commands: 'kinematic', the arm's kinematics (θ and the pen "
                          "at once), or 'mujoco', the arm simulated by MuJoCo with position servos (lockstep: "
                          "step_period of physics per step)", choices=("kinematic", "mujoco"))
    mjcf: str = like(MujocoBodyConfig, "mjcf")
    kp: float = like(MujocoBodyConfig, "kp")
    kv: float = like(MujocoBodyConfig, "kv")
    physics_step: float = like(MujocoBodyConfig, "timestep")
