"""What a MuJoCo body is made of (servo gains, physics step, masses, an MJCF file), apart from the
body itself (:mod:`pcaif_model.mujoco_body`): a node that only reads such a description (the arm
node's parameters, the controller reading a dynamics file) does not load MuJoCo (0.4 s of CPU at
every start)."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

from pcaif_model.body import check_dt
from pcaif_model.parameters import parameter
from pcaif_model.validation import check_finite_scalar

__all__ = ["MujocoBodyConfig", "MjcfError", "default_kv"]


def default_kv(kp: float) -> float:
    """kv = 2·√(0.1·kp): critical damping of a servo of stiffness kp on 0.1 kg·m²."""
    return 2.0 * math.sqrt(0.1 * kp)


class MjcfError(ValueError):
    """An MJCF model that does not parse or does not fit the arm (names the file and what is missing)."""


@dataclass(frozen=True)
class MujocoBodyConfig:
    """kp (N·m/rad), kv (N·m·s/rad; 0 or None: :func:`default_kv`); timestep: the physics step (s);
    integrator: MuJoCo's (implicitfast, implicit, Euler, RK4); link_masses (kg), one per link of the
    generated model; unit: metres per canvas unit; radius: the capsules' (m); mjcf: a user's MJCF
    file instead of the generated model ('' or None: generated); joint_names: its hinge joints, in
    the arm's order (None: shoulder, elbow, wrist for the generated model, the file's hinge joints in
    order for a file). kp, kv, timestep and mjcf are parameters (the arm node's kp, kv,
    physics_step, mjcf)."""

    kp: float = parameter(100.0, "MuJoCo body: servo stiffness kp (N·m/rad)", lo=0.0, hi=1e6, open_low=True)
    kv: float = parameter(0.0, "MuJoCo body: servo damping kv (N·m·s/rad); 0: the default 2·√(0.1·kp)", lo=0.0,
                          hi=1e6)
    timestep: float = parameter(0.001, "MuJoCo body: the physics step (s); the step period must be a whole number "
                                "of them", lo=0.0, hi=1.0, open_low=True)
    integrator: str = "implicitfast"
    link_masses: tuple[float, ...] = (1.5, 1.0, 0.5)
    unit: float = 0.05
    radius: float = 0.02
    mjcf: str = parameter("", "MuJoCo body: a user's MJCF file (named hinge joints, a 'pen' site); '': generated "
                          "from the arm's links")
    joint_names: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        for name in ("kp", "timestep", "unit", "radius"):
            if check_finite_scalar(name, getattr(self, name)) <= 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if self.kv is None:
            object.__setattr__(self, "kv", 0.0)
        if check_finite_scalar("kv", self.kv) < 0:
            raise ValueError(f"kv must be ≥ 0, got {self.kv}")
        object.__setattr__(self, "mjcf", os.fspath(self.mjcf) if self.mjcf else "")
        if self.integrator not in ("implicitfast", "implicit", "Euler", "RK4"):
            raise ValueError(f"integrator must be implicitfast, implicit, Euler or RK4, got {self.integrator!r}")
        masses = tuple(check_finite_scalar("link mass", v) for v in self.link_masses)
        if not masses or min(masses) <= 0:
            raise ValueError(f"link masses must be > 0, got {self.link_masses}")
        object.__setattr__(self, "link_masses", masses)
        if self.joint_names is not None:
            names = tuple(str(v) for v in self.joint_names)
            if not names or len(set(names)) != len(names) or not all(names):
                raise ValueError(f"joint_names must be distinct non-empty names, got {self.joint_names}")
            object.__setattr__(self, "joint_names", names)

    def steps_per(self, dt: float) -> int:
        """The number of physics steps in dt seconds, or ValueError naming both when dt is no whole
        number of them (the MuJoCo body advances by whole physics steps only)."""
        dt = check_dt(dt)
        steps = round(dt / self.timestep)
        if steps < 1 or abs(steps * self.timestep - dt) > 1e-9 * max(1.0, dt):
            raise ValueError(f"a step of {dt} s is no whole number of physics steps of {self.timestep} s")
        return steps

    @property
    def damping(self) -> float:
        return default_kv(self.kp) if self.kv == 0 else float(self.kv)
