"""A body with dynamics: the arm simulated by MuJoCo, driven by position servos.

The model is either generated from the arm (:func:`arm_mjcf`: a planar chain of capsules in the
x–y plane, one hinge joint about z per link, the link lengths in metres at ``unit`` metres per
canvas unit, 30/20/10 cm for the canvas' 6/4/2 at 5 cm a unit, masses 1.5/1.0/0.5 kg, joint
ranges from the joint map, a ``pen`` site at the tip; no gravity, no contacts) or read from a
user's MJCF file with named hinge joints and a site named ``pen``. Each joint gets a position
actuator, torque = kp·(θ_set − θ) − kv·θ̇, kv = 2·√(0.1·kp) by default (critical damping for
0.1 kg·m²). The pen in canvas units is base + (x, y of the ``pen`` site)/unit: the model's origin
is the arm's base. With the generated model, qpos = θ: the kinematic arm's angles.

``advance(dt)`` steps the physics dt/timestep times (1 ms by default, implicitfast) towards the
last set-points. A batch of B arms is B independent ``MjData`` of one model.
"""

from __future__ import annotations

import os
from pathlib import Path

import mujoco
import numpy as np

from pcaif_model.arm import Arm
from pcaif_model.body import ArmBody, BodyState
from pcaif_model.joint_map import default_joint_names
from pcaif_model.mujoco_config import MjcfError, MujocoBodyConfig, default_kv
from pcaif_model.validation import check_positive_int

__all__ = ["MujocoBodyConfig", "MujocoBody", "MjcfError", "arm_mjcf", "default_kv", "mjcf_links"]

PEN_SITE = "pen"


def arm_mjcf(arm: Arm, config: MujocoBodyConfig) -> str:
    """The MJCF of the arm: the links' lengths (×unit), the joint map's ranges, the config's masses."""
    lengths = arm.config.link_lengths
    if len(config.link_masses) != len(lengths):
        raise ValueError(f"{len(config.link_masses)} link masses for an arm of {len(lengths)} links")
    names = config.joint_names or default_joint_names(len(lengths))
    if len(names) != len(lengths):
        raise ValueError(f"{len(names)} joint names for an arm of {len(lengths)} links")
    jm = arm.joint_map
    body, close = "", ""
    for j, (length, mass, name) in enumerate(zip(lengths, config.link_masses, names)):
        pos = 0.0 if j == 0 else lengths[j - 1] * config.unit
        x = length * config.unit
        body += (f'<body name="link{j + 1}" pos="{pos!r} 0 0">'
                 f'<joint name="{name}" type="hinge" axis="0 0 1" range="{float(jm.lower[j])!r} {float(jm.upper[j])!r}"/>'
                 f'<geom type="capsule" fromto="0 0 0 {x!r} 0 0" size="{config.radius!r}" mass="{mass!r}"/>')
        close += "</body>"
    body = body + f'<site name="{PEN_SITE}" pos="{lengths[-1] * config.unit!r} 0 0"/>' + close
    return ('<mujoco model="pcaif_arm"><compiler angle="radian" autolimits="true"/>'
            f'<option timestep="{config.timestep!r}" integrator="{config.integrator}" gravity="0 0 0">'
            '<flag contact="disable"/></option>'
            f"<worldbody>{body}</worldbody></mujoco>")


def _spec(arm: Arm, config: MujocoBodyConfig) -> tuple[mujoco.MjSpec, str]:
    if not config.mjcf:
        return mujoco.MjSpec.from_string(arm_mjcf(arm, config)), "the generated arm model"
    path = Path(config.mjcf)
    if not path.is_file():
        raise MjcfError(f"MJCF file {path}: no such file")
    try:
        spec = mujoco.MjSpec.from_file(os.fspath(path))
        spec.compile()
    except Exception as exc:  # noqa: BLE001 - MuJoCo raises ValueError or its own errors
        raise MjcfError(f"MJCF file {path} does not parse: {exc}") from None
    return spec, f"MJCF file {path}"


def mjcf_links(path: str, unit: float = MujocoBodyConfig().unit,
               joint_names: tuple[str, ...] = ()) -> tuple[tuple[float, ...], tuple[float, float]]:
    """The planar arm a user's MJCF file is: (link lengths, the first joint's place) in canvas
    units (metres / ``unit``), from its hinge joints' anchors (``joint_names``, or every hinge in
    the file's order) and its ``pen`` site at qpos = 0, where the links must lie along +x in the
    plane, as in the generated model (then the file's pen at θ is the arm's forward kinematics).
    MjcfError naming the file and what does not fit."""
    spec, source = _spec(Arm(), MujocoBodyConfig(mjcf=path))
    model = spec.compile()
    hinges = [model.joint(i).name for i in range(model.njnt) if model.jnt_type[i] == mujoco.mjtJoint.mjJNT_HINGE]
    names = joint_names or tuple(hinges)
    missing = [n for n in names if n not in hinges]
    if missing or not names:
        raise MjcfError(f"{source} has no hinge joint named {', '.join(missing) or '(none)'}")
    if PEN_SITE not in [model.site(i).name for i in range(model.nsite)]:
        raise MjcfError(f"{source} has no site named {PEN_SITE!r} (the pen)")
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    points = np.array([*(data.xanchor[model.joint(n).id] for n in names), data.site_xpos[model.site(PEN_SITE).id]])
    step = np.diff(points, axis=0)
    if np.any(step[:, 0] <= 0) or np.abs(step[:, 1:]).max() > 1e-9 * np.abs(step[:, 0]).max():
        raise MjcfError(f"{source}: at qpos = 0 its joints and pen are not a chain along +x in the plane "
                        f"(joints and pen at {points.round(6).tolist()} m), so it cannot be drawn as the planar arm")
    lengths = tuple(float(v) for v in step[:, 0] / unit)
    return lengths, (float(points[0, 0] / unit), float(points[0, 1] / unit))


class MujocoBody(ArmBody):
    """The arm in MuJoCo as a :class:`~pcaif_model.body.Body` (see the module's docstring)."""

    def __init__(self, arm: Arm | None = None, config: MujocoBodyConfig | None = None) -> None:
        super().__init__(arm)
        self.config = MujocoBodyConfig() if config is None else config
        spec, source = _spec(self.arm, self.config)
        spec.option.timestep = self.config.timestep
        hinges = [j.name for j in spec.joints if j.type == mujoco.mjtJoint.mjJNT_HINGE]
        names = self.config.joint_names or (default_joint_names(self.arm.n_joints) if not self.config.mjcf
                                            else tuple(hinges))
        missing = [n for n in names if n not in hinges]
        if missing:
            raise MjcfError(f"{source} has no hinge joint named {', '.join(missing)} (its hinge joints: "
                            f"{', '.join(hinges) or 'none'})")
        if len(names) != self.arm.n_joints or len(hinges) != self.arm.n_joints:
            raise MjcfError(f"{source} has {len(hinges)} hinge joints, the motor model {self.arm.n_joints}")
        if PEN_SITE not in [s.name for s in spec.sites]:
            raise MjcfError(f"{source} has no site named {PEN_SITE!r} (the pen)")
        for act in list(spec.actuators):
            spec.delete(act)
        for name in names:
            act = spec.add_actuator(name=f"{name}_servo", target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
            act.set_to_position(kp=self.config.kp, kv=self.config.damping)
        try:
            self.model = spec.compile()
        except Exception as exc:  # MuJoCo's compiler errors, each named with the file  # noqa: BLE001
            raise MjcfError(f"{source} does not compile with its servos: {exc}") from None
        self._names = tuple(names)
        joints = [self.model.joint(n) for n in names]
        self._qpos = np.array([int(j.qposadr[0]) for j in joints])
        self._dof = np.array([int(j.dofadr[0]) for j in joints])
        self._pen = self.model.site(PEN_SITE).id
        self._base = np.asarray(self.arm.config.base)
        self._data: list[mujoco.MjData] = []
        self._steps = 0  # physics steps since reset: the body's clock

    def reset(self, batch: int = 1) -> BodyState:
        """B arms at rest at θ = the joint offsets (m = 0), the servos holding them there."""
        batch = check_positive_int("batch", batch)
        rest = np.asarray(self.joint_map.offsets)
        self._data = []
        for _ in range(batch):
            d = mujoco.MjData(self.model)
            d.qpos[self._qpos] = rest
            d.ctrl[:] = rest
            mujoco.mj_forward(self.model, d)
            self._data.append(d)
        self._steps = 0
        return self._state()

    def command(self, theta: np.ndarray) -> None:
        if not self._data:
            raise RuntimeError("reset() the MuJoCo body before commanding it")
        theta = self._checked(theta, len(self._data))
        for d, row in zip(self._data, theta):
            d.ctrl[:] = row

    def advance(self, dt: float) -> BodyState:
        """Step the physics for dt seconds (a whole number of physics steps)."""
        steps = self.config.steps_per(dt)
        if not self._data:
            raise RuntimeError("reset() the MuJoCo body before advancing it")
        for d in self._data:
            mujoco.mj_step(self.model, d, nstep=steps)
            mujoco.mj_kinematics(self.model, d)
        self._steps += steps
        return self._state()

    def _state(self) -> BodyState:
        ds = self._data
        pen = np.stack([d.site_xpos[self._pen, :2] for d in ds]) / self.config.unit + self._base
        return BodyState(self._steps * self.config.timestep, np.stack([d.qpos[self._qpos] for d in ds]),
                         np.stack([d.qvel[self._dof] for d in ds]),
                         np.stack([d.qfrc_actuator[self._dof] for d in ds]), pen)
