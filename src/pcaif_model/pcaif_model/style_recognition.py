"""Recognition with one hypothesis per style: every training trajectory's fitted causes
(:mod:`pcaif_model.style_fit`, the network's weights fixed) are a hypothesis of their own, its
prediction the network's free run from them, with the size-and-slant cause (a similarity,
:mod:`pcaif_model.letter_transform`) inferred online inside it. A letter's evidence is the soft
minimum over its styles of their free energies,

    F_k(t) = −(1/β)·log mean_{j ∈ k} exp(−β·F_j(t)),

and the letter believed is the one of lowest F_k, as for every recognizer of
:mod:`pcaif_model.letter_evidence`. The variances of a letter are its training trajectories'
errors under their nearest *other* style of the letter (under their own style they would be
fitted too closely), shrunk as the template's.

Beside it, :func:`mixture_mean_template`: one hypothesis per letter, the mean of the letter's
styles' free runs (the mixture's mean prediction), with the same transform: a
:class:`pcaif_model.template.Template` whose means come from the network.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pcaif_model.letter_evidence import (
    VARIANCE_FLOOR,
    accuracy_at_steps,
    letter_variance,
)
from pcaif_model.letter_transform import (
    TransformKind,
    fit_transform,
    transformed_free_energy,
)
from pcaif_model.template import Template

__all__ = ["KIND", "StyleHypotheses", "nearest_other_style", "mixture_mean_template"]

KIND = TransformKind.SIMILARITY  # the style cause inferred inside each hypothesis: size and slant
CHUNK = 20  # observed trajectories scored at once (memory: CHUNK × styles × T × 2)


def _check(runs: np.ndarray, labels: np.ndarray, p: int) -> None:
    if runs.ndim != 3 or labels.ndim != 1 or len(runs) != len(labels):
        raise ValueError(f"styles: runs {runs.shape} and labels {labels.shape} do not pair up")
    if len(labels) and (labels.min() < 0 or labels.max() >= p):
        raise ValueError(f"styles: labels outside [0, {p}): {sorted(set(labels[(labels < 0) | (labels >= p)].tolist()))}")
    missing = sorted(set(range(p)) - set(np.unique(labels).tolist()))
    if missing:
        raise ValueError(f"styles: letters {missing} have no style (each of the {p} letters needs two or more)")
    if np.min(np.bincount(labels, minlength=p)) < 2:
        raise ValueError("styles: a letter with a single style has no nearest other style")


def nearest_other_style(runs: np.ndarray, trajectories: np.ndarray, labels: np.ndarray, prior_variance: float) -> np.ndarray:
    """Each trajectory's prediction (N, T, 2) under its nearest other style of the same letter,
    each style first brought to it by its MAP similarity (prior variance ``prior_variance``)."""
    out = np.empty_like(trajectories, dtype=float)
    everyone = np.arange(len(trajectories))
    for i in everyone:
        idx = np.flatnonzero((labels == labels[i]) & (everyone != i))
        fits = fit_transform(runs[idx], np.repeat(trajectories[i:i + 1], len(idx), axis=0), KIND, prior_variance)
        out[i] = fits[np.argmin(np.sum((fits - trajectories[i]) ** 2, axis=(1, 2)))]
    return out


@dataclass(frozen=True)
class StyleHypotheses:
    """The hypotheses of every style: ``runs`` (N, T, 2) the free runs of the styles, ``labels``
    (N,) their letters, ``variance`` (p, T, 2) each letter's, ``beta`` the soft minimum's
    sharpness, ``prior_variance`` the similarity's prior."""

    runs: np.ndarray
    labels: np.ndarray
    variance: np.ndarray
    beta: float
    prior_variance: float

    def __post_init__(self) -> None:
        if not (self.beta > 0 and np.isfinite(self.beta)):
            raise ValueError(f"styles: beta must be a positive number, got {self.beta}")
        if not (self.prior_variance > 0 and np.isfinite(self.prior_variance)):
            raise ValueError(f"styles: prior_variance must be a positive number, got {self.prior_variance}")
        _check(self.runs, self.labels, len(self.variance))
        if self.variance.shape[1:] != self.runs.shape[1:]:
            raise ValueError(f"styles: variance {self.variance.shape} is not (p, {self.runs.shape[1]}, {self.runs.shape[2]})")

    @classmethod
    def fit(cls, runs: np.ndarray, trajectories: np.ndarray, labels: np.ndarray, p: int, beta: float,
            prior_variance: float, shrinkage: float, nearest: np.ndarray | None = None) -> StyleHypotheses:
        """The hypotheses of the styles ``runs`` of ``trajectories`` (their free runs from each
        one's fitted causes); ``nearest``: :func:`nearest_other_style` when already computed."""
        labels = np.asarray(labels)
        _check(runs, labels, p)
        near = nearest_other_style(runs, trajectories, labels, prior_variance) if nearest is None else nearest
        variance = letter_variance(trajectories - near, labels, p, shrinkage, VARIANCE_FLOOR)
        return cls(runs=runs, labels=labels, variance=variance, beta=beta, prior_variance=prior_variance)

    @property
    def n_letters(self) -> int:
        return len(self.variance)

    def energy(self, observed: np.ndarray) -> np.ndarray:
        """F_k(t) (B, p, T) of each letter for each observed trajectory (B, T, 2)."""
        observed = np.asarray(observed, dtype=float)
        if observed.ndim != 3 or observed.shape[1:] != self.runs.shape[1:]:
            raise ValueError(f"styles: observed trajectories {observed.shape} are not (B, {self.runs.shape[1]}, "
                             f"{self.runs.shape[2]})")
        if not np.all(np.isfinite(observed)):
            raise ValueError("styles: observed trajectories hold NaN or inf")
        p = self.n_letters
        out = np.empty((len(observed), p, observed.shape[1]))
        var = self.variance[self.labels]
        for lo in range(0, len(observed), CHUNK):
            obs = observed[lo:lo + CHUNK]
            runs = np.broadcast_to(self.runs[None], (len(obs), *self.runs.shape))
            g = -self.beta * transformed_free_energy(runs, obs, var, KIND, self.prior_variance)
            for k in range(p):
                gk = g[:, self.labels == k]
                top = gk.max(axis=1)
                out[lo:lo + CHUNK, k] = -(top + np.log(np.mean(np.exp(gk - top[:, None]), axis=1))) / self.beta
        return out

    def accuracy(self, observed: np.ndarray, labels: np.ndarray) -> dict[str, float]:
        """The accuracy after 25, 50, 75 and 100 % of each trajectory."""
        return accuracy_at_steps(self.energy(observed), labels)


def mixture_mean_template(runs: np.ndarray, trajectories: np.ndarray, labels: np.ndarray, p: int,
                          prior_variance: float, shrinkage: float) -> Template:
    """One hypothesis per letter: the mean of its styles' free runs, with the similarity inferred;
    the variances from the trajectories' errors under their letter's mean (after its similarity)."""
    labels = np.asarray(labels)
    _check(runs, labels, p)
    means = np.stack([runs[labels == k].mean(0) for k in range(p)])
    fitted = fit_transform(means[labels], trajectories, KIND, prior_variance)
    variance = letter_variance(trajectories - fitted, labels, p, shrinkage, VARIANCE_FLOOR)
    return Template(means=means, variance=variance, transform=KIND, prior_variance=prior_variance)
