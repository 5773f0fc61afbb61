"""Continuing a letter from a mixture of its learned styles: a per-letter mixture prior over the
per-trajectory causes of a style network (:mod:`pcaif_model.style`).

Each component j of the letter is one learned cause vector cⱼ (one per training trajectory). While
the first t₀ steps are seen, component j runs the network from cⱼ, its hidden state corrected
towards what is seen by α_h (the paper's posterior) and its causes by α_c (the paper's cause
update, :meth:`PCRNN.posterior`); its prediction is x̂ⱼ,ₜ, and after t₀ it runs free.
The component's prediction carries two continuous causes of its own, both inferred from the
seen part:

- a translation: the prediction is moved to the last seen point (x*ₜ₀₋₁), the posterior of an
  offset that may drift from step to step;
- a similarity θ = (a, b), A(θ) = [[a, −b], [b, a]], a size and a slant about that point, with the
  prior θ ~ N(identity, v·I) of :mod:`pcaif_model.letter_transform` (v = 0: no similarity),
  fitted to the seen part by its MAP (unit noise).

With zₜ = x*ₜ − x*ₜ₀₋₁ and uⱼ,ₜ = x̂ⱼ,ₜ − x̂ⱼ,ₜ₀₋₁ the component's prediction error on the seen part
is Eⱼ = Σₜ |zₜ − A(θⱼ)·uⱼ,ₜ|², its posterior weight wⱼ ∝ exp(−Eⱼ / 2σ²) (σ: ``noise``), and the
continuation is the posterior's mean free run, x*ₜ₀₋₁ + Σⱼ wⱼ·A(θⱼ)·uⱼ,ₜ for t ≥ t₀.

Told the letter, the components are that letter's; otherwise all letters' (the letter inferred is
the one of the largest summed weight). ``exclude`` leaves one component out per row: on the
training trajectories, their own learned vector, so that a choice made there is cross-fitted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pcaif_model.letter_transform import TransformKind, apply_transform, map_transform
from pcaif_model.pcrnn import PCRNN, check_rate
from pcaif_model.style import StyleCauses, check_prefix

__all__ = ["MixtureSettings", "MixtureContinuation", "component_runs", "free_runs", "mix", "allowed_components", "mixture_runs",
           "continue_from_mixture"]

CHUNK = 40  # prefixes mixed at a time


@dataclass(frozen=True)
class MixtureSettings:
    """σ of the components' weights, v of the similarity's prior (0: none), and the rates of each
    component's hidden-state correction and cause update while the prefix is seen. The defaults:
    the 20-letter choice on the training split (``pcaif experiment style``, docs/style.md)."""

    noise: float = 1.5
    transform_variance: float = 0.003
    alpha_h: float = 0.0
    alpha_c: float = 0.0

    def __post_init__(self) -> None:
        for name in ("noise", "transform_variance", "alpha_h", "alpha_c"):
            object.__setattr__(self, name, check_rate(name, getattr(self, name)))
        if self.noise == 0:
            raise ValueError("the mixture's noise σ must be > 0")


@dataclass(frozen=True)
class MixtureContinuation:
    """The continuations (B, T − t₀, 2), the posterior weights over the learned causes (B, N) and
    the letters used or inferred (B,)."""

    continuation: np.ndarray
    weights: np.ndarray
    letters: np.ndarray


def component_runs(model: PCRNN, causes: np.ndarray, prefix: np.ndarray, steps: int, alpha_h: float,
                   alpha_c: float) -> np.ndarray:
    """The network's predictions (R, steps, k) from ``causes`` (R, p), seeing ``prefix`` (R, t₀, k)
    (corrected by α_h, causes by α_c) and running free after it."""
    state = model.reset(causes)
    out = []
    for t in range(steps):
        pr = model.prior(state)
        out.append(pr.x)
        seen = t < prefix.shape[1]
        post = model.posterior(pr, prefix[:, t] if seen else None, alpha_h if seen else 0.0,
                               alpha_c if seen else 0.0)
        state = model.advance(pr, post)
    return np.stack(out, axis=1)


def free_runs(model: PCRNN, causes: np.ndarray, steps: int) -> np.ndarray:
    """The network's free runs (R, steps, k) from ``causes`` (R, p), seeing nothing."""
    return component_runs(model, causes, np.zeros((len(causes), 0, model.config.n_out)), steps, 0.0, 0.0)


def mix(runs: np.ndarray, prefix: np.ndarray, allowed: np.ndarray, noise: float,
        transform_variance: float) -> tuple[np.ndarray, np.ndarray]:
    """The mixture's continuations (B, T − t₀, k) and weights (B, N) from the components' runs
    (B, N, T, k) on the prefixes (B, t₀, k); ``allowed`` (B, N) says which components count."""
    batch, n, steps, k = runs.shape
    seen = prefix.shape[1]
    rows, cols = np.nonzero(allowed)
    x = runs[rows, cols]  # (P, T, k): the allowed pairs only
    u = x - x[:, seen - 1:seen]
    z = prefix[rows] - prefix[rows, -1:]
    if transform_variance > 0:
        theta = map_transform(u[:, :seen], z, TransformKind.SIMILARITY, transform_variance)
        u = apply_transform(u, theta, TransformKind.SIMILARITY)
    energy = np.full((batch, n), np.inf)
    energy[rows, cols] = np.sum((z - u[:, :seen]) ** 2, axis=(1, 2))
    weights = np.exp(-(energy - energy.min(axis=1, keepdims=True)) / (2.0 * noise ** 2))
    weights /= weights.sum(axis=1, keepdims=True)
    cont = np.zeros((batch, steps - seen, k))
    np.add.at(cont, rows, weights[rows, cols][:, None, None] * u[:, seen:])
    return prefix[:, -1:] + cont, weights


def allowed_components(style: StyleCauses, batch: int, labels: np.ndarray | None = None,
                       exclude: np.ndarray | None = None) -> np.ndarray:
    """Which learned vectors (B, N) are components for each row: those of the letter told
    (``labels`` (B,)) or all (None), less one per row (``exclude`` (B,), −1: none)."""
    n, p = style.causes.shape
    allowed = np.ones((batch, n), dtype=bool)
    if labels is not None:
        labels = np.asarray(labels, dtype=int)
        if labels.shape != (batch,) or labels.min() < 0 or labels.max() >= p:
            raise ValueError(f"labels must be {batch} letter indices in [0, {p})")
        allowed = style.labels[None] == labels[:, None]
    if exclude is not None:
        exclude = np.asarray(exclude, dtype=int)
        if exclude.shape != (batch,) or exclude.max() >= n:
            raise ValueError(f"exclude must be {batch} indices below {n} (−1: none)")
        allowed[np.flatnonzero(exclude >= 0), exclude[exclude >= 0]] = False
    if not allowed.any(axis=1).all():
        raise ValueError("a row has no component left")
    return allowed


def mixture_runs(model: PCRNN, causes: np.ndarray, prefix: np.ndarray, steps: int, allowed: np.ndarray,
                 alpha_h: float, alpha_c: float) -> np.ndarray:
    """Every allowed component's run (B, N, T, k) for every prefix (the others are left at 0).
    Without correction (α_h = 0) a component's run does not depend on what is seen: made once."""
    batch, n = allowed.shape
    k = model.config.n_out
    if alpha_h == 0.0:
        free = free_runs(model, causes, steps)
        return np.broadcast_to(free[None], (batch, n, steps, k))
    rows, cols = np.nonzero(allowed)
    out = np.zeros((batch, n, steps, k))
    out[rows, cols] = component_runs(model, causes[cols], prefix[rows], steps, alpha_h, alpha_c)
    return out


def continue_from_mixture(model: PCRNN, style: StyleCauses, prefix: np.ndarray, steps: int,
                          settings: MixtureSettings, labels: np.ndarray | None = None,
                          exclude: np.ndarray | None = None) -> MixtureContinuation:
    """Continuations of the prefixes (B, t₀, k) of letters of ``steps`` steps from the mixture of
    the learned causes: of the letter told (``labels`` (B,)) or of every letter (None).
    ``exclude`` (B,): the index of one learned vector left out per row (−1: none)."""
    prefix = check_prefix(prefix, steps, model.config.n_out)
    batch = prefix.shape[0]
    allowed = allowed_components(style, batch, labels, exclude)
    cont = np.empty((batch, steps - prefix.shape[1], model.config.n_out))
    weights = np.empty(allowed.shape)
    for lo in range(0, batch, CHUNK):  # bounded memory: B·N runs of T steps
        sl = slice(lo, lo + CHUNK)
        runs = mixture_runs(model, style.causes, prefix[sl], steps, allowed[sl], settings.alpha_h, settings.alpha_c)
        cont[sl], weights[sl] = mix(runs, prefix[sl], allowed[sl], settings.noise, settings.transform_variance)
    p = style.causes.shape[1]
    letter_weight = np.stack([weights[:, style.labels == c].sum(axis=1) for c in range(p)], axis=1)
    letters = labels if labels is not None else letter_weight.argmax(axis=1)
    return MixtureContinuation(continuation=cont, weights=weights, letters=np.asarray(letters, dtype=int))
