"""The step protocol of the whole architecture, written once.

Per step t (every module, in-process or as a ROS node)::

    1. prior      visual:  oᵛₜ = W_outᵀ tanh hᵛₜ            motor:  mₜ = W_outᵀ tanh hᵐₜ
                  arm:     disturbance pₜ (0 for t ≤ t₀)
    2. correct    controller:  m̃ₜ = mₜ + pₜ,  oᵐₜ = f(m̃ₜ),  eₜ = oᵐₜ − T(oᵛₜ),  m*ₜ
                               (precision weighting: both corrections scaled by their trust)
                  arm:         sends θ = offset + s·tanh(m*ₜ) to its body and advances it one step
                               period (the kinematic body: pen at f(m*ₜ) at once)
    3. posterior  motor:  target m*ₜ with (α_hᵐ, α_cᵐ)          visual→motor pathway
                  visual: target T⁻¹(oᵐₜ) with (α_hᵛ, α_cᵛ),     motor→visual pathway
                          or a teacher's demonstration when one is given

:class:`PCRNNUnit` (one RNN in an episode) and :class:`ArmSimulator` (the plant) are what the
ROS nodes wrap (the plant is in :mod:`pcaif_model.plant`); :class:`EpisodeRunner` is the same
protocol as an in-process loop over a batch.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pcaif_model.arm import Arm
from pcaif_model.body_dynamics import DynamicsForwardModel
from pcaif_model.controller import ActiveInferenceController
from pcaif_model.forward_model import LearnedForwardModel
from pcaif_model.latency_dynamics import LatencyForwardModel
from pcaif_model.learning import LocalLearner
from pcaif_model.pcrnn import PCRNN, PCRNNState, Posterior, Prior, check_rate
from pcaif_model.plant import (
    DEFAULT_STEP_PERIOD,
    ArmSimulator,
    PerturbationConfig,
    perturbation_noise,
)
from pcaif_model.sensing import SensoryChannel
from pcaif_model.validation import check_array

__all__ = [
    "PerturbationConfig",
    "perturbation_noise",
    "PCRNNUnit",
    "ReplayUnit",
    "ArmSimulator",
    "DEFAULT_STEP_PERIOD",
    "EpisodeRunner",
    "Trace",
    "TRACE_SIGNALS",
]


class PCRNNUnit:
    """One PC-RNN taking part in episodes: model, current state, posterior gains and learner.

    ``predict()`` is step 1 (prior), ``correct(target)`` is step 3 (posterior, learning, advance).
    """

    def __init__(
        self,
        model: PCRNN,
        alpha_h: float = 0.0,
        alpha_c: float = 0.0,
        project: bool = False,
        learner: LocalLearner | None = None,
    ) -> None:
        self.model = model
        self.alpha_h = check_rate("alpha_h", alpha_h)
        self.alpha_c = check_rate("alpha_c", alpha_c)
        self.project = bool(project)
        self.learner = learner
        self.state: PCRNNState | None = None
        self.prior_: Prior | None = None
        self.post_: Posterior | None = None

    def reset(self, causes: np.ndarray) -> None:
        """Start an episode with causes c₋₁ (B, p); pending learning of a previous one is dropped."""
        if self.learner is not None:
            self.learner.discard()
        self.state = self.model.reset(causes)
        self.prior_ = self.post_ = None

    @property
    def t(self) -> int:
        if self.state is None:
            raise RuntimeError("reset() the unit before stepping it")
        return self.state.t

    def predict(self) -> np.ndarray:
        """Prior of the current step: xₜ (B, k)."""
        if self.state is None:
            raise RuntimeError("reset() the unit before stepping it")
        if self.prior_ is not None:
            raise RuntimeError(f"step {self.state.t}: predict() called twice without correct()")
        self.prior_ = self.model.prior(self.state)
        return self.prior_.x

    def correct(self, target: np.ndarray | None) -> Posterior:
        """Posterior of the current step towards ``target`` (None: free run), then advance."""
        if self.prior_ is None:
            raise RuntimeError("correct() before predict()")
        post = self.model.posterior(self.prior_, target, self.alpha_h, self.alpha_c, self.project)
        if self.learner is not None:
            self.learner.observe(self.prior_, post)
        self.state = self.model.advance(self.prior_, post)
        self.prior_, self.post_ = None, post
        return post

    def end_episode(self) -> None:
        """Apply episode-schedule learning, if any."""
        if self.learner is not None:
            self.learner.finish()


class ReplayUnit:
    """Stands in for a PC-RNN with a recorded output stream (B, T, k): ``predict()`` returns the
    recording, ``correct()`` only checks the target. A frozen, free-running model and its
    recording are interchangeable, in-process as in the graph (a replayed bag)."""

    def __init__(self, outputs: np.ndarray) -> None:
        self.outputs = check_array("replayed outputs", outputs, (None, None, None))
        self._t = 0

    def reset(self, causes: np.ndarray) -> None:
        if causes.shape[0] != self.outputs.shape[0]:
            raise ValueError(f"{causes.shape[0]} episodes but {self.outputs.shape[0]} replayed streams")
        self._t = 0

    @property
    def t(self) -> int:
        return self._t

    def predict(self) -> np.ndarray:
        if self._t >= self.outputs.shape[1]:
            raise ValueError(f"the replayed stream has only {self.outputs.shape[1]} steps")
        return self.outputs[:, self._t]

    def correct(self, target: np.ndarray | None) -> Posterior:
        x = self.outputs[:, self._t]
        self._t += 1
        eps = None if target is None else x - target
        empty = np.zeros((x.shape[0], 0))
        return Posterior(eps=eps, h=empty, eps_h=empty, c=empty)

    def end_episode(self) -> None:
        pass


TRACE_SIGNALS = {
    # name: (symbol in the paper, meaning)
    "o_v": ("oᵛₜ", "visual prediction (prior of the visual PC-RNN)"),
    "eps_v": ("εᵛₜ", "visual prediction error oᵛₜ − target"),
    "c_v": ("cᵛₜ", "visual hidden causes after the posterior"),
    "m": ("mₜ", "motor prediction (prior of the motor PC-RNN)"),
    "p": ("pₜ", "disturbance added to the motor output"),
    "m_star": ("m*ₜ", "corrected motor command, target of the motor PC-RNN"),
    "eps_m": ("εᵐₜ", "motor prediction error mₜ − m*ₜ"),
    "c_m": ("cᵐₜ", "motor hidden causes after the posterior"),
    "o_m": ("oᵐₜ", "motor prediction through the forward model, f(mₜ + pₜ)"),
    "goal": ("T(oᵛₜ)", "visual prediction after scaling / rotation, the controller's goal"),
    "error": ("eₜ", "sensory prediction error oᵐₜ − T(oᵛₜ)"),
    "error_sq": ("‖eₜ‖²", "squared norm of the sensory error (free-energy proxy)"),
    "active": ("", "intermittent control fired"),
    "precision": ("Πₜ", "precisions of the sensory, visual and motor errors before step t (pcaif_model.precision)"),
    "trust": ("w_v, w_m", "trust of the visual→motor and the motor→visual pathway from those precisions"),
    "joints": ("θₜ", "executed joint angles"),
    "pen": ("f(uₜ)", "pen position of the executed command"),
}


@dataclass
class Trace:
    """Every signal of an episode batch, each (B, T, ...) (see :data:`TRACE_SIGNALS`)."""

    signals: dict[str, np.ndarray] = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.signals[name]


class EpisodeRunner:
    """The step protocol as an in-process loop over a batch of episodes."""

    def __init__(
        self,
        visual: PCRNNUnit | ReplayUnit,
        motor: PCRNNUnit,
        controller: ActiveInferenceController,
        plant: ArmSimulator | None = None,
        forward_learner: LearnedForwardModel | None = None,
        sensing: SensoryChannel | None = None,
        dynamics: DynamicsForwardModel | LatencyForwardModel | None = None,
    ) -> None:
        """``forward_learner``: a learned forward model that takes one SGD step per step from the
        executed command and the pen the plant reports (the controller's f̂, adapting online).
        ``sensing``: the pen sensor and the measured sensory error (:mod:`pcaif_model.sensing`);
        the controller's forward model must then be ``sensing.forward_model``.
        ``dynamics``: the controller's forward model through the body's dynamics
        (:mod:`pcaif_model.body_dynamics`), told the plant's body state at rest and after every step."""
        if dynamics is not None and controller.arm is not dynamics:
            raise ValueError("with a dynamics forward model the controller's forward model must be that model")
        if sensing is not None and controller.arm is not sensing.forward_model:
            raise ValueError("with a sensory channel the controller's forward model must be sensing.forward_model")
        self.visual = visual
        self.motor = motor
        self.controller = controller
        if plant is None:
            if not isinstance(controller.arm, Arm):
                raise ValueError("a controller with a learned forward model needs the plant (an ArmSimulator) given")
            plant = ArmSimulator(controller.arm)
        self.plant = plant
        self.forward_learner = forward_learner
        self.sensing = sensing
        self.dynamics = dynamics

    def run(
        self,
        causes_v: np.ndarray,
        causes_m: np.ndarray,
        steps: int = 60,
        episodes: list[int] | None = None,
        teacher: np.ndarray | None = None,
        record: bool = True,
    ) -> Trace:
        """Run one episode per row of the causes; ``teacher`` (B, T, 2), if given, replaces oᵐ
        as the visual target. Returns the trace (empty if ``record`` is False)."""
        batch = causes_v.shape[0]
        if causes_m.shape[0] != batch:
            raise ValueError(f"{causes_v.shape[0]} visual causes but {causes_m.shape[0]} motor causes")
        if teacher is not None:
            teacher = check_array("teacher trajectories", teacher, (batch, steps, 2))
        self.visual.reset(causes_v)
        self.motor.reset(causes_m)
        self.plant.begin(list(range(batch)) if episodes is None else episodes, steps)
        self.controller.begin(batch)
        if self.dynamics is not None:
            assert self.plant.state is not None
            self.dynamics.observe(self.plant.state)
        if self.sensing is not None:
            self.sensing.begin(list(range(batch)) if episodes is None else episodes, steps)
        rec: dict[str, list[Any]] = {k: [] for k in TRACE_SIGNALS} if record else {}  # arrays (eps: not None with a target)
        for t in range(steps):
            o_v = self.visual.predict()
            m = self.motor.predict()
            p = self.plant.disturbance(t)
            if self.sensing is not None:
                self.sensing.before_step(t, m + p)
            ctrl = self.controller.step(m, o_v, p)
            joints, pen = self.plant.execute(ctrl.m_star)
            if self.dynamics is not None:
                assert self.plant.state is not None
                self.dynamics.observe(self.plant.state)
            if self.sensing is not None:
                self.sensing.after_step(t, ctrl.m_star, pen)
            if self.forward_learner is not None:
                self.forward_learner.learn(ctrl.m_star, pen)
            post_m = self.motor.correct(ctrl.m_star)
            post_v = self.visual.correct(ctrl.visual_target if teacher is None else teacher[:, t])
            if record:
                for name, value in (
                    ("o_v", o_v), ("eps_v", post_v.eps), ("c_v", post_v.c), ("m", m), ("p", p),
                    ("m_star", ctrl.m_star), ("eps_m", post_m.eps), ("c_m", post_m.c),
                    ("o_m", ctrl.o_m), ("goal", ctrl.goal), ("error", ctrl.error),
                    ("error_sq", ctrl.error_sq), ("active", ctrl.active), ("precision", ctrl.precision),
                    ("trust", ctrl.trust), ("joints", joints), ("pen", pen),
                ):
                    rec[name].append(value)
        self.motor.end_episode()
        self.visual.end_episode()
        return Trace({k: np.stack(v, axis=1) for k, v in rec.items()})
