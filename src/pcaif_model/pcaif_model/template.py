"""The template recognizer: the strongest simple alternative to the visual network, with no
network at all. Each letter's template is the per-step mean of its training trajectories; its
precisions follow the same recipe as the network's hypotheses (:mod:`pcaif_model.letter_evidence`:
shrinkage 0.5 towards the pooled variance, floor 1e-2); a trajectory is recognised as the letter
of the lowest accumulated free energy, online (the answer at step t has seen steps 0..t).

Whatever the visual network claims for recognition is stated against this row.

With a ``transform`` (:mod:`pcaif_model.letter_transform`), each letter hypothesis also infers a
continuous style cause online, the size (and slant) its letter is written at, and its free energy
is the evidence with that cause integrated out; the variances are then those left after each
training trajectory's own transform. With ``tempi`` (γ of :func:`letter_transform.warp_tempo`)
each hypothesis also averages its evidence over those tempos (a uniform prior on them), and the
variances are those left at each training trajectory's best tempo. :func:`select_transform`
chooses the transform, its prior and the tempos on the training split by cross-fitting.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from pcaif_model.letter_evidence import (
    SHRINKAGE,
    VARIANCE_FLOOR,
    accuracy_at_steps,
    cross_fitted,
    free_energy,
    letter_variance,
)
from pcaif_model.letter_transform import (
    TransformKind,
    fit_transform,
    transformed_free_energy,
    warp_tempo,
)
from pcaif_model.validation import check_array

__all__ = ["Template", "cross_fitted_accuracy", "TRANSFORM_GRID", "select_transform"]


@dataclass(frozen=True)
class Template:
    """Per-letter means (p, T, k) and variances (p, T, k); optionally the transform each
    hypothesis infers (its kind and prior variance)."""

    means: np.ndarray
    variance: np.ndarray
    transform: TransformKind | None = None
    prior_variance: float = 0.0
    tempi: tuple[float, ...] = (1.0,)

    @classmethod
    def fit(cls, trajectories: np.ndarray, labels: np.ndarray, p: int, shrinkage: float = SHRINKAGE,
            floor: float = VARIANCE_FLOOR, transform: TransformKind | None = None,
            prior_variance: float = 0.0, tempi: tuple[float, ...] = (1.0,)) -> Template:
        trajectories = check_array("trajectories", trajectories, (None, None, None))
        labels = np.asarray(labels, dtype=int)
        missing = [c for c in range(p) if not np.any(labels == c)]
        if missing:
            raise ValueError(f"no training trajectory for letter indices {missing}: a template needs at least one")
        means = np.stack([trajectories[labels == c].mean(axis=0) for c in range(p)])
        residuals = []
        for gamma in tempi:
            own = warp_tempo(means, gamma)[labels]
            if transform is not None:
                own = fit_transform(own, trajectories, transform, prior_variance)
            residuals.append(trajectories - own)
        res = np.stack(residuals)  # (G, N, T, k); each trajectory at its best tempo
        best = np.argmin(np.sum(res ** 2, axis=(2, 3)), axis=0)
        return cls(means=means, variance=letter_variance(res[best, np.arange(len(labels))], labels, p, shrinkage, floor),
                   transform=transform, prior_variance=prior_variance, tempi=tuple(float(g) for g in tempi))

    @property
    def n_letters(self) -> int:
        return int(self.means.shape[0])

    def energy(self, trajectories: np.ndarray) -> np.ndarray:
        """Fₖ(t) (B, p, T) of every letter hypothesis."""
        p, steps, k = self.means.shape
        trajectories = check_array("trajectories", trajectories, (None, steps, k))
        energies = []
        for gamma in self.tempi:
            means = self.means if gamma == 1.0 else warp_tempo(self.means, gamma)
            if self.transform is not None:
                predictions = np.broadcast_to(means[None], (len(trajectories), p, steps, k))
                energies.append(transformed_free_energy(predictions, trajectories, self.variance, self.transform,
                                                        self.prior_variance))
            else:
                energies.append(free_energy(means[None] - trajectories[:, None], self.variance))
        if len(energies) == 1:
            return energies[0]
        # the evidence averaged over the tempos: −log mean_γ exp(−F_γ)
        stacked = -np.stack(energies)
        top = stacked.max(axis=0)
        return cast(np.ndarray, -(top + np.log(np.mean(np.exp(stacked - top), axis=0))))

    def accuracy(self, trajectories: np.ndarray, labels: np.ndarray) -> dict[str, float]:
        """Accuracy after each of the early fractions of the trajectory."""
        return accuracy_at_steps(self.energy(trajectories), np.asarray(labels, dtype=int))

    def recognized(self, trajectories: np.ndarray) -> np.ndarray:
        """The recognised letter index after the whole trajectory, (B,)."""
        return cast(np.ndarray, self.energy(trajectories)[:, :, -1].argmin(1))


def cross_fitted_accuracy(trajectories: np.ndarray, labels: np.ndarray, p: int, shrinkage: float = SHRINKAGE,
                          floor: float = VARIANCE_FLOOR, transform: TransformKind | None = None,
                          prior_variance: float = 0.0, tempi: tuple[float, ...] = (1.0,)) -> dict[str, Any]:
    """The template's accuracy on the training split by 2-fold cross-fitting (means and variances
    from one half of each letter's trajectories, scored on the other half)."""
    labels = np.asarray(labels, dtype=int)

    def accuracy_of(fit: np.ndarray, held: np.ndarray) -> dict[str, float]:
        tpl = Template.fit(trajectories[fit], labels[fit], p, shrinkage, floor, transform, prior_variance, tempi)
        return tpl.accuracy(trajectories[held], labels[held])

    return cross_fitted(accuracy_of, labels, p)


# the transforms, prior variances and tempo grids select_transform chooses from (None: no transform)
TEMPO_GRIDS: tuple[tuple[float, ...], ...] = ((1.0,), (0.9, 1.0, 1.1), (0.8, 0.9, 1.0, 1.1, 1.25))
_TRANSFORMS: tuple[tuple[TransformKind | None, float], ...] = ((None, 0.0),) + tuple(
    (kind, v) for kind in TransformKind for v in (0.001, 0.003, 0.01, 0.03))
TRANSFORM_GRID: tuple[tuple[TransformKind | None, float, tuple[float, ...]], ...] = tuple(
    (kind, v, tempi) for tempi in TEMPO_GRIDS for kind, v in _TRANSFORMS)


def select_transform(trajectories: np.ndarray, labels: np.ndarray, p: int,
                     grid: Sequence[tuple[TransformKind | None, float, tuple[float, ...]]] = TRANSFORM_GRID,
                     ) -> tuple[Template, list[dict[str, Any]]]:
    """The template with the transform and tempos of ``grid`` of the best cross-fitted mean
    accuracy over the early fractions (the calibration's score; the first of equals), fitted on
    all ``trajectories``, and every candidate's score."""
    search: list[dict[str, Any]] = []
    for kind, v, tempi in grid:
        acc = cross_fitted_accuracy(trajectories, labels, p, transform=kind, prior_variance=v, tempi=tempi)
        search.append({"transform": None if kind is None else kind.value, "prior_variance": v, "tempi": list(tempi),
                       "accuracy": acc, "mean_accuracy": float(np.mean(list(acc.values())))})
    best = max(range(len(grid)), key=lambda i: search[i]["mean_accuracy"])
    kind, v, tempi = grid[best]
    return Template.fit(trajectories, labels, p, transform=kind, prior_variance=v, tempi=tempi), search
