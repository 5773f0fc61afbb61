"""The controller's forward model through the body's dynamics (``forward_model`` = dynamics): the
pen one step period after the command, predicted by :class:`pcaif_model.body_dynamics.DynamicsForwardModel`
from the latest measured state of the body, which the arm (or any body behind ros2_control)
sends on ``joint_states``; the dynamics are a file of ``pcaif babble-body`` (``forward_model_file``),
whose joint names say which joints of ``joint_states`` are the arm's, in which order.

As ``EpisodeRunner`` tells its dynamics model the plant's state at rest and after every step:

- lockstep: step t starts from the state after step t − 1 (stamped with step t − 1's stamp; for
  step 0 the body at rest, which the arm sends at the episode's begin stamped one step period
  before step 0), and waits for it, so the graph computes what the core does;
- real time: step t starts from the body's state at its boundary (stamped with step t's stamp:
  the arm sends it just before the tick pₜ) when it has come, else from the latest joint state of
  its episode the controller has (the body at rest or later), without waiting.

With ``latency_compensation`` (real time, a file of ``pcaif babble-body --latency-aware``) the
prediction is :class:`pcaif_model.latency_dynamics.LatencyForwardModel`'s, from the state's
position, velocity and effort, for the command reaching the body the time since the state's stamp
plus ``latency_margin`` after it (the wall clock when the step's control starts: the stamps are the
system clock's).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from aif_controller_node.parameters import AIFControllerParameters
from pcaif_model.arm import Arm
from pcaif_model.body_dynamics import DynamicsForwardModel
from pcaif_model.dynamics_file import DynamicsFileError, load_dynamics
from pcaif_model.forward_model import ForwardModelKind
from pcaif_model.latency_dynamics import LatencyForwardModel
from pcaif_model.sensing import SensorySource
from pcaif_ros.episodes import EpisodeInfo
from pcaif_ros.params import Params

__all__ = ["BodyStates", "declare_dynamics"]

KEEP = 16  # joint states kept (by stamp): a step needs the one just before it


class LatencyCompensation:
    """The latency a step's command is expected to reach the body with: the wall clock ``wall``
    (ns) minus the step's stamp (its boundary: the model for every latency is indexed by the time
    into the step), plus ``margin`` s."""

    def __init__(self, wall: Callable[[], int], margin: float) -> None:
        self.wall, self.margin = wall, float(margin)

    def latency(self, stamp: int) -> float:
        return (self.wall() - stamp) / 1e9 + self.margin


class BodyStates:
    """The joint states received (by stamp) and the dynamics forward model they start."""

    def __init__(self, model: DynamicsForwardModel | LatencyForwardModel, joint_names: tuple[str, ...], lockstep: bool,
                 compensation: LatencyCompensation | None = None) -> None:
        self.model = model
        self.joint_names = joint_names
        self.lockstep = lockstep
        self.compensation = compensation  # with a LatencyForwardModel
        self.states: dict[int, tuple[np.ndarray, ...]] = {}  # stamp -> (position, velocity[, effort])

    @property
    def efforts(self) -> bool:
        """Whether the model needs the joints' efforts."""
        return isinstance(self.model, LatencyForwardModel)

    @property
    def step_period(self) -> float:
        return self.model.dynamics.step_period

    def received(self, stamp: int, *joints: np.ndarray) -> None:
        """A state: position, velocity (and effort, when :attr:`efforts`) (J,) each."""
        self.states[stamp] = joints
        for old in sorted(self.states)[:-KEEP]:
            del self.states[old]

    def needed(self, info: EpisodeInfo, stamp: int) -> int:
        """Lockstep: the stamp of the state the step of ``stamp`` starts from (the step before's)."""
        return stamp - info.dt_ns

    def waits(self, info: EpisodeInfo, stamp: int) -> bool:
        """Lockstep: whether the state the step starts from has not come yet."""
        return self.lockstep and self.needed(info, stamp) not in self.states

    def prepare(self, info: EpisodeInfo | None, stamp: int) -> None:
        """Start the prediction of the step of ``stamp`` from its state (lockstep; real time: the
        state at its boundary), or from the latest of its episode (real time, or a lockstep step that gave up waiting); with none,
        from the latest state received at all; with none at all, the body at rest (θ = the joint
        offsets, at rest: :class:`pcaif_model.body.Body`)."""
        key: int | None = None
        if info is not None and self.lockstep and self.needed(info, stamp) in self.states:
            key = self.needed(info, stamp)
        elif not self.lockstep and stamp in self.states:  # real time: the body at the step's boundary
            key = stamp
        elif self.states:
            current = [s for s in self.states if info is None or s >= info.stamp0_ns - info.dt_ns]
            key = max(current) if current else max(self.states)
        if key is None:
            rest = np.asarray(self.model.arm.joint_map.offsets, dtype=np.float64)
            joints: tuple[np.ndarray, ...] = (rest, np.zeros(rest.size), np.zeros(rest.size))
        else:
            joints = self.states[key]
        if isinstance(self.model, LatencyForwardModel):
            if self.compensation is not None:  # into this step, also when it starts from an older state
                self.model.expect(self.compensation.latency(stamp))
            self.model.observe_joints(*(j[None, :] for j in joints[:3]))
        else:
            self.model.observe_joints(joints[0][None, :], joints[1][None, :])


def declare_dynamics(P: Params, v: AIFControllerParameters, arm: Arm | None, lockstep: bool,
                     wall: Callable[[], int]) -> BodyStates | None:
    """The forward model through the dynamics of ``forward_model_file`` when ``forward_model`` is
    dynamics (else None; None too on a bad file, the reason collected in ``P``); with
    ``latency_compensation``, through its model for every latency, on the wall clock ``wall`` (ns)."""
    if v.forward_model != ForwardModelKind.DYNAMICS.value:
        if v.latency_compensation:
            P.fail("latency_compensation", "latency_compensation needs forward_model = dynamics (a dynamics file of "
                   "pcaif babble-body --latency-aware)")
        return None
    if not v.forward_model_file:
        P.fail("forward_model_file", "forward_model = dynamics needs a body dynamics file (pcaif babble-body)")
        return None
    try:
        df = load_dynamics(v.forward_model_file)
    except DynamicsFileError as exc:
        P.fail("forward_model_file", str(exc))
        return None
    if arm is None:
        return None
    if df.arm != arm.config:
        P.fail("forward_model_file", f"{v.forward_model_file}: dynamics babbled on the arm {df.arm.to_dict()}, this "
               f"controller's arm is {arm.config.to_dict()}")
        return None
    if v.sensory_source != SensorySource.FORWARD_MODEL.value:
        P.fail("sensory_source", "forward_model = dynamics predicts the pen from joint_states; it takes the forward "
               "model's sensory error (sensory_source forward_model)")
        return None
    if v.latency_compensation:
        if lockstep:
            P.fail("latency_compensation", "latency_compensation is for clock realtime (in lockstep every command "
                   "reaches the body at its step's start)")
            return None
        if df.latency is None:
            P.fail("latency_compensation", f"{v.forward_model_file} has no model for every latency (babble it with "
                   "pcaif babble-body --latency-aware)")
            return None
        return BodyStates(LatencyForwardModel(arm, df.latency), df.joint_names, lockstep,
                          LatencyCompensation(wall, v.latency_margin))
    return BodyStates(DynamicsForwardModel(arm, df.dynamics), df.joint_names, lockstep)
