"""A continuous style cause inside each letter hypothesis: how large, and how turned, the letter
is written. The hypothesis predicts xₜ (its template, or its copy of the visual network); what
is seen is x*ₜ = A(θ)·xₜ + noise of variance σ²ₜ (the recipe of :mod:`pcaif_model.letter_evidence`),
with θ a hidden cause of the hypothesis:

- ``scale``: A = s·I (θ = s);
- ``axes``: A = diag(sₓ, s_y);
- ``similarity``: A = [[a, −b], [b, a]] (θ = (a, b): a size and a rotation, i.e. a slant).

The prior is θ ~ N(θ₀, v·I) with θ₀ the identity (v: ``prior_variance``, chosen on the training
split). θ is inferred online, exactly (the model is linear in θ, so its posterior is Gaussian: a
Kalman update per seen coordinate), and the free energy of the hypothesis is the prequential
evidence: each coordinate of x*ₜ is scored under the prediction made from the steps before it,

    Fₖ(t) = Σ_{s ≤ t} Σⱼ ½ [ rₛ,ⱼ² / σ̃²ₛ,ⱼ + log σ̃²ₛ,ⱼ ],   σ̃² = σ² + hᵀ S h

(r the residual of the posterior mean, S its covariance, h the coordinate's regressor), which is
−log p(x*₀..ₜ | k) up to a constant: a hypothesis pays for the flexibility of its cause (Occam's
factor). With ``prior_variance`` → 0 it is the plain free energy of :func:`letter_evidence.free_energy`.

A tempo (:func:`warp_tempo`) is the other style cause here: the letter written faster at its start
and slower at its end, or the reverse, as a time warp of the prediction with its ends fixed,
τ(t) = (T − 1)·(t / (T − 1))^γ; a hypothesis averages its evidence over a small grid of γ.
"""

from __future__ import annotations

import enum
from typing import cast

import numpy as np

from pcaif_model.validation import check_array

__all__ = ["TransformKind", "transformed_free_energy", "fit_transform", "map_transform", "apply_transform", "warp_tempo"]


class TransformKind(str, enum.Enum):
    """Which transform of the hypothesis' prediction the style cause θ is."""

    SCALE = "scale"
    AXES = "axes"
    SIMILARITY = "similarity"

    @property
    def identity(self) -> np.ndarray:
        return np.array({"scale": [1.0], "axes": [1.0, 1.0], "similarity": [1.0, 0.0]}[self.value])


def _regressor(kind: TransformKind, x: np.ndarray, j: int) -> np.ndarray:
    """h (R, q) with (A(θ)·x)ⱼ = h·θ, for predictions x (R, 2)."""
    if kind is TransformKind.SCALE:
        return x[:, j:j + 1]
    if kind is TransformKind.AXES:
        h = np.zeros((len(x), 2))
        h[:, j] = x[:, j]
        return h
    return np.stack([x[:, 0], -x[:, 1]], axis=1) if j == 0 else np.stack([x[:, 1], x[:, 0]], axis=1)


def _check(predictions: np.ndarray, observed: np.ndarray, prior_variance: float) -> tuple[np.ndarray, np.ndarray]:
    observed = check_array("observed trajectories", observed, (None, None, 2))
    predictions = check_array("predictions", predictions, (observed.shape[0], None, observed.shape[1], 2))
    if not (np.isfinite(prior_variance) and prior_variance > 0):
        raise ValueError(f"the transform's prior variance must be finite and > 0, got {prior_variance}")
    return predictions, observed


def transformed_free_energy(predictions: np.ndarray, observed: np.ndarray, variance: np.ndarray,
                            kind: TransformKind, prior_variance: float) -> np.ndarray:
    """Cumulative Fₖ(t) (B, p, T) of every hypothesis, its transform inferred online.

    ``predictions`` (B, p, T, 2): each hypothesis' xₜ for each observed trajectory (a template's
    are the same for every row); ``observed`` (B, T, 2); ``variance`` σ² (p, T, 2)."""
    predictions, observed = _check(predictions, observed, prior_variance)
    kind = TransformKind(kind)
    batch, p, steps, k = predictions.shape
    variance = check_array("variance", variance, (p, steps, k))
    rows = batch * p
    x = predictions.reshape(rows, steps, k)
    y = np.repeat(observed, p, axis=0)
    var = np.broadcast_to(variance[None], (batch, p, steps, k)).reshape(rows, steps, k)
    q = kind.identity.size
    mean = np.tile(kind.identity, (rows, 1))
    cov = np.tile(np.eye(q) * prior_variance, (rows, 1, 1))
    energy = np.zeros((rows, steps))
    for t in range(steps):
        for j in range(k):
            h = _regressor(kind, x[:, t], j)
            ch = np.einsum("rab,rb->ra", cov, h)
            s2 = var[:, t, j] + np.einsum("ra,ra->r", h, ch)
            r = y[:, t, j] - np.einsum("ra,ra->r", h, mean)
            energy[:, t] += 0.5 * (r * r / s2 + np.log(s2))
            gain = ch / s2[:, None]
            mean = mean + gain * r[:, None]
            cov = cov - np.einsum("ra,rb->rab", gain, ch)
    return cast(np.ndarray, np.cumsum(energy, axis=1).reshape(batch, p, steps))


def fit_transform(predictions: np.ndarray, observed: np.ndarray, kind: TransformKind,
                  prior_variance: float) -> np.ndarray:
    """A(θ̂)·x (B, T, 2): each trajectory's prediction (B, T, 2) under its MAP transform from the
    whole trajectory (unit noise, the prior as a ridge towards the identity); what the variance of
    the hypotheses with a transform is estimated from."""
    return apply_transform(predictions, map_transform(predictions, observed, kind, prior_variance), kind)


def map_transform(predictions: np.ndarray, observed: np.ndarray, kind: TransformKind,
                  prior_variance: float) -> np.ndarray:
    """θ̂ (B, q): the MAP transform of each prediction (B, T, 2) towards what is observed (B, T, 2),
    unit noise and the prior N(identity, v·I)."""
    predictions, observed = _check(predictions[:, None], observed, prior_variance)
    kind = TransformKind(kind)
    x = predictions[:, 0]
    q = kind.identity.size
    a = np.tile(np.eye(q) / prior_variance, (len(x), 1, 1))
    b = np.tile(kind.identity / prior_variance, (len(x), 1))
    for t in range(x.shape[1]):
        for j in range(2):
            h = _regressor(kind, x[:, t], j)
            a += np.einsum("ra,rb->rab", h, h)
            b += h * observed[:, t, j:j + 1]
    return cast(np.ndarray, np.linalg.solve(a, b[..., None])[..., 0])


def apply_transform(predictions: np.ndarray, theta: np.ndarray, kind: TransformKind) -> np.ndarray:
    """A(θ)·x (B, T, 2) of predictions (B, T, 2) under transforms θ (B, q)."""
    kind = TransformKind(kind)
    out = np.empty_like(predictions)
    for t in range(predictions.shape[1]):
        for j in range(2):
            out[:, t, j] = np.einsum("ra,ra->r", _regressor(kind, predictions[:, t], j), theta)
    return out


def warp_tempo(trajectories: np.ndarray, gamma: float) -> np.ndarray:
    """``trajectories`` (N, T, k) at tempo γ: x(τ(t)), τ(t) = (T − 1)·(t / (T − 1))^γ, linearly
    interpolated (γ = 1: unchanged; γ < 1: the start is gone through faster)."""
    trajectories = check_array("trajectories", trajectories, (None, None, None))
    if not (np.isfinite(gamma) and gamma > 0):
        raise ValueError(f"a tempo γ must be finite and > 0, got {gamma}")
    if gamma == 1.0:
        return cast(np.ndarray, trajectories.copy())
    steps = trajectories.shape[1]
    grid = np.arange(steps, dtype=float)
    tau = (steps - 1) * (grid / max(steps - 1, 1)) ** gamma
    lo = np.minimum(np.floor(tau).astype(int), steps - 1)
    hi = np.minimum(lo + 1, steps - 1)
    w = (tau - lo)[None, :, None]
    return cast(np.ndarray, (1.0 - w) * trajectories[:, lo] + w * trajectories[:, hi])
