"""Recognition: which letter a visual PC-RNN sees, by hidden-cause inference as Bayesian model
selection over the letter hypotheses.

Each observed trajectory is explained by p copies of the visual PC-RNN, one per letter
hypothesis k: copy k has its causes at the one-hot cₖ and its hidden state corrected towards the
observation with α_h (the paper's posterior, step 3 of the protocol). Every copy accumulates its
free energy online, the precision-weighted prediction error of its prior,

    Fₖ(t) = Σ_{s ≤ t} ½ Σⱼ [ Πₖ,ₛ,ⱼ · εₖ,ₛ,ⱼ² − log Πₖ,ₛ,ⱼ ]         (εₖ,ₛ = xₖ,ₛ − x*ₛ)

and the hidden causes of the network are the posterior belief over the hypotheses,

    cₜ = softmax(log c₋₁ − Fₖ(t) / β)

(c₋₁ the prior belief, uniform by default; β a temperature). The precisions Π = 1/σ² are the
inverse variances of each letter's prediction error at each step, estimated on the training
trajectories under their own hypothesis; β is fitted on the training split by cross-fitting
(variances from one half, likelihood of the true letter on the other), so the beliefs are
calibrated probabilities rather than one-hot votes. Both are a :class:`RecognitionCalibration`,
stored in the visual model file.

Why not the paper's gradient descent on c from uniform causes: the factorised gain field mixes
letters multiplicatively (W_cᵀ c), so a blend of causes predicts no blend of letters and the
gradient has no reliable direction past a few letters (:func:`pcaif_model.cause_inference.infer_causes`;
the numbers are in ``docs/recognition.md``).

:class:`HypothesisUnit` has the step protocol of :class:`pcaif_model.episode.PCRNNUnit` (reset,
predict, correct, end_episode), so it runs in :class:`~pcaif_model.episode.EpisodeRunner` and in
the visual ROS node alike; its prediction is the belief-weighted mixture of the copies'. Its
calibration (Π and β, chosen on the training split) is :mod:`pcaif_model.recognition_calibration`.
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from typing import Any, cast

import numpy as np

from pcaif_model.episode import PCRNNUnit
from pcaif_model.letter_evidence import EARLY_FRACTIONS, VARIANCE_FLOOR, step_of
from pcaif_model.pcrnn import PCRNN, Posterior
from pcaif_model.recognition_calibration import (
    ALPHA_H_GRID,
    SHRINKAGE_GRID,
    RecognitionCalibration,
    calibrate,
)
from pcaif_model.validation import check_array

__all__ = [
    "InferMethod",
    "first_right_step",
    "RecognitionCalibration",
    "HypothesisUnit",
    "recognize",
    "calibrate",
    "accuracy_at",
    "EARLY_FRACTIONS",
    "VARIANCE_FLOOR",
    "ALPHA_H_GRID",
    "SHRINKAGE_GRID",
]

class InferMethod(str, enum.Enum):
    """How the visual network recognises a letter."""

    HYPOTHESES = "hypotheses"  # Bayesian model selection over the letters, learned precision
    GRADIENT = "gradient"  # the paper: causes from uniform, gradient descent, clipped and renormalised


class HypothesisUnit:
    """The visual PC-RNN recognising: p hypothesis copies per trajectory (see the module text).

    ``reset(causes)`` takes the prior belief c₋₁ (B, p); ``predict()`` gives the belief-weighted
    prediction (B, k); ``correct(target)`` runs every copy's posterior, adds its free energy and
    returns a :class:`Posterior` whose ``c`` is the belief cₜ (B, p) and whose ``eps``, ``h``,
    ``eps_h`` are the belief-weighted mixtures of the copies'.
    """

    learner = None

    def __init__(self, model: PCRNN, calibration: RecognitionCalibration, alpha_c: float = 0.0) -> None:
        calibration.check(model)
        self.model = model
        self.calibration = calibration
        # the copies: one PC-RNN unit over B·p rows; α_c > 0 lets each copy's causes move from its
        # one-hot by the paper's gradient (a variant measured in docs/recognition.md: it blurs the
        # hypotheses and costs accuracy)
        self.copies = PCRNNUnit(model, alpha_h=calibration.alpha_h, alpha_c=alpha_c, project=True)
        self.alpha_h, self.alpha_c, self.project = self.copies.alpha_h, self.copies.alpha_c, True
        self._eye = np.eye(model.config.n_causes, dtype=model.dtype)
        self._x: np.ndarray | None = None  # the copies' priors of the current step (B·p, k)
        self._log_prior: np.ndarray | None = None
        self.free_energy: np.ndarray | None = None  # Fₖ(t) (B, p)
        self.belief: np.ndarray | None = None  # cₜ (B, p)

    @property
    def t(self) -> int:
        return self.copies.t

    def reset(self, causes: np.ndarray) -> None:
        p = self.model.config.n_causes
        prior = check_array("prior belief", causes, (None, p))
        if (prior < 0).any() or not np.allclose(prior.sum(axis=1), 1.0, atol=1e-6):
            raise ValueError("the prior belief over letters must be non-negative and sum to 1 per row")
        batch = prior.shape[0]
        with np.errstate(divide="ignore"):
            self._log_prior = np.log(prior)
        self.copies.reset(np.tile(self._eye, (batch, 1)))
        self.free_energy = np.zeros((batch, p))
        self.belief = prior.copy()
        self._x = None

    def predict(self) -> np.ndarray:
        self._x = self.copies.predict()
        return self._mix(self._x)

    def _mix(self, rows: np.ndarray) -> np.ndarray:
        """Belief-weighted mixture over the hypotheses: (B·p, m) → (B, m)."""
        p = self.model.config.n_causes
        per = rows.reshape(-1, p, rows.shape[-1])
        assert self.belief is not None, "reset() the unit before stepping it"
        return cast(np.ndarray, np.einsum("bp,bpm->bm", self.belief, per))

    def correct(self, target: np.ndarray | None) -> Posterior:
        if self._x is None or self.belief is None or self._log_prior is None or self.free_energy is None:
            raise RuntimeError("correct() before predict()")
        p, t = self.model.config.n_causes, self.copies.t
        batch = self.belief.shape[0]
        x_mix = self._mix(self._x)
        eps: np.ndarray | None = None
        if target is None:
            post = self.copies.correct(None)
        else:
            target = check_array("target", target, x_mix.shape, self._x.dtype)
            post = self.copies.correct(np.repeat(target, p, axis=0))
            log_pi = self.calibration.log_precision(t)  # (p, k)
            err = cast(np.ndarray, post.eps).reshape(batch, p, -1)  # not None: a target was given
            self.free_energy += 0.5 * np.sum(err * err * np.exp(log_pi) - log_pi, axis=-1)
            logits = self._log_prior - self.free_energy / self.calibration.temperature
            logits -= logits.max(axis=1, keepdims=True)
            belief = np.exp(logits)
            self.belief = belief / belief.sum(axis=1, keepdims=True)
            eps = x_mix - target
        self._x = None
        return Posterior(eps=eps, h=self._mix(post.h), eps_h=self._mix(post.eps_h), c=self.belief.copy())

    def end_episode(self) -> None:
        pass


def recognize(
    model: PCRNN,
    trajectories: np.ndarray,
    calibration: RecognitionCalibration,
    prior: np.ndarray | None = None,
    alpha_c: float = 0.0,
) -> np.ndarray:
    """Beliefs over the letters after every step of each trajectory, (B, T, p); one presentation,
    online (the belief at step t has seen steps 0..t only)."""
    trajectories = check_array("trajectories", trajectories, (None, None, model.config.n_out))
    batch, steps, _ = trajectories.shape
    if steps == 0:
        raise ValueError("trajectories have no steps")
    unit = HypothesisUnit(model, calibration, alpha_c)
    unit.reset(model.uniform_causes(batch) if prior is None else prior)
    out = np.empty((batch, steps, model.config.n_causes))
    for t in range(steps):
        unit.predict()
        out[:, t] = unit.correct(trajectories[:, t]).c
    return out


def accuracy_at(beliefs: np.ndarray, labels: np.ndarray, fractions: Sequence[float] = EARLY_FRACTIONS) -> dict[str, Any]:
    """Accuracy of the belief's argmax after each fraction of the trajectory has been seen."""
    steps = beliefs.shape[1]
    return {f"{f:g}": float(np.mean(beliefs[:, step_of(f, steps)].argmax(-1) == labels)) for f in fractions}


def first_right_step(beliefs: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """Per trajectory, the first step from which the belief's argmax stayed on the true letter
    (−1 if it is wrong at the last step)."""
    right = beliefs.argmax(-1) == labels[:, None]  # (B, T)
    steps = right.shape[1]
    # last wrong step + 1; all right → 0
    wrong_rev = ~right[:, ::-1]
    last_wrong = np.where(wrong_rev.any(axis=1), steps - 1 - wrong_rev.argmax(axis=1), -1)
    return np.where(right[:, -1], last_wrong + 1, -1)
