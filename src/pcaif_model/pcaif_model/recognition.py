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
the visual ROS node alike; its prediction is the belief-weighted mixture of the copies'.
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np

from pcaif_model.episode import PCRNNUnit
from pcaif_model.letter_evidence import (
    EARLY_FRACTIONS,
    VARIANCE_FLOOR,
    accuracy_at_steps,
    folds,
    free_energy,
    letter_variance,
    step_of,
)
from pcaif_model.pcrnn import PCRNN, Posterior, check_rate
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


@dataclass(frozen=True)
class RecognitionCalibration:
    """How a visual model recognises: α_h of the hypotheses' posterior, the error variances
    σ² (p, T, k) of each letter at each step, the temperature β, and how they were chosen."""

    alpha_h: float
    variance: np.ndarray
    temperature: float = 1.0
    info: dict[str, Any] = field(default_factory=dict[str, Any], compare=False)

    def __post_init__(self) -> None:
        check_rate("recognition alpha_h", self.alpha_h)
        var = check_array("recognition variance", self.variance, (None, None, None))
        if (var <= 0).any():
            raise ValueError("recognition variance must be > 0 everywhere")
        var = var.copy()
        var.flags.writeable = False
        object.__setattr__(self, "variance", var)
        if not np.isfinite(self.temperature) or self.temperature <= 0:
            raise ValueError(f"recognition temperature must be > 0, got {self.temperature}")

    @classmethod
    def unit(cls, n_causes: int, steps: int = 60, n_out: int = 2, alpha_h: float = 0.0) -> RecognitionCalibration:
        """Unit precision everywhere: plain sums of squared errors (a model without calibration)."""
        return cls(alpha_h=alpha_h, variance=np.ones((n_causes, steps, n_out)), info={"method": "unit precision"})

    def check(self, model: PCRNN) -> None:
        p, _, k = self.variance.shape
        if p != model.config.n_causes or k != model.config.n_out:
            raise ValueError(f"recognition variance has shape {self.variance.shape}, the model has "
                             f"{model.config.n_causes} causes and {model.config.n_out} outputs")

    def log_precision(self, t: int) -> np.ndarray:
        """log Πₜ (p, k); steps past the calibrated length use the last one."""
        return cast(np.ndarray, -np.log(self.variance[:, min(t, self.variance.shape[1] - 1)]))

    def to_meta(self) -> dict[str, Any]:
        return {"alpha_h": float(self.alpha_h), "temperature": float(self.temperature), "info": self.info}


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


def _errors(model: PCRNN, trajectories: np.ndarray, alpha_h: float) -> np.ndarray:
    """Prior errors εₖ,ₜ of every hypothesis copy, (B, p, T, k)."""
    batch, steps, k = trajectories.shape
    p = model.config.n_causes
    state = model.reset(np.tile(np.eye(p), (batch, 1)))
    target = np.repeat(trajectories, p, axis=0)
    eps = np.empty((batch * p, steps, k))
    for t in range(steps):
        pr = model.prior(state)
        post = model.posterior(pr, target[:, t], alpha_h)
        eps[:, t] = post.eps
        state = model.advance(pr, post)
    return eps.reshape(batch, p, steps, k)


def _own_variance(errors: np.ndarray, labels: np.ndarray, p: int, shrinkage: float) -> np.ndarray:
    """σ² (p, T, k) of each letter's errors under its own hypothesis (errors (B, p, T, k))."""
    return letter_variance(errors[np.arange(len(labels)), labels], labels, p, shrinkage, VARIANCE_FLOOR)


def _nll(free_energy: np.ndarray, labels: np.ndarray, temperature: float) -> float:
    """Mean over trajectories and steps of −log belief in the true letter (uniform prior)."""
    logits = -free_energy / temperature
    logits -= logits.max(axis=1, keepdims=True)
    log_z = np.log(np.exp(logits).sum(axis=1))
    return float(np.mean(log_z - logits[np.arange(len(labels)), labels]))


TEMPERATURES = tuple(float(t) for t in np.geomspace(0.1, 100.0, 31))
# the calibration's grid: α_h from none to where the cross-fitted score falls again (docs/recognition.md)
ALPHA_H_GRID = (0.0, 0.001, 0.003, 0.01, 0.03, 0.1, 0.3)
SHRINKAGE_GRID = (0.0, 0.5)


def calibrate(
    model: PCRNN,
    trajectories: np.ndarray,
    labels: np.ndarray,
    alpha_h: Sequence[float] = ALPHA_H_GRID,
    shrinkage: Sequence[float] = SHRINKAGE_GRID,
) -> RecognitionCalibration:
    """Choose α_h and the variance shrinkage, estimate σ² and fit β, all on *training* data.

    Every candidate is scored by 2-fold cross-fitting over each letter's trajectories (σ² from one
    half, accuracy and likelihood on the other): the best mean accuracy over the fractions of
    :data:`EARLY_FRACTIONS`, ties broken by the lower negative log-likelihood. The final σ² come
    from all the trajectories. The search is recorded in ``info``.
    """
    trajectories = check_array("trajectories", trajectories, (None, None, model.config.n_out))
    labels = np.asarray(labels, dtype=int)
    p = model.config.n_causes
    halves = folds(labels, p)
    search, best = [], None
    for ah in alpha_h:
        errors = _errors(model, trajectories, ah)
        for lam in shrinkage:
            energies = []
            for fit, held in (halves, halves[::-1]):
                var = _own_variance(errors[fit], labels[fit], p, lam)
                energies.append((free_energy(errors[held], var), labels[held]))
            fe = np.concatenate([e for e, _ in energies])
            lab = np.concatenate([lb for _, lb in energies])
            accs = accuracy_at_steps(fe, lab)
            nlls = [_nll(fe, lab, temp) for temp in TEMPERATURES]
            i = int(np.argmin(nlls))
            row: dict[str, Any] = {"alpha_h": float(ah), "shrinkage": float(lam), "accuracy": accs,
                   "mean_accuracy": float(np.mean(list(accs.values()))),
                   "temperature": TEMPERATURES[i], "nll": nlls[i]}
            search.append(row)
            if best is None or (row["mean_accuracy"], -row["nll"]) > (best[0]["mean_accuracy"], -best[0]["nll"]):
                best = (row, errors)
    assert best is not None
    row, errors = best
    variance = _own_variance(errors, labels, p, row["shrinkage"])
    info = {"method": "hypotheses with learned precision", "selected": row, "search": search,
            "trajectories": int(len(labels)), "selection": "2-fold cross-fit on the training split"}
    return RecognitionCalibration(alpha_h=row["alpha_h"], variance=variance, temperature=row["temperature"], info=info)
