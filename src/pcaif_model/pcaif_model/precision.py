"""Precision weighting of the two pathways: precisions Π (inverse variances) of the prediction
errors, estimated online, and the trust they give each pathway.

Estimator (per row of the batch and per output dimension, :class:`PrecisionEstimator`): the
exponentially weighted mean square of the error with a prior of ν₀ pseudo-observations at Σ₀::

    Nₜ = γ·Nₜ₋₁ + 1,   Sₜ = γ·Sₜ₋₁ + εₜ²,   Σₜ = (ν₀·Σ₀ + Sₜ) / (ν₀ + Nₜ),   Πₜ = 1 / Σₜ,   γ = 1 − 1/τ

It starts at the prior (Σ = Σ₀) and, once Nₜ has reached τ, moves as Bogacz's (2017) rule
ΔΣ ∝ εεᵀ − Σ (diagonal, rate 1/(ν₀ + τ)), pulled towards Σ₀ by the prior's weight. A mean that the
error carries counts as imprecision (no mean is subtracted: a biased prediction is a bad one).

The errors (:class:`PathwayPrecision`, all in the controller's goal frame, 2-D), from what the
controller receives at step t (mₜ, oᵛₜ, pₜ):

- sensory  eₜ = f(mₜ + pₜ) − T(oᵛₜ), the controller's sensory error (reported; Σₑ ≈ Σᵥ + Σₘ);
- visual   T(oᵛₜ) − f(mₜ): the visual prediction against the motor network's undisturbed one;
- motor    f(mₜ + pₜ) − f(mₜ): the disturbance of the motor output, seen at the pen.

The nodes' own errors cannot tell the two pathways apart: εᵛ = oᵛ − T⁻¹f(m̃) is eₜ in another
frame, and εᵐ = m − m* is −pₜ plus the correction 2α_m·Jᵀeₜ, which grows with eₜ whichever model
is wrong. Splitting eₜ at f(mₜ) separates what the arm's disturbance causes (motor) from what the
two networks disagree on (charged to the visual prediction, the goal the motor network was trained
to follow; an impaired *motor network* would be charged to the visual one too).

Trust (per row, from the pooled precisions Π̄ = 1 / mean_d Σ_d)::

    w_v = Π̄ᵥ / (Π̄ᵥ + Π̄ₘ)   scales the visual→motor correction  m*ₜ − m̃ₜ
    w_m = Π̄ₘ / (Π̄ᵥ + Π̄ₘ)   scales the motor→visual correction  (the visual target's pull, f(m̃) − T(oᵛ))

The trust of step t comes from the errors of steps < t (the estimate before step t is observed).
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pcaif_model.parameters import parameter
from pcaif_model.validation import all_finite, check_array, check_finite_scalar

__all__ = ["Weighting", "PrecisionConfig", "PrecisionEstimator", "PathwayPrecision", "PRECISION_NAMES",
           "TRUST_NAMES"]

ERRORS = ("sensory", "visual", "motor")
PRECISION_NAMES = tuple(f"{e}_{axis}" for e in ERRORS for axis in ("x", "y"))  # the 6 components, in order
TRUST_NAMES = ("visual_to_motor", "motor_to_visual")  # (w_v, w_m)


class Weighting(str, enum.Enum):
    """How the two pathways' gains are set: ``fixed`` (the gains as given, as in the paper) or
    ``precision`` (the gains as given, each pathway's correction scaled by its trust)."""

    FIXED = "fixed"
    PRECISION = "precision"

    @classmethod
    def parse(cls, value: object) -> Weighting:
        if isinstance(value, cls):
            return value
        try:
            return cls(str(value))
        except ValueError:
            raise ValueError(f"weighting must be one of {', '.join(w.value for w in cls)}, got {value!r}") from None


@dataclass(frozen=True)
class PrecisionConfig:
    """tau: τ, the estimator's memory in steps (γ = 1 − 1/τ; ≥ 1). prior_variance: Σ₀, the prior
    variance of every error component (pen units²; > 0). prior_weight: ν₀, the prior's weight in
    pseudo-observations (> 0).

    The defaults were chosen on the training letters of the shipped models (a, b, c) by
    ``pcaif experiment precision`` (its JSON, docs/figures/precision/precision.json, records the
    grid): τ = 10 and Σ₀ = 30 × the clean runs' mean square visual error (30 × 0.00654, rounded)."""

    tau: float = parameter(10.0, "τ: memory of the precision estimator in steps (γ = 1 − 1/τ)", lo=1.0, hi=1e6)
    prior_variance: float = parameter(0.196, "Σ₀: prior variance of every error component of the precision "
                                      "estimator (pen units²)", lo=0.0, hi=1e6, open_low=True)
    prior_weight: float = parameter(1.0, "ν₀: weight of the precision prior in pseudo-observations", lo=0.0, hi=1e6,
                                    open_low=True)

    def __post_init__(self) -> None:
        tau = check_finite_scalar("precision tau", self.tau)
        if tau < 1.0:
            raise ValueError(f"precision tau must be ≥ 1 (steps), got {tau}")
        for name in ("prior_variance", "prior_weight"):
            value = check_finite_scalar(f"precision {name}", getattr(self, name))
            if value <= 0:
                raise ValueError(f"precision {name} must be > 0, got {value}")
            object.__setattr__(self, name, value)
        object.__setattr__(self, "tau", tau)

    @property
    def gamma(self) -> float:
        return 1.0 - 1.0 / self.tau


class PrecisionEstimator:
    """Diagonal precisions of one error, per row and component (see the module's equations).
    ``components`` name the error's components in messages (default: their indices)."""

    def __init__(self, config: PrecisionConfig, name: str = "error",
                 components: Sequence[str] | None = None) -> None:
        self.config = config
        self.name = name
        self.components = tuple(components) if components is not None else None
        self._prior_sum = config.prior_weight * config.prior_variance  # ν₀·Σ₀
        self._n: np.ndarray | None = None  # (B, 1) effective count
        self._s: np.ndarray | None = None  # (B, D) weighted sum of squares

    def begin(self, batch: int, dim: int) -> None:
        """Start from the prior for ``batch`` rows of ``dim`` components."""
        if self.components is not None and len(self.components) != dim:
            raise ValueError(f"{self.name} precision: {dim} components but {len(self.components)} names")
        self._n = np.zeros((batch, 1))
        self._s = np.zeros((batch, dim))

    @property
    def batch(self) -> int | None:
        return None if self._n is None else self._n.shape[0]

    def variance(self) -> np.ndarray:
        """Σ (B, D), the current estimate."""
        if self._n is None or self._s is None:
            raise RuntimeError(f"{self.name} precision: begin() before asking for the estimate")
        return (self._prior_sum + self._s) / (self.config.prior_weight + self._n)

    def precision(self) -> np.ndarray:
        """Π = 1/Σ (B, D)."""
        return 1.0 / self.variance()

    def update(self, error: np.ndarray) -> None:
        """Observe one error εₜ (B, D); refused (state unchanged) when not finite or misshapen."""
        if self._n is None or self._s is None:
            raise RuntimeError(f"{self.name} precision: begin() before update()")
        if type(error) is not np.ndarray or error.shape != self._s.shape:
            error = check_array(f"{self.name} error", error, self._s.shape)
        if not all_finite(error):
            finite = np.isfinite(error)
            cols = np.flatnonzero(~finite.all(axis=0))
            names = [self.components[c] if self.components else str(c) for c in cols]
            raise ValueError(f"{self.name} error is not finite (NaN or inf) in {', '.join(names)}")
        g = self.config.gamma
        self._n *= g
        self._n += 1.0
        self._s *= g
        self._s += error * error


class PathwayPrecision:
    """The controller's three errors (sensory, visual, motor; x and y each: one estimator of the 6
    components of :data:`PRECISION_NAMES`) and the trust (w_v, w_m) they give the pathways."""

    def __init__(self, config: PrecisionConfig | None = None) -> None:
        self.config = PrecisionConfig() if config is None else config
        self.estimator = PrecisionEstimator(self.config, "controller", PRECISION_NAMES)

    def begin(self, batch: int) -> None:
        """A new batch of episodes: every estimate back to the prior."""
        self.estimator.begin(batch, len(PRECISION_NAMES))

    def current(self, batch: int) -> tuple[np.ndarray, np.ndarray]:
        """(precisions (B, 6), trust (B, 2) = [w_v, w_m]) from the errors observed so far (the
        prior when none; a batch of another size starts afresh)."""
        if self.estimator.batch != batch:
            self.begin(batch)
        var = self.estimator.variance()
        var_v = var[:, 2] + var[:, 3]  # 2·mean_d Σᵥ
        var_m = var[:, 4] + var[:, 5]
        trust = np.empty((batch, 2))
        np.divide(var_m, var_v + var_m, out=trust[:, 0])  # w_v = Π̄ᵥ / (Π̄ᵥ + Π̄ₘ)
        np.subtract(1.0, trust[:, 0], out=trust[:, 1])
        return 1.0 / var, trust

    def observe(self, errors: np.ndarray) -> None:
        """One step's errors (B, 6): sensory, visual, motor (x, y each); refused as a whole (no
        estimate changes) when misshapen or not finite, naming the components."""
        self.estimator.update(errors)
