"""The evidence for a letter hypothesis, shared by every recognizer of the project (the visual
network's hypotheses, :mod:`pcaif_model.recognition`, and the template with no network,
:mod:`pcaif_model.template`): the per-step precision recipe and the accumulated free energy.

- Precision: σ² (p, T, k) is each letter's squared error at each step under its own hypothesis,
  shrunk towards the variance pooled over the letters (``shrinkage``), never below
  :data:`VARIANCE_FLOOR`.
- Free energy: Fₖ(t) = Σ_{s ≤ t} ½ Σⱼ [εₖ,ₛ,ⱼ² / σ²ₖ,ₛ,ⱼ + log σ²ₖ,ₛ,ⱼ], the letter with the lowest
  is recognised.
- Cross-fitting: two folds over each letter's trajectories (even and odd rank within the letter),
  what is fitted on one fold is scored on the other.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import cast

import numpy as np

__all__ = ["VARIANCE_FLOOR", "SHRINKAGE", "EARLY_FRACTIONS", "letter_variance", "free_energy", "folds",
           "accuracy_at_steps", "step_of"]

EARLY_FRACTIONS = (0.25, 0.5, 0.75, 1.0)
# σ² never below this: a floor on the pen's sensing noise (σ = 0.1 units; a letter spans about 6).
# Without it the first steps, where every letter of the data set sits at the origin, get a nearly
# infinite precision, and a writer that starts a little off (the arm) is recognised as whichever
# letter has the widest start. Floors 1e-3, 3e-3 and 1e-2 score the same on the training split
# (cross-fitted); 1e-4 loses what the arm writes (docs/recognition.md).
VARIANCE_FLOOR = 1e-2
SHRINKAGE = 0.5  # what the calibration of the shipped models chose from {0, 0.5}; the template uses it too


def step_of(fraction: float, steps: int) -> int:
    """The step at which a fraction of a trajectory of ``steps`` steps has been seen."""
    return max(int(round(fraction * steps)) - 1, 0)


def letter_variance(own_errors: np.ndarray, labels: np.ndarray, p: int, shrinkage: float = SHRINKAGE,
                    floor: float = VARIANCE_FLOOR) -> np.ndarray:
    """σ² (p, T, k) from each trajectory's error under its own letter, ``own_errors`` (B, T, k)."""
    own = own_errors ** 2
    pooled = own.mean(axis=0)
    per = np.stack([own[labels == c].mean(axis=0) if np.any(labels == c) else pooled for c in range(p)])
    return cast(np.ndarray, np.maximum((1.0 - shrinkage) * per + shrinkage * pooled, floor))


def free_energy(errors: np.ndarray, variance: np.ndarray) -> np.ndarray:
    """Cumulative Fₖ(t) (B, p, T) of the errors (B, p, T, k) of every hypothesis."""
    return np.cumsum(0.5 * np.sum(errors ** 2 / variance + np.log(variance), axis=-1), axis=-1)


def folds(labels: np.ndarray, p: int) -> list[np.ndarray]:
    """Two boolean masks: the even- and the odd-ranked trajectories of every letter."""
    rank = np.zeros(len(labels), dtype=int)
    for c in range(p):
        idx = np.flatnonzero(labels == c)
        rank[idx] = np.arange(len(idx))
    return [rank % 2 == 0, rank % 2 == 1]


def cross_fitted(accuracy_of: Callable[[np.ndarray, np.ndarray], dict[str, float]], labels: np.ndarray,
                 p: int) -> dict[str, float]:
    """2-fold cross-fitting on a training split: ``accuracy_of(fit, held)`` (settings fitted on
    one half of each letter's trajectories, :func:`folds`, scored on the other) both ways, weighted
    by the size of the half scored."""
    labels = np.asarray(labels, dtype=int)
    hits: dict[str, float] = {}
    halves = folds(labels, p)
    for fit, held in (halves, halves[::-1]):
        for key, value in accuracy_of(fit, held).items():
            hits[key] = hits.get(key, 0.0) + value * int(held.sum())
    return {key: value / len(labels) for key, value in hits.items()}


def accuracy_at_steps(energy: np.ndarray, labels: np.ndarray, fractions: Sequence[float] = EARLY_FRACTIONS) -> dict[str, float]:
    """Accuracy of argminₖ Fₖ(t) (energy (B, p, T)) after each fraction of the trajectory."""
    steps = energy.shape[2]
    return {f"{f:g}": float(np.mean(energy[:, :, step_of(f, steps)].argmin(1) == labels)) for f in fractions}
