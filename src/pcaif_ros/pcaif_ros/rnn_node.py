"""The part the visual and the motor PC-RNN nodes share: one :class:`pcaif_model.episode.PCRNNUnit`
(batch 1) driven by messages.

Per episode (announced by the arm on ``episode/begin``): reset the unit with the letter's causes,
publish the prior of step 0. Then, for each target message stamped with the current step:
posterior (``PCRNNUnit.correct``, local learning inside it when enabled), publish the prior of the
next step first (it is on the critical path of the lockstep), then the step's error and causes.
After the last step: ``end_episode()`` (episode-schedule learning) and a ``done`` status.
``model`` and the gains (``dynamic_names``) can be set between episodes.
A begin of another run (``run_id``) is rejected; a target with a stamp of no step of the
episodes so far (or ahead of the lockstep) is foreign and rejected.
A target that does not come within ``timeout`` aborts the episode (learning of the aborted
episode is discarded) with an ``aborted`` status naming the step. With ``clock`` realtime a target
is due by its step's deadline instead (:mod:`pcaif_ros.scheduler`): a step whose target has not
come by then runs without it (the posterior of a free run: no error published), counted; the
``done`` status and a status on ``/diagnostics`` at the end of each episode carry the misses.
"""

from __future__ import annotations

from abc import ABCMeta, abstractmethod
from typing import Any, cast

import numpy as np
from std_msgs.msg import String

from pcaif_model.episode import PCRNNUnit
from pcaif_model.learning import LearningRates, LocalLearner, Schedule
from pcaif_model.models import ModelFile, ModelFileError, load_model, save_model
from pcaif_model.paths import default_model
from pcaif_model.pcrnn import PCRNN, Posterior
from pcaif_model.preprocessing import parse_letters
from pcaif_model.recognition import HypothesisUnit
from pcaif_ros import topics
from pcaif_ros.boundary_timer import BoundaryTimer
from pcaif_ros.convert import Rejected, Stamp, VectorOut, stamp_ns, to_stamp
from pcaif_ros.diagnostics import DiagnosticsOut
from pcaif_ros.episodes import EpisodeInfo
from pcaif_ros.node_base import GraphNode
from pcaif_ros.node_parameters import PCRNNNodeParameters
from pcaif_ros.params import StartupError
from pcaif_ros.scheduler import (
    Admission,
    AwaitedSteps,
    Policy,
    Verdict,
)
from pcaif_ros.status import StatusEvent

__all__ = ["PCRNNNodeBase", "StepUnit"]

StepUnit = PCRNNUnit | HypothesisUnit  # what a PC-RNN node wraps: the network, or its letter hypotheses


class PCRNNNodeBase(GraphNode, metaclass=ABCMeta):
    kind = ""  # "visual" or "motor"
    target_key = ""  # topic key of the target stream
    # set by the subclasses' __init__ (through require())
    mf: ModelFile
    unit: StepUnit
    timeout: float
    learning: bool
    prior_key = ""
    error_key = ""
    causes_key = ""

    dynamic_names: tuple[str, ...] = ("model", "alpha_h")  # parameters that may be set between episodes
    project = False  # causes clipped and renormalised after their update (the paper's inference)

    # -- set-up ------------------------------------------------------------------------------
    def declare_model(self, v: PCRNNNodeParameters) -> str:
        """Check ``letters``; the model path asked for (empty: a shipped one)."""
        self.required_letters: tuple[str, ...] = ()
        try:
            self.required_letters = parse_letters(v.letters) if v.letters.strip() else ()
        except ValueError as exc:
            self.params.fail("letters", str(exc))
        return v.model

    def _read_model(self, path: str) -> ModelFile:
        """The model file at ``path`` (empty: the shipped one that knows ``letters``); ValueError
        naming the problem, also when the model does not know every letter of ``letters``."""
        if not path:
            path = str(default_model(self.kind, self.required_letters or None))
        try:
            mf = load_model(path, kind=self.kind)
        except ModelFileError as exc:
            raise ValueError(str(exc)) from None
        unknown = [c for c in self.required_letters if c not in mf.letters]
        if unknown:
            raise ValueError(f"{path}: knows the letters {''.join(mf.letters)}, not {', '.join(unknown)} asked for by "
                             f"`letters` (leave `model` empty to get the shipped model that knows them)")
        return mf

    def _load(self, path: str) -> ModelFile | None:
        try:
            return self._read_model(path)
        except ValueError as exc:
            self.params.fail("model", str(exc))
            return None

    def _learner(self, enabled: bool, schedule: str, lr_out: float, lr_rec: float,
                 model: PCRNN | None) -> LocalLearner | None:
        if not enabled or model is None:
            return None

        return LocalLearner(model, LearningRates.uniform(lr_out, lr_rec), cast(Schedule, schedule))  # a declared choice

    def make_unit(self, mf: ModelFile, alpha_h: float, alpha_c: float, learner: LocalLearner | None) -> StepUnit:
        """The step-protocol unit this node wraps (the visual node's recognition replaces it)."""
        return PCRNNUnit(mf.model, alpha_h=alpha_h, alpha_c=alpha_c, project=self.project, learner=learner)

    def _build_unit(self, mf: ModelFile, alpha_h: float, alpha_c: float,
                    learner: LocalLearner | None) -> StepUnit | None:
        try:
            return self.make_unit(mf, alpha_h, alpha_c, learner)
        except ValueError as exc:
            self.params.fail("alpha_h/alpha_c", str(exc))
            return None

    def _common_io(self) -> None:
        n = self.mf.model.config.n_out
        self.causes_out = VectorOut(list(self.mf.letters))
        self.policy = Policy.parse(self.process_options.clock)
        self.schedule = AwaitedSteps(self.target_key, float(self.timeout), self.policy,
                                     wall=self.wall_ns)
        self.diagnostics = DiagnosticsOut(self.publisher("diagnostics"), self.node_name,
                                          ("episode", "steps", "misses"))  # clock realtime only
        self.realtime = self.policy is Policy.REALTIME
        self.deadlines = BoundaryTimer(self, self._check_deadline)  # clock realtime
        self.episodes_done = 0
        self.prior_pub = self.publisher(self.prior_key)
        self.error_pub = self.publisher(self.error_key)
        self.causes_pub = self.publisher(self.causes_key)
        self.subscribe("begin", self._on_begin)
        self.subscribe(self.target_key, self._on_target)
        self.create_timer(min(0.1, self.timeout / 4.0), self._check_timeout)
        self.get_logger().info(
            f"{self.kind} PC-RNN ready: n={self.mf.model.config.n_hidden}, outputs={n}, letters="
            f"{''.join(self.mf.letters)}, target from {topics.topic(self.target_key).name}, "
            + ("clock realtime (a target after its step's deadline is missed)" if self.realtime else
               f"timeout {self.timeout} s"))

    # -- run-time parameters (between episodes) ------------------------------------------------
    def busy(self) -> str | None:
        info = self.schedule.info
        return f"episode {info.episode} is running (step {self.schedule.t})" if info is not None else None

    def check_gains(self, alpha_h: float, alpha_c: float) -> None:
        """Subclasses refuse gain combinations their mode does not allow (ValueError)."""

    def reconfigure(self, values: dict[str, Any]) -> None:
        """New gains and/or a new model file (reloaded whenever ``model`` is set; it must be for
        the same letters and outputs). Learning goes on with the same rates; a new model gets a
        new learner."""
        v = self.current(self.dynamic_names, values)
        alpha_h, alpha_c = float(v["alpha_h"]), float(v.get("alpha_c", 0.0))
        self.check_gains(alpha_h, alpha_c)
        mf, learner = self.mf, self.unit.learner
        if "model" in values:
            mf = self._read_model(str(values["model"]))
            old = self.mf.model.config
            if mf.letters != self.mf.letters or mf.model.config.n_out != old.n_out:
                raise ValueError(f"model {values['model']}: letters {''.join(mf.letters)} with {mf.model.config.n_out} "
                                 f"outputs, but this node runs letters {''.join(self.mf.letters)} with {old.n_out}")
            P = self.get_parameter
            learner = self._learner(self.learning, P("schedule").value, P("lr_out").value, P("lr_rec").value,
                                    mf.model)
        self.unit = self.make_unit(mf, alpha_h, alpha_c, learner)
        if mf is not self.mf:
            self.episodes_done = 0  # what a saved model records: the episodes it learned from
        self.mf = mf

    # -- hooks of the subclasses ---------------------------------------------------------------
    def causes_for(self, letter: str) -> np.ndarray:
        return self.mf.model.one_hot([self.mf.label(letter)])

    @abstractmethod
    def target_in(self, msg: Any) -> np.ndarray:
        """The target x*ₜ carried by a target message, validated (raises Rejected)."""

    @abstractmethod
    def publish_prior(self, stamp: Stamp, x: np.ndarray) -> None:
        """Publish the prior prediction xₜ (oᵛₜ or mₜ) with the step's stamp."""

    @abstractmethod
    def publish_error(self, stamp: Stamp, eps: np.ndarray) -> None:
        """Publish the prediction error εₜ with the step's stamp."""

    def on_reset(self) -> None:
        pass

    def on_posterior(self, stamp: Stamp, post: Posterior) -> None:
        """After a step's posterior was published (stamp: the step's)."""

    # -- episode -------------------------------------------------------------------------------
    def _on_begin(self, msg: String) -> None:
        try:
            info = EpisodeInfo.from_json(msg.data)
        except ValueError as exc:
            self.get_logger().error(str(exc))
            self.status(StatusEvent.ERROR, reason=str(exc))
            return
        if not self.owns("begin", info.run_id):
            return
        self.refresh_writers()
        abandoned = self.schedule.abort()
        if self.realtime:
            self.deadlines.stop()  # the episode before is over, whether or not this one can be run
        if abandoned is not None:
            self.get_logger().warning(f"episode {abandoned[0].episode} abandoned at step {abandoned[1]}: "
                                      f"episode {info.episode} begins")
        try:
            causes = self.causes_for(info.letter)
        except ValueError as exc:
            reason = (f"cannot take part in episode {info.episode}: {exc} (start it with `letters` naming every "
                      f"letter to write, e.g. -p letters:=all, or a `model` that knows them)")
            self.get_logger().error(reason)
            self.status(StatusEvent.ERROR, episode=info.episode, letter=info.letter, reason=reason)
            return
        self.unit.reset(causes)
        self.on_reset()
        self.schedule.begin(info)
        if self.realtime:
            self.deadlines.start(info)
        x = self.unit.predict()
        self.publish_prior(to_stamp(info.stamp0_ns), x[0])

    def _on_target(self, msg: Any) -> None:
        try:
            target = self.target_in(msg)
        except Rejected as exc:
            self.rejected(self.target_key, exc)
            return
        adm = self.schedule.offer(stamp_ns(msg.header.stamp))
        if adm.verdict is Verdict.READY:
            self._step(adm, target)
        elif adm.verdict is Verdict.MISSED:
            self._step(adm, None)  # its deadline passed: the step runs without it
        else:
            self.not_used(adm)

    def _check_deadline(self) -> None:
        """clock realtime: each step past its deadline, in order, runs without its target."""
        adm = self.schedule.due()
        while adm is not None:
            self._step(adm, None)
            adm = self.schedule.due()

    def _step(self, adm: Admission, target: np.ndarray | None) -> None:
        """The posterior of the awaited step (towards ``target``; None: a missed step, free), the
        next step's prior, the step's error and causes; the episode's end after its last step."""
        info = self.schedule.info
        assert info is not None and adm.step is not None  # READY or MISSED: the awaited step of the running episode
        post = self.unit.correct(None if target is None else target[None, :])
        if adm.step + 1 < info.steps:
            x = self.unit.predict()
            self.publish_prior(to_stamp(info.stamp_of(adm.step + 1)), x[0])
        here = to_stamp(adm.stamp)
        if post.eps is not None:
            self.publish_error(here, post.eps[0])
        self.causes_pub.send(self.causes_out, here, post.c[0])
        self.on_posterior(here, post)
        if self.schedule.advance() is not None:
            self.deadlines.stop()
            self.unit.end_episode()
            self.episodes_done += 1
            n, timing = self.schedule.misses, {"clock": self.policy.value, "missed": self.schedule.misses}
            if self.realtime:
                self.diagnostics.publish(self.schedule.wall(), f"episode {info.episode}: {n} of {info.steps} steps "
                                         "missed", {"episode": info.episode, "misses": n, "steps": info.steps}, warn=n > 0)
            self.status(StatusEvent.DONE, episode=info.episode, letter=info.letter, steps=info.steps,
                        **(timing if self.realtime else {}), **self.counts.as_dict())

    def _check_timeout(self) -> None:
        late = self.schedule.overdue()
        if late is None:
            return
        info, step = late
        reason = (f"no {topics.topic(self.target_key).name} message for step {step} of episode {info.episode} "
                  f"('{info.letter}') within {self.timeout} s: episode aborted")
        self.get_logger().error(reason)
        self.unit.reset(self.unit.model.uniform_causes(1))  # drops the aborted episode's learning
        self.status(StatusEvent.ABORTED, episode=info.episode, letter=info.letter, step=step, reason=reason)

    def shutdown_hook(self) -> None:
        path = getattr(self, "save_path", "")
        if path and getattr(self, "learning", False) and self.episodes_done:
            self.mf.info.setdefault("graph_learning", {})["episodes"] = self.episodes_done
            save_model(path, self.mf)
            self.get_logger().info(f"saved the learned {self.kind} model to {path} after {self.episodes_done} episodes")


def require(node: PCRNNNodeBase, mf: ModelFile | None, unit: StepUnit | None) -> tuple[ModelFile, StepUnit]:
    """The node's model file and unit, once every parameter is valid and both could be made
    (else StartupError: the node refuses to start)."""
    node.params.check()
    if mf is None or unit is None:
        raise StartupError("model could not be loaded")
    return mf, unit
