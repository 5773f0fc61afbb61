"""Active-inference controller: the coupling of the two PC-RNNs through the forward model f.

Per step and per trajectory (paper, eq. "active inference")::

    oᵐₜ  = f(mₜ)                                  motor prediction seen in the visual plane
    eₜ   = oᵐₜ − T(oᵛₜ)                            sensory prediction error (T: scaling s, rotation θ)
    m*ₜ  = mₜ − α_m·∇ₘ‖f(mₜ) − T(oᵛₜ)‖² = mₜ − 2·α_m·Jₜᵀ eₜ      corrected motor command

α_m is a per-trajectory gain. (The notebook takes the step on the mean over the batch and the two
coordinates with α_m = 5, i.e. 5/(2·B) per trajectory: 1/24 for its batch of 60; our default,
1/24, reproduces its training.) Intermittent control: the correction is applied only where the
mean squared error ‖eₜ‖²/2 exceeds ``threshold`` (the notebook's criterion for one trajectory).

The same eₜ read the other way is the motor→visual pathway: the visual PC-RNN takes oᵐₜ as its
target (its own α_h, α_c set the gain), see :mod:`pcaif_model.episode`.

At every step the controller also estimates the precisions of its errors and the trust they give
the two pathways (:mod:`pcaif_model.precision`; reset by ``begin`` at each batch of episodes).
With ``weighting="precision"`` the correction m*ₜ − m̃ₜ is scaled by w_v and the visual target's
pull by w_m; with ``"fixed"`` they are only reported.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import cast

import numpy as np

from pcaif_model.arm import Arm
from pcaif_model.forward_model import ForwardModel
from pcaif_model.parameters import parameter
from pcaif_model.pcrnn import check_rate
from pcaif_model.precision import PathwayPrecision, PrecisionConfig, Weighting
from pcaif_model.validation import check_array, check_finite_scalar, check_positive_int

__all__ = [
    "ControllerConfig",
    "ControlOutput",
    "ActiveInferenceController",
    "visual_transform",
    "inverse_visual_transform",
]

NOTEBOOK_ALPHA_M = 1.0 / 24.0  # 5 / (2·60): the notebook's gain per trajectory


@dataclass(frozen=True)
class ControllerConfig:
    """alpha_m: α_m, gradient step on ‖f(m) − oᵛ‖² per trajectory (0: no visual→motor control).
    threshold: intermittent control, correct only where ‖e‖²/2 > threshold (0: always).
    iterations: gradient steps per time step (the paper: 1).
    scale, rotation: s and θ applied to the visual prediction about the letters' start (0, 0),
    the paper's scaling and rotation experiments.
    weighting: ``fixed`` (the gains as given) or ``precision`` (both corrections scaled by the
    trust the learned precisions give them, :mod:`pcaif_model.precision`); precision: its estimator."""

    alpha_m: float = parameter(NOTEBOOK_ALPHA_M, "α_m: gain of the visual→motor pathway, gradient step on "
                               "‖f(m) − T(oᵛ)‖² per trajectory (0: no control)", lo=0.0, hi=100.0)
    threshold: float = parameter(0.0, "intermittent control: correct only where ‖e‖²/2 > threshold", lo=0.0, hi=1e6)
    iterations: int = parameter(1, "gradient steps per time step", lo=1, hi=1000)
    scale: float = parameter(1.0, "s: scaling of the visual prediction about (0, 0)", lo=0.0, hi=100.0, open_low=True)
    rotation: float = parameter(0.0, "θ: rotation of the visual prediction about (0, 0) (rad)", lo=-math.pi,
                                hi=math.pi)
    weighting: Weighting = parameter(Weighting.FIXED, "how the two pathways are weighted: 'fixed' (the gains as "
                                     "given) or 'precision' (both on, each correction scaled by the trust its "
                                     "learned precisions give it)")
    precision: PrecisionConfig = field(default_factory=PrecisionConfig)

    def __post_init__(self) -> None:
        check_rate("alpha_m", self.alpha_m)
        check_rate("threshold", self.threshold)
        check_positive_int("iterations", self.iterations)
        scale = check_finite_scalar("scale", self.scale)
        if scale <= 0:
            raise ValueError(f"scale must be > 0, got {scale}")
        check_finite_scalar("rotation", self.rotation)
        object.__setattr__(self, "weighting", Weighting.parse(self.weighting))
        if not isinstance(self.precision, PrecisionConfig):
            raise ValueError(f"precision must be a PrecisionConfig, got {self.precision!r}")


@dataclass
class ControlOutput:
    """Everything the controller computes in one step (B rows)."""

    goal: np.ndarray  # T(oᵛₜ), the (transformed) visual prediction: the goal (B, 2)
    o_m: np.ndarray  # oᵐₜ = f(mₜ) (B, 2)
    error: np.ndarray  # eₜ = oᵐₜ − T(oᵛₜ) (B, 2)
    error_sq: np.ndarray  # ‖eₜ‖² (B,)
    active: np.ndarray  # bool (B,): control fired
    m_star: np.ndarray  # m*ₜ (B, J); equals mₜ where control did not fire
    visual_target: np.ndarray  # T⁻¹(oᵐₜ): oᵐₜ in the visual model's frame, its motor→visual target
    precision: np.ndarray  # (B, 6) Π of the sensory, visual, motor errors before this step (precision.PRECISION_NAMES)
    trust: np.ndarray  # (B, 2) [w_v, w_m] from those precisions (applied when the weighting is "precision")


def visual_transform(o_v: np.ndarray, scale: float = 1.0, rotation: float = 0.0) -> np.ndarray:
    """T(oᵛ) = s·R(θ)·oᵛ, about the origin where every letter starts."""
    if scale == 1.0 and rotation == 0.0:
        return o_v
    c, s = np.cos(rotation), np.sin(rotation)
    rot = np.array([[c, -s], [s, c]])
    return cast(np.ndarray, scale * (o_v @ rot.T))


def inverse_visual_transform(o: np.ndarray, scale: float = 1.0, rotation: float = 0.0) -> np.ndarray:
    """T⁻¹: from the (scaled, rotated) goal frame back to the visual model's frame."""
    return visual_transform(o, 1.0 / scale, -rotation)  # uniform scaling commutes with rotation


@dataclass
class ActiveInferenceController:
    arm: ForwardModel = field(default_factory=Arm)  # f: the arm's kinematics, or a learned f̂
    config: ControllerConfig = field(default_factory=ControllerConfig)
    precision: PathwayPrecision = field(init=False)

    def __post_init__(self) -> None:
        self.precision = PathwayPrecision(self.config.precision)

    def begin(self, batch: int) -> None:
        """A new batch of episodes: the precisions start again from their prior."""
        self.precision.begin(batch)

    def step(self, m: np.ndarray, o_v: np.ndarray, p: np.ndarray | None = None) -> ControlOutput:
        """One control step for motor commands m (B, J), visual predictions oᵛ (B, 2) and the
        disturbance p (B, J) added to m (None: m is already disturbed, the motor error is 0)."""
        m = check_array("motor prediction m", m, (None, self.arm.n_joints))
        o_v = check_array("visual prediction o_v", o_v, (m.shape[0], 2))
        undisturbed = m
        if p is not None:
            m = m + check_array("disturbance p", p, m.shape)
        cfg = self.config
        goal = visual_transform(o_v, cfg.scale, cfg.rotation)
        o_m, jac = self.arm.forward_and_jacobian(m)
        error = o_m - goal
        error_sq = np.einsum("bi,bi->b", error, error)
        active = error_sq / 2.0 > cfg.threshold
        m_star = m
        if cfg.alpha_m > 0 and active.any():
            m_star = m.copy()
            e, j = error, jac
            for it in range(cfg.iterations):
                grad = 2.0 * np.einsum("bij,bi->bj", j, e)
                m_star = np.where(active[:, None], m_star - cfg.alpha_m * grad, m_star)
                if it + 1 < cfg.iterations:
                    pos, j = self.arm.forward_and_jacobian(m_star)
                    e = pos - goal
        precision, trust = self.precision.current(m.shape[0])
        target = o_m
        if cfg.weighting is Weighting.PRECISION:
            m_star = m + trust[:, :1] * (m_star - m)
            target = goal + trust[:, 1:] * error
        o_m_undisturbed = o_m if p is None or not p.any() else self.arm.forward_and_jacobian(undisturbed)[0]
        self.precision.observe(np.concatenate([error, goal - o_m_undisturbed, o_m - o_m_undisturbed], axis=1))
        return ControlOutput(
            goal=goal,
            o_m=o_m,
            error=error,
            error_sq=error_sq,
            active=active,
            m_star=m_star,
            visual_target=inverse_visual_transform(target, cfg.scale, cfg.rotation),
            precision=precision,
            trust=trust,
        )
