"""The settings of one batch of episodes and the contract of whatever runs such a batch.

:class:`EpisodeSettings` holds every number an experiment varies between batches: the gains of
the two pathways (α_m, α_hᵐ, α_hᵛ), intermittent control, the scaling / rotation of the visual
goal, the perturbation and the episode length. :class:`EpisodeBatchRunner` is what runs a batch
with them: in-process (:class:`pcaif_apps.experiments.runner.InProcessRunner`), through the node
graph (``pcaif_graph.graph_architecture.GraphArchitecture``) or from a recorded bag
(``pcaif_graph.bag_architecture.BagArchitecture``); all three return the same
:class:`~pcaif_model.episode.Trace`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from pcaif_model.arm import Arm
from pcaif_model.controller import ControllerConfig
from pcaif_model.episode import PerturbationConfig, Trace
from pcaif_model.pcrnn import PCRNN, check_rate
from pcaif_model.precision import PrecisionConfig, Weighting
from pcaif_model.validation import check_finite_scalar, check_positive_int

__all__ = ["EpisodeSettings", "EpisodeBatchRunner"]


@dataclass(frozen=True)
class EpisodeSettings:
    """alpha_m: α_m, the visual→motor control gain (0: no control); alpha_h_m, alpha_h_v: α_hᵐ,
    α_hᵛ, the posterior gains of the motor and the visual PC-RNN towards their targets (0: the RNN
    runs free). threshold: intermittent control (0: always). scale, rotation: s and θ applied to
    the visual prediction. perturbation: the disturbance added to the motor output (its ``kind``
    ``"offset"`` holds one draw for t > t₀). steps: T, the length of every episode. weighting:
    ``fixed`` (the gains as given) or ``precision`` (both pathways scaled by their learned
    precisions' trust, :mod:`pcaif_model.precision`); precision: the precisions' estimator.

    Validated when made (finite, gains and threshold ≥ 0, scale > 0, steps > 0); the numbers are
    stored as float / int."""

    alpha_m: float = 0.0
    alpha_h_m: float = 0.0
    alpha_h_v: float = 0.0
    threshold: float = 0.0
    scale: float = 1.0
    rotation: float = 0.0
    perturbation: PerturbationConfig = field(default_factory=PerturbationConfig)
    steps: int = 60
    weighting: Weighting = Weighting.FIXED
    precision: PrecisionConfig = field(default_factory=PrecisionConfig)

    def __post_init__(self) -> None:
        for name in ("alpha_m", "alpha_h_m", "alpha_h_v", "threshold"):
            object.__setattr__(self, name, check_rate(name, getattr(self, name)))
        scale = check_finite_scalar("scale", self.scale)
        if scale <= 0:
            raise ValueError(f"scale must be > 0, got {scale}")
        object.__setattr__(self, "scale", scale)
        object.__setattr__(self, "rotation", check_finite_scalar("rotation", self.rotation))
        if not isinstance(self.perturbation, PerturbationConfig):
            raise ValueError(f"perturbation must be a PerturbationConfig, got {self.perturbation!r}")
        object.__setattr__(self, "steps", check_positive_int("steps", self.steps))
        object.__setattr__(self, "weighting", Weighting.parse(self.weighting))
        if not isinstance(self.precision, PrecisionConfig):
            raise ValueError(f"precision must be a PrecisionConfig, got {self.precision!r}")

    def controller_config(self) -> ControllerConfig:
        """The controller of these settings (one gradient step per time step)."""
        return ControllerConfig(alpha_m=self.alpha_m, threshold=self.threshold, scale=self.scale,
                                rotation=self.rotation, weighting=self.weighting, precision=self.precision)


class EpisodeBatchRunner(Protocol):
    """Something that runs a batch of episodes: one episode per row of ``labels`` (the letter
    indices), with ``visual`` and ``motor`` (the PC-RNNs), ``arm`` and ``settings``. ``episodes``:
    the episode index of each row, which seeds its perturbation (default 0, 1, 2, ...)."""

    def run(self, visual: PCRNN, motor: PCRNN, arm: Arm, labels: np.ndarray, settings: EpisodeSettings,
            episodes: Sequence[int] | None = None) -> Trace:
        ...
