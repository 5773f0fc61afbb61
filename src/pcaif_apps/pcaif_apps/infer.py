"""What ``pcaif infer`` reports: recognition of data-set trajectories or of what the arm writes,
by the hypotheses of :mod:`pcaif_model.recognition` (default) or the paper's gradient descent on
the causes (:func:`pcaif_model.cause_inference.infer_causes`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from pcaif_apps.training import free_run_motor
from pcaif_model.arm import Arm
from pcaif_model.cause_inference import infer_causes
from pcaif_model.models import ModelFile, calibration_of
from pcaif_model.recognition import (
    EARLY_FRACTIONS,
    InferMethod,
    accuracy_at,
    first_right_step,
    recognize,
)

__all__ = ["GradientSettings", "recognition_metrics", "arm_writing", "run_inference"]


@dataclass(frozen=True)
class GradientSettings:
    """The paper's inference: rates and presentations (each restarts h from h_init, keeps c)."""

    alpha_h: float = 0.01
    alpha_c: float = 0.1
    presentations: int = 5


def recognition_metrics(beliefs: np.ndarray, labels: np.ndarray, letters: tuple[str, ...]) -> dict[str, Any]:
    """Accuracy (last step), accuracy after each fraction seen, confusion (rows: true letter,
    columns: recognised), mean belief in the true letter, first step from which it stayed right."""
    labels = np.asarray(labels, dtype=int)
    pred = beliefs[:, -1].argmax(-1)
    p = len(letters)
    conf = np.zeros((p, p), dtype=int)
    np.add.at(conf, (labels, pred), 1)
    first = first_right_step(beliefs, labels)
    return {
        "accuracy": float(np.mean(pred == labels)),
        "accuracy_at": accuracy_at(beliefs, labels, EARLY_FRACTIONS),
        "confusion": conf.tolist(),
        "mean_true_belief": float(np.mean(beliefs[np.arange(len(labels)), -1, labels])),
        "recognized": [letters[i] for i in pred],
        "recognized_prob": beliefs[:, -1].max(-1).tolist(),
        "first_right_step": first.tolist(),
    }


def arm_writing(visual: ModelFile, motor: ModelFile, letters: tuple[str, ...] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """What the free-running motor network writes through the arm, f(m) (B, T, 2), one row per
    letter, with the letters' indices among the *visual* model's causes."""
    letters = tuple(motor.letters) if letters is None else letters
    missing = [c for c in letters if c not in visual.letters]
    if missing:
        raise ValueError(f"the visual model knows {''.join(visual.letters)}, not {''.join(missing)}")
    if motor.arm is None:
        raise ValueError("the motor model file has no arm")
    _, drawn = free_run_motor(motor.model, np.array([motor.label(c) for c in letters]), visual.preprocessing.steps,
                              Arm(motor.arm))
    return drawn, np.array([visual.label(c) for c in letters])


def run_inference(visual: ModelFile, trajectories: np.ndarray, labels: np.ndarray, method: InferMethod,
                  gradient: GradientSettings = GradientSettings()) -> tuple[np.ndarray, dict[str, Any]]:
    """Beliefs (B, T, p) after every step of the last presentation, and the metrics."""
    if method is InferMethod.HYPOTHESES:
        cal = calibration_of(visual)
        beliefs = recognize(visual.model, trajectories, cal)
        settings: dict[str, Any] = {"alpha_h": cal.alpha_h, "temperature": cal.temperature,
                    "precision": "learned" if visual.recognition is not None else "unit (the model has no calibration)"}
    else:
        history = infer_causes(visual.model, trajectories, gradient.alpha_h, gradient.alpha_c, gradient.presentations)
        beliefs = history[-1]
        settings = {"alpha_h": gradient.alpha_h, "alpha_c": gradient.alpha_c, "presentations": gradient.presentations,
                    "accuracy_per_presentation": [float(np.mean(history[k, :, -1].argmax(-1) == labels))
                                                  for k in range(history.shape[0])]}
    metrics = recognition_metrics(beliefs, labels, visual.letters)
    metrics.update({"method": method.value, "settings": settings, "letters": list(visual.letters),
                    "trajectories": int(len(labels))})
    return beliefs, metrics
