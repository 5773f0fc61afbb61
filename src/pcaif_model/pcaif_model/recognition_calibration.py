"""The calibration of recognition by hypotheses (:mod:`pcaif_model.recognition`): the error
variances σ² (so the precisions Π = 1/σ²) of each letter at each step under its own hypothesis,
the temperature β, and α_h of the hypotheses' posterior, all chosen on the *training* split by
2-fold cross-fitting (σ² from one half, accuracy and likelihood of the true letter on the other).
A :class:`RecognitionCalibration` is stored in the visual model file."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np

from pcaif_model.letter_evidence import (
    VARIANCE_FLOOR,
    accuracy_at_steps,
    folds,
    free_energy,
    letter_variance,
)
from pcaif_model.pcrnn import PCRNN, check_rate
from pcaif_model.validation import check_array

__all__ = ["ALPHA_H_GRID", "SHRINKAGE_GRID", "TEMPERATURES", "RecognitionCalibration", "calibrate", "hypothesis_errors"]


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


def hypothesis_errors(model: PCRNN, trajectories: np.ndarray, alpha_h: float) -> np.ndarray:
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
        errors = hypothesis_errors(model, trajectories, ah)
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
