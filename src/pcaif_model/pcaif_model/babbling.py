"""Motor babbling: the arm executes smooth random motor commands, the pen is observed, and the
learned forward model f̂ takes one online SGD step per step of babbling.

The commands of each of ``batch`` parallel babbling streams follow a second-order random walk
pulled back to 0 (smooth: the velocity is low-pass filtered noise)::

    vₜ₊₁ = ρ·vₜ + σ_v·ξₜ,     mₜ₊₁ = (1 − κ)·mₜ + vₜ₊₁,      ξₜ ~ N(0, I), seeded

with ρ = ``smoothness``, κ = ``pull`` and σ_v set so that every joint's stationary standard
deviation is ``spread`` (the motor network writes the letters with commands of std ≈ 0.5–1).
The error of f̂ is measured on held-out babbling commands (another seed): the mean distance
‖f̂(m) − f(m)‖ in canvas units.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from pcaif_model.arm import Arm
from pcaif_model.forward_model import LearnedForwardModel
from pcaif_model.validation import check_finite_scalar, check_positive_int

__all__ = ["BabblingConfig", "babbling_commands", "forward_error", "babble"]


@dataclass(frozen=True)
class BabblingConfig:
    """steps: babbling steps (one SGD step each); batch: parallel streams (samples per step);
    spread: stationary std of every joint's command; smoothness: ρ ∈ [0, 1); pull: κ ∈ (0, 1];
    seed: of the commands (the held-out set uses seed + 1); eval_every: steps between two points
    of the babbling curve."""

    steps: int = 20000
    batch: int = 32
    spread: float = 1.0
    smoothness: float = 0.9
    pull: float = 0.02
    seed: int = 0
    eval_every: int = 1000

    def __post_init__(self) -> None:
        for name in ("steps", "batch", "eval_every"):
            check_positive_int(name, getattr(self, name))
        if check_finite_scalar("spread", self.spread) <= 0:
            raise ValueError(f"spread must be > 0, got {self.spread}")
        if not 0.0 <= check_finite_scalar("smoothness", self.smoothness) < 1.0:
            raise ValueError(f"smoothness must be in [0, 1), got {self.smoothness}")
        if not 0.0 < check_finite_scalar("pull", self.pull) <= 1.0:
            raise ValueError(f"pull must be in (0, 1], got {self.pull}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise ValueError(f"babbling seed must be an integer ≥ 0, got {self.seed!r}")


def _velocity_sigma(cfg: BabblingConfig) -> float:
    """σ_v giving m the stationary std ``spread`` (the AR(2) process m = (1−κ)m + v, v = ρv + σξ)."""
    a1, a2 = (1.0 - cfg.pull) + cfg.smoothness, -(1.0 - cfg.pull) * cfg.smoothness
    # stationary variance of the AR(2) xₜ = a1 xₜ₋₁ + a2 xₜ₋₂ + σ ξₜ
    var_unit = (1.0 - a2) / ((1.0 + a2) * ((1.0 - a2) ** 2 - a1**2))
    return float(cfg.spread / np.sqrt(var_unit))


def babbling_commands(cfg: BabblingConfig, n_joints: int, steps: int | None = None,
                      seed: int | None = None) -> np.ndarray:
    """(steps, batch, J) smooth random commands (started at their stationary spread, so the
    first steps already explore)."""
    steps = cfg.steps if steps is None else steps
    rng = np.random.default_rng(cfg.seed if seed is None else seed)
    sv = _velocity_sigma(cfg)
    m = rng.standard_normal((cfg.batch, n_joints)) * cfg.spread
    v = np.zeros((cfg.batch, n_joints))
    out = np.empty((steps, cfg.batch, n_joints))
    for t in range(steps):
        v = cfg.smoothness * v + sv * rng.standard_normal(v.shape)
        m = (1.0 - cfg.pull) * m + v
        out[t] = m
    return out


def forward_error(model: LearnedForwardModel, arm: Arm, commands: np.ndarray) -> float:
    """Mean ‖f̂(m) − f(m)‖ over the rows of ``commands`` (N, J)."""
    return float(np.linalg.norm(model.forward(commands) - arm.forward(commands), axis=1).mean())


def babble(model: LearnedForwardModel, arm: Arm, cfg: BabblingConfig,
           progress: Callable[[int, float], None] | None = None) -> dict[str, Any]:
    """Train ``model`` in place by babbling with ``arm``; returns the babbling curve (held-out
    error every ``eval_every`` steps, step 0 included) and the config."""
    if model.n_joints != arm.n_joints:
        raise ValueError(f"a forward model of {model.n_joints} joints for an arm of {arm.n_joints}")
    held_cfg = BabblingConfig(steps=200, batch=cfg.batch, spread=cfg.spread, smoothness=cfg.smoothness,
                              pull=cfg.pull, seed=cfg.seed + 1)
    held = babbling_commands(held_cfg, arm.n_joints)[::10].reshape(-1, arm.n_joints)
    commands = babbling_commands(cfg, arm.n_joints)
    curve: dict[str, list[float]] = {"steps": [0], "error": [forward_error(model, arm, held)]}
    for t in range(cfg.steps):
        u = commands[t]
        model.learn(u, arm.forward(u))
        if (t + 1) % cfg.eval_every == 0 or t + 1 == cfg.steps:
            err = forward_error(model, arm, held)
            curve["steps"].append(t + 1)
            curve["error"].append(err)
            if progress is not None:
                progress(t + 1, err)
    return {"curve": curve, "final_error": curve["error"][-1], "config": asdict(cfg), "held_out": int(held.shape[0])}
