"""Fitting one cause vector per trajectory to a trained visual network whose weights stay fixed:
the causes whose free run comes closest to the trajectory (the free energy of the causes with no
prior: the squared error of the free run), minimised by damped Gauss–Newton steps
(Levenberg–Marquardt, the network linearised by finite differences). The paper's cause update
descends the gradient of the same error; the second-order steps reach its minimum in a dozen
iterations where the gradient needs thousands.

From the letter's one-hot, the shipped 20-letter network's free runs come to a mean squared error
of about 0.011 of its training trajectories after 12 steps (0.33 from the one-hot): the causes
then say how each was written, and :mod:`pcaif_model.style_mixture` continues a letter from a
mixture of them.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import cast

import numpy as np

from pcaif_model.pcrnn import PCRNN
from pcaif_model.style import StyleCauses
from pcaif_model.style_mixture import free_runs

__all__ = ["minimise_free_energy", "fit_style_causes", "STEP"]

STEP = 1e-3  # the finite difference of the network's linearisation


def minimise_free_energy(predict: Callable[[np.ndarray], np.ndarray], target: np.ndarray, start: np.ndarray,
                         mean: np.ndarray, precision: np.ndarray, noise: float, iterations: int) -> np.ndarray:
    """Causes (B, p) minimising |target − predict(c)|² / 2σ² + ½ (c − mean)ᵀ precision (c − mean)
    per row, from ``start``, by damped Gauss–Newton (Levenberg–Marquardt) steps: the prediction
    (B, m) linearised by finite differences; a step is kept only where it lowers the row's energy."""
    batch, p = start.shape

    def energy(c: np.ndarray, pred: np.ndarray) -> np.ndarray:
        d = c - mean
        return cast(np.ndarray, np.sum((target - pred) ** 2, axis=1) / (2 * noise ** 2)
                    + 0.5 * np.einsum("bi,bij,bj->b", d, precision, d))

    c = start.copy()
    pred = predict(c)
    f = energy(c, pred)
    damping = np.full(batch, 1.0)
    for _ in range(iterations):
        probes = (c[:, None] + STEP * np.eye(p)[None]).reshape(-1, p)
        jac = (predict(probes).reshape(batch, p, -1) - pred[:, None]).transpose(0, 2, 1) / STEP  # (B, m, p)
        jj = np.einsum("bij,bik->bjk", jac, jac) / noise ** 2
        scale = np.trace(jj, axis1=1, axis2=2)[:, None, None] / p * np.eye(p)
        grad = np.einsum("bij,bi->bj", jac, target - pred) / noise ** 2 - np.einsum("bij,bj->bi", precision, c - mean)
        step = np.linalg.solve(jj + precision + damping[:, None, None] * scale, grad[..., None])[..., 0]
        new = c + step
        new_pred = predict(new)
        new_f = energy(new, new_pred)
        ok = new_f < f
        c[ok], pred[ok], f[ok] = new[ok], new_pred[ok], new_f[ok]
        damping = np.where(ok, damping / 3, damping * 4)
    return cast(np.ndarray, c)


def fit_style_causes(model: PCRNN, trajectories: np.ndarray, labels: np.ndarray, iterations: int = 12) -> StyleCauses:
    """One cause vector per trajectory (N, T, k) of a trained network (its weights fixed): from the
    letter's one-hot, the causes whose free run comes closest to the trajectory (no prior)."""
    trajectories = np.asarray(trajectories, dtype=float)
    n, steps, k = trajectories.shape
    p = model.config.n_causes

    def predict(c: np.ndarray) -> np.ndarray:
        return free_runs(model, c, steps).reshape(len(c), -1)

    start = model.one_hot(labels).astype(float)
    causes = minimise_free_energy(predict, trajectories.reshape(n, -1), start, start, np.zeros((n, p, p)), 1.0, iterations)
    return StyleCauses(causes=causes, labels=np.asarray(labels, dtype=int))
