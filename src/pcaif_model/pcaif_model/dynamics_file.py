"""A body's learned dynamics, learned once and kept in a file: the one code path from a MuJoCo
body's description to the controller's dynamics model.

:func:`learn_body_dynamics` babbles on the MuJoCo arm of an :class:`~pcaif_model.arm.Arm` and a
:class:`~pcaif_model.mujoco_config.MujocoBodyConfig` (its MJCF, servo gains, physics step), one step
period per step, each command arriving ``latency`` s into its step (0: lockstep; the graph's
tick-to-command latency in real time: :class:`~pcaif_model.plant.LateBody`), and returns the
linear model of :mod:`pcaif_model.body_dynamics` with what was learned on (``pcaif write-body``,
``pcaif experiment dynamics`` and ``pcaif babble-body`` all call it); with ``latency_aware``, also
the model of :mod:`pcaif_model.latency_dynamics` for commands arriving at any whole number of
physics steps into their step (what the controller's ``latency_compensation`` predicts through in
real time). :func:`save_dynamics` /
:func:`load_dynamics` keep it in a ``.npz`` (``pcaif babble-body --out``; the controller node's
``forward_model`` = dynamics reads it from ``forward_model_file``). The file names the body's
joints, so the controller reads ``joint_states`` by name.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pcaif_model.arm import Arm, ArmConfig
from pcaif_model.body import Body
from pcaif_model.body_dynamics import BodyDynamicsModel, DynamicsConfig, babble_dynamics
from pcaif_model.latency_dynamics import LatencyDynamicsModel, babble_latency_dynamics
from pcaif_model.mujoco_config import MujocoBodyConfig
from pcaif_model.npzfile import FileFormat, read_npz, write_npz
from pcaif_model.plant import LateBody

__all__ = ["DynamicsFile", "DynamicsFileError", "learn_body_dynamics", "save_dynamics", "load_dynamics"]

MAGIC = "pcaif-body-dynamics"
FORMAT_VERSION = 1
FORMAT = FileFormat("body dynamics", MAGIC, FORMAT_VERSION,
                    other_hint="pcaif babble-body writes them; a learned forward model of `pcaif babble` goes with "
                               "forward_model = learned")


class DynamicsFileError(ValueError):
    """A dynamics file is missing, corrupt, of another format version or inconsistent."""


@dataclass
class DynamicsFile:
    """The learned dynamics, the arm and the body's joints they were babbled on, the body's
    description (kp, kv, timestep, mjcf, latency) and the babbling's measures; ``latency``: the
    model for any latency (None unless babbled ``latency_aware``)."""

    dynamics: BodyDynamicsModel
    arm: ArmConfig
    joint_names: tuple[str, ...]
    body: dict[str, Any] = field(default_factory=dict[str, Any])
    info: dict[str, Any] = field(default_factory=dict[str, Any])
    latency: LatencyDynamicsModel | None = None


def learn_body_dynamics(arm: Arm, body: MujocoBodyConfig, step_period: float, latency: float = 0.0,
                        config: DynamicsConfig | None = None, latency_aware: bool = False) -> DynamicsFile:
    """Babble on a fresh MuJoCo body of ``arm`` and ``body`` (commands ``latency`` s late) and
    learn its dynamics over ``step_period``; with ``latency_aware``, babble again on another fresh
    body for the model of every latency (see the module's docstring)."""
    # MuJoCo only where a body is simulated: the controller reading a dynamics file never loads it
    from pcaif_model.mujoco_body import MujocoBody

    mujoco_body = MujocoBody(arm, body)
    babbled: Body = LateBody(mujoco_body, latency) if latency > 0 else mujoco_body
    model, info = babble_dynamics(babbled, arm, step_period, config)
    late: LatencyDynamicsModel | None = None
    if latency_aware:
        late, late_info = babble_latency_dynamics(MujocoBody(arm, body), arm, step_period, body.timestep, config)
        info = {**info, **late_info}
    described = {"kp": body.kp, "kv": body.damping, "timestep": body.timestep, "mjcf": body.mjcf,
                 "integrator": body.integrator, "latency": float(latency)}
    return DynamicsFile(dynamics=model, arm=arm.config, joint_names=tuple(mujoco_body.joint_names), body=described,
                        info=info, latency=late)


def save_dynamics(path: str | os.PathLike[str], df: DynamicsFile) -> Path:
    if df.dynamics.n_joints != df.arm.n_joints or len(df.joint_names) != df.arm.n_joints:
        raise ValueError(f"dynamics of {df.dynamics.n_joints} joints, {len(df.joint_names)} joint names, for an arm "
                         f"of {df.arm.n_joints}")
    meta = {"magic": MAGIC, "format_version": FORMAT_VERSION, "step_period": df.dynamics.step_period,
            "arm": df.arm.to_dict(), "joint_names": list(df.joint_names), "body": df.body, "info": df.info}
    arrays = {"weights": df.dynamics.w}
    if df.latency is not None:  # an optional array: a file without it reads as before
        meta["physics_step"] = df.latency.physics_step
        arrays["latency_weights"] = df.latency.w
    return write_npz(path, meta, arrays)


def load_dynamics(path: str | os.PathLike[str]) -> DynamicsFile:
    """Read and validate a dynamics file (a clear :class:`DynamicsFileError` otherwise)."""
    path = Path(path)
    arrays, meta = read_npz(path, DynamicsFileError, FORMAT)
    try:
        arm_meta: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in meta["arm"].items()}
        arm = ArmConfig(**arm_meta)
        names = tuple(str(n) for n in meta["joint_names"])
        dynamics = BodyDynamicsModel(arm.n_joints, float(meta["step_period"]), arrays["weights"])
        late = (LatencyDynamicsModel(arm.n_joints, dynamics.step_period, float(meta["physics_step"]),
                                     arrays["latency_weights"]) if "latency_weights" in arrays else None)
    except (KeyError, TypeError, ValueError) as exc:
        raise DynamicsFileError(f"{path}: inconsistent body dynamics file: {exc}") from None
    if len(names) != arm.n_joints:
        raise DynamicsFileError(f"{path}: {len(names)} joint names for an arm of {arm.n_joints} joints")
    return DynamicsFile(dynamics=dynamics, arm=arm, joint_names=names, body=dict(meta.get("body") or {}),
                        info=dict(meta.get("info") or {}), latency=late)
