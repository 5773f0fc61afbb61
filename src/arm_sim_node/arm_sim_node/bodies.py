"""The arm node's body, chosen by its parameters: ``body`` = kinematic (the arm's kinematics, θ
and the pen at once) or mujoco (:class:`~pcaif_model.mujoco_body.MujocoBody` of ``mjcf``, ``kp``,
``kv`` and ``physics_step``). In lockstep the MuJoCo body runs ``step_period`` seconds of physics
per step, so the step period must be a whole number of physics steps: 0.01 s at the default
physics step of 1 ms, not the node's default 1/60 s, which is refused at start naming both."""

from __future__ import annotations

from dataclasses import fields, replace
from typing import Any

from arm_sim_node.parameters import ArmSimParameters
from pcaif_model.arm import Arm
from pcaif_model.body import Body
from pcaif_model.mujoco_config import MjcfError, MujocoBodyConfig

__all__ = ["BodyRefused", "MUJOCO_PARAMETERS", "mujoco_config", "make_body", "mujoco_body", "describe", "relinked"]

MUJOCO_PARAMETERS = ("mjcf", "kp", "kv", "physics_step")  # used by body 'mujoco' only
_DEFAULTS = {f.name: f.default for f in fields(ArmSimParameters)}


class BodyRefused(ValueError):
    """A body the parameters cannot make: ``parameter`` names the parameter(s) at fault."""

    def __init__(self, parameter: str, reason: str) -> None:
        super().__init__(reason)
        self.parameter = parameter


def mujoco_config(v: ArmSimParameters) -> MujocoBodyConfig:
    return MujocoBodyConfig(kp=v.kp, kv=v.kv, timestep=v.physics_step, mjcf=v.mjcf)


def ignored(v: ArmSimParameters) -> list[str]:
    """The MuJoCo parameters set away from their defaults while the body is kinematic."""
    return [n for n in MUJOCO_PARAMETERS if v.body == "kinematic" and getattr(v, n) != _DEFAULTS[n]]


def make_body(arm: Arm, v: ArmSimParameters) -> Body | None:
    """None for the kinematic body (the plant builds it from the arm, and rebuilds it when the arm
    changes), else the MuJoCo body; :class:`BodyRefused` when the parameters cannot make it."""
    if v.body == "kinematic":
        return None
    config = mujoco_config(v)
    try:
        config.steps_per(v.step_period)
    except ValueError as exc:
        raise BodyRefused("step_period/physics_step", f"{exc}: body 'mujoco' runs step_period = {v.step_period} s of "
                          f"physics per step, which must be a whole multiple of physics_step = {v.physics_step} s "
                          "(e.g. step_period:=0.01)") from None
    try:
        return mujoco_body(arm, config)
    except MjcfError as exc:  # names the file and what is missing
        raise BodyRefused("mjcf", str(exc)) from None
    except ValueError as exc:
        raise BodyRefused("body", str(exc)) from None


def mujoco_body(arm: Arm, config: MujocoBodyConfig) -> Body:
    """The MuJoCo body of ``arm`` (MuJoCo is loaded here, at the first one: a kinematic arm node
    never loads it, 0.4 s of CPU at every start)."""
    from pcaif_model.mujoco_body import MujocoBody

    return MujocoBody(arm, config)


def relinked(arm: Arm, lengths: Any) -> Arm:
    """``arm`` with other link lengths (as many as it has joints, finite, > 0: a change of body
    between episodes), or ValueError naming the parameter and the problem."""
    try:
        values = tuple(float(x) for x in lengths)
    except (TypeError, ValueError):
        raise ValueError(f"link_lengths: expected numbers, got {lengths!r}") from None
    if len(values) != arm.n_joints:
        raise ValueError(f"link_lengths: {len(values)} values for an arm of {arm.n_joints} joints "
                         "(the body may change its links, not their number)")
    try:
        return Arm(replace(arm.config, link_lengths=values))
    except ValueError as exc:
        raise ValueError(f"link_lengths: {exc}") from None


def describe(config: MujocoBodyConfig | None) -> str:
    if config is None:
        return "kinematic"
    return (f"mujoco ({config.mjcf or 'generated from the links'}, kp={config.kp}, kv={config.damping:.4g}, "
            f"physics step {config.timestep} s)")
