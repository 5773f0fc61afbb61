"""aif_controller node: the active-inference controller of the paper (a thin adapter over
``pcaif_model.controller.ActiveInferenceController``, batch 1).

Joins, by exact stamp, the three inputs of step t: visual/prediction (oᵛₜ), motor/prediction (mₜ)
and arm/disturbance (pₜ, the arm's tick). Then, exactly as ``EpisodeRunner``: step(mₜ + pₜ, oᵛₜ)
and publishes
  motor/target (m*ₜ: visual→motor pathway, to the motor node and the arm),
  visual/target (T⁻¹(oᵐₜ): motor→visual pathway, to the visual node),
  controller/motor_prediction (oᵐₜ), controller/goal (T(oᵛₜ)), controller/sensory_error (eₜ),
  controller/sensory_error_sq (‖eₜ‖²), controller/control_active (intermittent control fired),
  controller/precision (Π of the sensory, visual and motor errors) and controller/pathway_weights
  (the trust w_v, w_m they give the two pathways; ``pcaif_model.precision``).
The gain of the visual→motor pathway is alpha_m; the motor→visual gain is the visual node's α_h;
with ``weighting`` 'precision' both corrections are scaled by their trust. The precisions start
from their prior at the first step of every episode.
The gains, the threshold and the transformation can be set between episodes (``ros2 param set``).
Inputs are checked against the episodes the arm announces: a begin of another run (``run_id``)
is rejected; an input whose stamp is no step of the current episode (off its grid, or a step
already controlled) and not later than it is foreign and rejected; inputs later than the current
episode wait for the next begin, which rejects those off its grid.
A step whose inputs do not all arrive within ``timeout`` is reported on episode/status, naming
the missing inputs and the nodes that publish them.
With ``forward_model`` = learned, the controller's f is the learned f̂ of ``forward_model_file``
(:mod:`pcaif_model.forward_model`), adapting online from arm/pen at rate ``forward_lr`` (step t + 1
waits for the pen of step t). With ``sensory_source`` = measured, the sensory error uses the pen
reading of arm/pen_measured of step t − 1 − ``sensor_delay`` (optionally ``delay_compensation``
through the forward model, :mod:`pcaif_model.sensing`), and step t waits for it. Both:
:mod:`aif_controller_node.pen_feedback`; the node subscribes to arm/pen and arm/pen_measured only
when it uses them. With ``forward_model`` = dynamics, the controller's forward model predicts the
pen through the body's dynamics learned by ``pcaif babble-body`` (``forward_model_file``) from the
body's state on ros2_control's joint_states (lockstep: the state after step t − 1, or at rest,
and step t waits for it; real time: the latest one): :mod:`aif_controller_node.body_states`.
Which input runs which step: :class:`pcaif_ros.scheduler.JoinedSteps`.
With ``clock`` realtime a step is due by its deadline (the next step's stamp on the wall clock): a
step whose inputs have not all come by then runs on the latest inputs of the episode (zeros for
one with none yet), counted as missed; its command comes after the body's window and is not used
there. The summary and a status on ``/diagnostics`` at the end of each episode carry the misses. Real time takes the
analytic forward model and its sensory error (a learned f̂ waiting for arm/pen, or the measured
error waiting for arm/pen_measured, is refused at start), or the dynamics from the latest joint_states.
"""

from __future__ import annotations

from dataclasses import replace
from functools import partial
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PointStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from aif_controller_node.arm_inputs import ArmInputs
from aif_controller_node.body_states import declare_dynamics
from aif_controller_node.controller_params import (
    CONTROLLER_PARAMS,
    controller_config,
    declare_controller,
)
from aif_controller_node.outputs import ControllerOutputs
from aif_controller_node.parameters import AIFControllerParameters
from aif_controller_node.pen_feedback import (
    PenFeedback,
    declare_forward_model,
    declare_sensing,
)
from pcaif_model.controller import ActiveInferenceController
from pcaif_ros import topics
from pcaif_ros.boundary_timer import BoundaryTimer
from pcaif_ros.convert import (
    Rejected,
    joint_names,
    stamp_ns,
    to_time,
    values_in,
)
from pcaif_ros.diagnostics import DiagnosticsOut
from pcaif_ros.episodes import EpisodeInfo
from pcaif_ros.node_base import GraphNode, declare_arm, run_node
from pcaif_ros.scheduler import JoinedSteps, Policy, Verdict
from pcaif_ros.status import StatusEvent
from pcaif_ros.tally import EpisodeTally

INPUTS = ("o_v", "m", "p")  # the inputs of a step, joined by stamp: oᵛₜ, mₜ, pₜ


class AIFControllerNode(GraphNode):
    node_name = "aif_controller"

    def __init__(self) -> None:
        super().__init__(self.node_name)

        P = self.params
        v = P.read(AIFControllerParameters)
        cfg = declare_controller(P, v)
        self.timeout = v.timeout
        arm = declare_arm(P, v)
        forward, learning = declare_forward_model(P, v, arm)
        sensing = declare_sensing(P, v, forward)
        self.policy = Policy.parse(v.clock)
        body = declare_dynamics(P, v, arm, lockstep=self.policy is Policy.LOCKSTEP,
                                wall=self.wall_ns)
        forward = body.model if body is not None else forward
        if self.policy is Policy.REALTIME and (sensing is not None or learning is not None):
            P.fail("clock", "clock realtime steps on the analytic forward model's sensory error; sensory_source "
                   "measured and forward_model learned wait for the arm's pen every step (use clock lockstep)")
        P.check()
        assert arm is not None and cfg is not None and forward is not None  # P.check() refused the start otherwise
        self.feedback = PenFeedback(learning, sensing, body)  # what a step waits for from the arm
        self.controller = ActiveInferenceController(
            arm=sensing.error.sensed if sensing is not None else forward, config=cfg)
        self.n_joints = arm.n_joints
        self.names = joint_names(arm.n_joints)
        self.schedule = JoinedSteps(INPUTS, self.timeout, self.policy,
                                    wall=self.wall_ns)
        self.sizes = {"o_v": 2, "m": arm.n_joints, "p": arm.n_joints}
        self.diagnostics = DiagnosticsOut(self.publisher("diagnostics"), self.node_name,
                                          ("episode", "steps", "misses"))  # clock realtime only
        self.realtime = self.policy is Policy.REALTIME
        self.deadlines = BoundaryTimer(self, self._check_deadlines)  # clock realtime
        self.steps = 0

        self.outputs = ControllerOutputs(self, self.names, arm.joint_map)
        # arm/pen, arm/pen_measured, joint_states where they are used; created first, so that the
        # executor (pcaif_ros.executor) takes a joint state ready with a step's inputs before them
        self.arm_inputs = ArmInputs(self, self.feedback, self.schedule, self.release_held)
        for key in INPUTS:
            self.subscribe(key, partial(self._on_input, key))
        self.subscribe("begin", self._on_begin)
        self.create_timer(min(0.1, self.timeout / 4.0), self._check_timeout)
        self.get_logger().info(f"controller ready: α_m={cfg.alpha_m}, threshold={cfg.threshold}, iterations={cfg.iterations}, "
                               f"scale={cfg.scale}, rotation={cfg.rotation}, weighting={cfg.weighting.value}, {arm.n_joints} joints, "
                               "forward model "
                               + ("learned (online from arm/pen)" if learning else
                                  f"through the body's dynamics ({v.forward_model_file}, from joint_states)" if body
                                  else "analytic")
                               + (f", sensory error from arm/pen_measured ({sensing.error.config})" if sensing else ""))
        self.allow_dynamic()

    # -- run-time parameters (between episodes) ----------------------------------------------------
    def busy(self) -> str | None:
        """An episode is running when an input came within ``timeout`` and its steps are not all
        done, or when steps wait for inputs or for their episode's begin. Inputs silent for longer
        than ``timeout`` (an aborted episode's leftovers) do not hold a change back."""
        return self.schedule.busy(self.feedback.busy())

    def reconfigure(self, values: dict[str, Any]) -> None:
        v = self.current((*CONTROLLER_PARAMS, "forward_lr"), values)
        self.controller = ActiveInferenceController(arm=self.controller.arm, config=controller_config(v))
        if self.feedback.learning is not None:
            model = self.feedback.learning.model
            model.config = replace(model.config, lr=float(v["forward_lr"]))

    # -- inputs -------------------------------------------------------------------------------
    def _on_begin(self, msg: String) -> None:
        try:
            info = EpisodeInfo.from_json(msg.data)
        except ValueError as exc:
            self.get_logger().error(str(exc))
            return
        if not self.owns("begin", info.run_id):
            return
        self.refresh_writers()
        dropped, done = self.schedule.begin(info)
        if self.realtime:
            self.deadlines.start(info)
        for adm in dropped:  # held before this begin, but not a step of it
            self.not_used(adm)
        self._summarise(done)  # with its steps controlled before this begin
        self.release_held()  # a step waiting for its episode's begin (the measured error needs its step index)

    def _on_input(self, key: str, msg: PointStamped | JointState) -> None:
        """One of a step's inputs (oᵛₜ, mₜ, pₜ): validated, joined by stamp, the step run when complete."""
        try:
            value = values_in(msg, topics.topic(key).name, self.names)
        except Rejected as exc:
            self.rejected(key, exc)
            return
        adm = self.schedule.offer(key, stamp_ns(msg.header.stamp), value)
        if adm.verdict is Verdict.READY:
            self._check_deadlines(before=adm.stamp)  # real time: the earlier steps not run yet are missed
            self._step(msg.header.stamp, adm.inputs)
        elif adm.verdict is Verdict.MISSED:
            self.stale(key, adm.stamp)  # after its step's deadline: the step runs without it
        elif adm.verdict is not Verdict.WAITING:
            self.not_used(adm)

    def _check_deadlines(self, before: int | None = None) -> None:
        """clock realtime: each step past its deadline (or before ``before``) runs on the latest
        inputs (a miss)."""
        for adm in self.schedule.due(before):
            inputs = {k: adm.inputs.get(k, np.zeros(n)) for k, n in self.sizes.items()}
            self._control(to_time(adm.stamp), inputs)

    def release_held(self) -> None:
        """Run the held step if what it waited for has come."""
        if self.feedback.held is not None:
            held = self.feedback.release(self.schedule.info, stamp_ns(self.feedback.held.stamp))
            if held is not None:
                self._control(held.stamp, held.inputs)

    # -- one control step ---------------------------------------------------------------------
    def _step(self, stamp: Time, x: dict[str, np.ndarray]) -> None:
        if self.feedback.admit(self.schedule.info, stamp, stamp_ns(stamp), x):
            self._control(stamp, x)

    def _control(self, stamp: Time, x: dict[str, np.ndarray], fall_back: bool = False) -> None:
        ns = stamp_ns(stamp)
        if self.schedule.starts_episode(ns):
            self.controller.begin(1)  # the precisions start again each episode
        m, p = x["m"][None, :], x["p"][None, :]
        self.feedback.before_control(self.schedule.info, ns, m + p, fall_back)
        ctrl = self.controller.step(m, x["o_v"][None, :], p)
        self.feedback.after_control(ns, ctrl.m_star)
        self.outputs.publish(stamp, ctrl)
        self.steps += 1
        self._summarise(self.schedule.ran(ns, float(ctrl.error_sq[0]), bool(ctrl.active[0])))

    def _summarise(self, done: EpisodeTally | None) -> None:
        """The summary report of the episode whose last step was just counted."""
        info = self.schedule.info
        if done is not None and info is not None:
            timing = {"clock": self.policy.value, "missed": self.schedule.misses} if self.realtime else {}
            if self.realtime:
                self.deadlines.stop()
                self.diagnostics.publish(self.schedule.wall(), f"episode {info.episode}: {self.schedule.misses} of "
                                         f"{info.steps} steps missed", {"episode": info.episode, "steps": info.steps,
                                                                        "misses": self.schedule.misses},
                                         warn=self.schedule.misses > 0)
            self.status(StatusEvent.SUMMARY, episode=info.episode, letter=info.letter, steps=done.steps,
                        **done.summary(), **timing, **self.counts.as_dict())

    def _check_timeout(self) -> None:
        info = self.schedule.info
        held = self.feedback.held
        late = self.feedback.expired(info, stamp_ns(held.stamp), self.timeout) if held is not None else None
        if late is not None:
            waited, what = late
            reason = (f"step at stamp {stamp_ns(waited.stamp)}: no {topics.topic(what).name} within {self.timeout} s"
                      + (" (is arm_sim's sensor_delay this controller's?)" if what == "pen_measured" else "")
                      + "; the step runs on the forward model alone")
            self.get_logger().error(reason)
            self.status(StatusEvent.ERROR, episode=info.episode if info else None, reason=reason,
                        missing=[topics.topic(what).name])
            self._control(waited.stamp, waited.inputs, fall_back=True)
        for late_step in self.schedule.overdue():
            ep, step = late_step.episode, late_step.step
            where = f"step {step} of episode {ep.episode}" if step is not None and ep else f"stamp {late_step.stamp}"
            reason = (f"{where}: have {', '.join(topics.topic(k).name for k in late_step.have)} but no "
                      + ", ".join(f"{topics.topic(k).name} (from {topics.topic(k).publisher})" for k in late_step.missing)
                      + f" within {self.timeout} s")
            self.get_logger().error(reason)
            self.status(StatusEvent.ERROR, episode=ep.episode if ep else None, step=step, reason=reason,
                        missing=[topics.topic(k).name for k in late_step.missing])


def main(args: list[str] | None = None) -> int:
    return run_node(AIFControllerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
