"""The template recognizer: the strongest simple alternative to the visual network, with no
network at all. Each letter's template is the per-step mean of its training trajectories; its
precisions follow the same recipe as the network's hypotheses (:mod:`pcaif_model.letter_evidence`:
shrinkage 0.5 towards the pooled variance, floor 1e-2); a trajectory is recognised as the letter
of the lowest accumulated free energy, online (the answer at step t has seen steps 0..t).

Whatever the visual network claims for recognition is stated against this row.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from pcaif_model.letter_evidence import (
    SHRINKAGE,
    VARIANCE_FLOOR,
    accuracy_at_steps,
    folds,
    free_energy,
    letter_variance,
)
from pcaif_model.validation import check_array

__all__ = ["Template", "cross_fitted_accuracy"]


@dataclass(frozen=True)
class Template:
    """Per-letter means (p, T, k) and variances (p, T, k)."""

    means: np.ndarray
    variance: np.ndarray

    @classmethod
    def fit(cls, trajectories: np.ndarray, labels: np.ndarray, p: int, shrinkage: float = SHRINKAGE,
            floor: float = VARIANCE_FLOOR) -> Template:
        trajectories = check_array("trajectories", trajectories, (None, None, None))
        labels = np.asarray(labels, dtype=int)
        missing = [c for c in range(p) if not np.any(labels == c)]
        if missing:
            raise ValueError(f"no training trajectory for letter indices {missing}: a template needs at least one")
        means = np.stack([trajectories[labels == c].mean(axis=0) for c in range(p)])
        return cls(means=means, variance=letter_variance(trajectories - means[labels], labels, p, shrinkage, floor))

    @property
    def n_letters(self) -> int:
        return int(self.means.shape[0])

    def energy(self, trajectories: np.ndarray) -> np.ndarray:
        """Fₖ(t) (B, p, T) of every letter hypothesis."""
        p, steps, k = self.means.shape
        trajectories = check_array("trajectories", trajectories, (None, steps, k))
        errors = self.means[None] - trajectories[:, None]  # (B, p, T, k)
        return free_energy(errors, self.variance)

    def accuracy(self, trajectories: np.ndarray, labels: np.ndarray) -> dict[str, float]:
        """Accuracy after each of the early fractions of the trajectory."""
        return accuracy_at_steps(self.energy(trajectories), np.asarray(labels, dtype=int))

    def recognized(self, trajectories: np.ndarray) -> np.ndarray:
        """The recognised letter index after the whole trajectory, (B,)."""
        return cast(np.ndarray, self.energy(trajectories)[:, :, -1].argmin(1))


def cross_fitted_accuracy(trajectories: np.ndarray, labels: np.ndarray, p: int, shrinkage: float = SHRINKAGE,
                          floor: float = VARIANCE_FLOOR) -> dict[str, Any]:
    """The template's accuracy on the training split by 2-fold cross-fitting (means and variances
    from one half of each letter's trajectories, scored on the other half)."""
    labels = np.asarray(labels, dtype=int)
    hits: dict[str, float] = {}
    fs = folds(labels, p)
    for fit, held in (fs, fs[::-1]):
        acc = Template.fit(trajectories[fit], labels[fit], p, shrinkage, floor).accuracy(trajectories[held], labels[held])
        for key, value in acc.items():
            hits[key] = hits.get(key, 0.0) + value * int(held.sum())
    return {key: value / len(labels) for key, value in hits.items()}
