"""The paper's hidden-cause inference: the causes start uniform and descend the prediction error
of a presented trajectory (α_c), clipped and renormalised after each step; the visual model's
weights do not change. Each presentation restarts the hidden state from h_init and carries the
causes over. :mod:`pcaif_model.recognition` holds the default recognition (model selection over
the letters); this is the variant ``pcaif infer --method gradient`` runs."""

from __future__ import annotations

from typing import Any

import numpy as np

from pcaif_model.episode import PCRNNUnit
from pcaif_model.pcrnn import PCRNN
from pcaif_model.validation import check_positive_int

__all__ = ["infer_causes", "classify", "select_inference_rates", "INFERENCE_GRID"]


def infer_causes(
    visual: PCRNN,
    trajectories: np.ndarray,
    alpha_h: float = 0.01,
    alpha_c: float = 0.1,
    presentations: int = 5,
) -> np.ndarray:
    """Hidden-cause inference: causes start uniform; each presentation restarts the hidden state
    from h_init and carries the causes over. Returns the causes after every step, (P, B, T, p)."""
    check_positive_int("presentations", presentations)
    batch, steps, _ = trajectories.shape
    unit = PCRNNUnit(visual, alpha_h=alpha_h, alpha_c=alpha_c, project=True)
    causes = visual.uniform_causes(batch)
    history = np.empty((presentations, batch, steps, visual.config.n_causes))
    for k in range(presentations):
        unit.reset(causes)
        for t in range(steps):
            unit.predict()
            post = unit.correct(trajectories[:, t])
            history[k, :, t] = post.c
        assert unit.state is not None  # set by reset()
        causes = unit.state.c
    return history


def classify(history: np.ndarray, labels: np.ndarray, n_classes: int) -> dict[str, Any]:
    """Accuracy and confusion matrix (rows: true letter, columns: inferred) of the final causes."""
    pred = history[-1, :, -1].argmax(axis=-1)
    conf = np.zeros((n_classes, n_classes), dtype=int)
    np.add.at(conf, (labels, pred), 1)
    per_presentation = [float(np.mean(history[k, :, -1].argmax(-1) == labels)) for k in range(history.shape[0])]
    return {"accuracy": float(np.mean(pred == labels)), "confusion": conf.tolist(), "accuracy_per_presentation": per_presentation}


INFERENCE_GRID = {"alpha_h": (0.001, 0.01, 0.1), "alpha_c": (0.01, 0.1, 1.0, 10.0)}


def select_inference_rates(
    visual: PCRNN,
    trajectories: np.ndarray,
    labels: np.ndarray,
    presentations: int = 5,
    grid: dict[str, Any] = INFERENCE_GRID,
) -> dict[str, Any]:
    """Choose (α_h, α_c) for hidden-cause inference on *training* trajectories: the best accuracy
    of the grid, ties broken by the larger mean final belief in the true letter."""
    results = []
    for ah in grid["alpha_h"]:
        for ac in grid["alpha_c"]:
            hist = infer_causes(visual, trajectories, ah, ac, presentations)
            acc = classify(hist, labels, visual.config.n_causes)["accuracy"]
            belief = float(np.mean(hist[-1, np.arange(len(labels)), -1, labels]))
            results.append({"alpha_h": ah, "alpha_c": ac, "accuracy": acc, "belief": belief})
    best = max(results, key=lambda r: (r["accuracy"], r["belief"]))
    return {"alpha_h": best["alpha_h"], "alpha_c": best["alpha_c"], "grid": results}
