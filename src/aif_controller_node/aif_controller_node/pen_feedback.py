"""The controller and the arm's pen: its forward model learned from arm/pen, its sensory error
from arm/pen_measured (the parameters that choose them, and what a step waits for then).

- :class:`PenLearning`: the learned forward model f̂ adapting online from arm/pen. Per step t the
  controller sends m*ₜ (stamp sₜ) and the arm answers with arm/pen yₜ = f(m*ₜ) at the same stamp;
  f̂ then takes one SGD step on ½‖f̂(m*ₜ) − yₜ‖², exactly as ``EpisodeRunner`` does with its
  ``forward_learner``. Step t + 1 is controlled with the f̂ that has learned from step t (as
  in-process): it waits for that pen (the arm publishes the tick pₜ₊₁ before yₜ).
- :class:`PenSensing`: the measured sensory error (:class:`pcaif_model.sensing.MeasuredError`),
  keyed by stamps: step t waits for arm/pen_measured of step t − 1 − k.
- :class:`~aif_controller_node.body_states.BodyStates`: the forward model through the body's
  dynamics; in lockstep step t waits for the joint_states after step t − 1.

:class:`HeldStep` is the one step held back until what it waits for has come.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from aif_controller_node.body_states import BodyStates
from aif_controller_node.parameters import AIFControllerParameters
from pcaif_model.arm import Arm
from pcaif_model.forward_model import (
    ForwardModel,
    ForwardModelFileError,
    ForwardModelKind,
    LearnedForwardModel,
    load_forward_model,
)
from pcaif_model.sensing import MeasuredError, SensingConfig, SensorySource
from pcaif_ros.episodes import EpisodeInfo
from pcaif_ros.params import Params

__all__ = ["PenLearning", "PenSensing", "HeldStep", "PenFeedback", "declare_forward_model", "declare_sensing"]


@dataclass
class HeldStep:
    stamp: Any  # the step's header stamp
    inputs: dict[str, np.ndarray]
    since: float = field(default_factory=time.monotonic)


class PenLearning:
    """The commands sent and the pen awaited."""

    def __init__(self, model: LearnedForwardModel) -> None:
        self.model = model
        self.sent: dict[int, np.ndarray] = {}  # stamp -> m* sent with it (the last few)
        self.awaiting: int | None = None  # stamp of the step whose pen f̂ has not learned from yet

    def sent_command(self, stamp: int, m_star: np.ndarray) -> None:
        self.sent[stamp] = np.array(m_star, dtype=np.float64)
        for old in sorted(self.sent)[:-8]:
            del self.sent[old]
        self.awaiting = stamp

    def ready(self) -> bool:
        """Whether f̂ has learned from the pen of the last step sent."""
        return self.awaiting is None

    def observe(self, stamp: int, pen: np.ndarray) -> None:
        """Learn from the pen of step ``stamp``. KeyError: no command was sent with that stamp;
        ValueError: f̂ diverged (the model is left as it was)."""
        u = self.sent.pop(stamp)
        if self.awaiting is not None and stamp >= self.awaiting:
            self.awaiting = None
        self.model.learn(u[None, :], pen[None, :])

    def give_up(self) -> None:
        self.awaiting = None


class PenSensing:
    """The measured sensory error of a batch-1 controller, keyed by stamps."""

    def __init__(self, error: MeasuredError) -> None:
        self.error = error

    def needs(self, t: int | None) -> int | None:
        """The step whose reading step t needs (None: none, or the step is not known yet)."""
        if t is None:
            return None
        s = self.error.reading_step(t)
        return s if s >= 0 and self.error.config.source is SensorySource.MEASURED else None

    def has(self, key: int) -> bool:
        return self.error.has_reading(key)

    def prepare(self, m: np.ndarray, key: int | None) -> None:
        """Set the controller's offset for m̃ (1, J) from the reading stamped ``key`` (None: none)."""
        self.error.prepare(m, key)



class PenFeedback:
    """The learning, the sensing and the body states of one controller (each may be None) and the
    one step held back until what it waits for (arm/pen, arm/pen_measured, joint_states, the
    episode's begin) has come."""

    def __init__(self, learning: PenLearning | None, sensing: PenSensing | None, body: BodyStates | None = None) -> None:
        self.learning = learning
        self.sensing = sensing
        self.body = body
        self.held: HeldStep | None = None

    def busy(self) -> bool:
        return self.held is not None or (self.learning is not None and not self.learning.ready())

    def reading_key(self, info: EpisodeInfo | None, stamp: int) -> int | None:
        """The stamp of the reading the step of ``stamp`` needs, or None."""
        if self.sensing is None or info is None:
            return None
        s = self.sensing.needs(info.step_of(stamp))
        return None if s is None else info.stamp_of(s)

    def waiting_for(self, info: EpisodeInfo | None, stamp: int) -> str | None:
        """The topic key the step of ``stamp`` still waits for (None: it can run)."""
        if self.learning is not None and not self.learning.ready():
            return "pen"
        if self.sensing is not None:
            if info is None or info.step_of(stamp) is None:
                return "begin"
            key = self.reading_key(info, stamp)
            if key is not None and not self.sensing.has(key):
                return "pen_measured"
        if self.body is not None and self.body.lockstep:
            if info is None or info.step_of(stamp) is None:
                return "begin"
            if self.body.waits(info, stamp):
                return "joint_states"
        return None

    def admit(self, info: EpisodeInfo | None, stamp: Any, stamp_ns: int, inputs: dict[str, np.ndarray]) -> bool:
        """Whether the step can run now; if not, it is held."""
        if self.waiting_for(info, stamp_ns) is None:
            return True
        self.held = HeldStep(stamp, inputs)
        return False

    def release(self, info: EpisodeInfo | None, stamp_ns: int) -> HeldStep | None:
        """The held step, if it can run now (``stamp_ns``: its stamp)."""
        if self.held is not None and self.waiting_for(info, stamp_ns) is None:
            held, self.held = self.held, None
            return held
        return None

    def expired(self, info: EpisodeInfo | None, stamp_ns: int, timeout: float) -> tuple[HeldStep, str] | None:
        """The held step and what it waited for, once it waited longer than ``timeout``; it then
        runs on the forward model alone (and f̂ skips the step it did not see)."""
        held = self.held
        if held is None or time.monotonic() - held.since <= timeout:
            return None
        what = self.waiting_for(info, stamp_ns) or "pen"
        self.held = None
        if self.learning is not None:
            self.learning.give_up()
        return held, what

    def before_control(self, info: EpisodeInfo | None, stamp_ns: int, m: np.ndarray, fall_back: bool) -> None:
        if self.sensing is not None:
            self.sensing.prepare(m, None if fall_back else self.reading_key(info, stamp_ns))
        if self.body is not None:
            self.body.prepare(info, stamp_ns)

    def after_control(self, stamp_ns: int, m_star: np.ndarray) -> None:
        """m*(1, J) was sent with ``stamp_ns``."""
        if self.learning is not None:
            self.learning.sent_command(stamp_ns, m_star[0])
        if self.sensing is not None:
            self.sensing.error.sent(stamp_ns, m_star)


def declare_forward_model(P: Params, v: AIFControllerParameters,
                          arm: Arm | None) -> tuple[ForwardModel | None, PenLearning | None]:
    """The forward_model, forward_model_file and forward_lr parameters: the controller's f (the
    arm, or the learned f̂) and, for f̂, its learning from arm/pen. (None, None) on bad values
    (collected in ``P``)."""
    kind, fm_file, forward_lr = v.forward_model, v.forward_model_file, v.forward_lr
    if kind != ForwardModelKind.LEARNED.value:  # dynamics: aif_controller_node.body_states
        if fm_file and kind != ForwardModelKind.DYNAMICS.value:
            P.fail("forward_model_file", f"given ({fm_file!r}) but forward_model is {kind!r}: set forward_model:=learned")
        return arm, None
    if not fm_file:
        P.fail("forward_model_file", "forward_model = learned needs a forward model file (pcaif babble)")
        return None, None
    try:
        ff = load_forward_model(fm_file)
    except ForwardModelFileError as exc:
        P.fail("forward_model_file", str(exc))
        return None, None
    if arm is not None and ff.model.n_joints != arm.n_joints:
        P.fail("forward_model_file", f"{fm_file}: a forward model of {ff.model.n_joints} joints for an arm of "
               f"{arm.n_joints}")
        return None, None
    learning = PenLearning(ff.model.copy(lr=forward_lr))
    return learning.model, learning


def declare_sensing(P: Params, v: AIFControllerParameters, forward: ForwardModel | None) -> PenSensing | None:
    """The sensory_source, delay_compensation and sensor_delay parameters: None for the forward
    model's sensory error (or bad values, collected in ``P``), else the measured error."""
    source, compensate, delay = v.sensory_source, v.delay_compensation, v.sensor_delay
    try:
        cfg = SensingConfig(SensorySource.parse(source), compensate, delay)
    except ValueError as exc:
        P.fail("sensory_source/delay_compensation", str(exc))
        return None
    if cfg.source is SensorySource.FORWARD_MODEL or forward is None:
        return None
    return PenSensing(MeasuredError(forward, cfg))
