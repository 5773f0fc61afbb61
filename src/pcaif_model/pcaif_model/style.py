"""Causes that capture style: continuous hidden causes that say how a particular letter is written.

Training (:func:`pcaif_apps.style_training.train_style_visual`) gives every training trajectory
its own cause vector, initialised at its letter's one-hot and learned with the weights by the
paper's cause update (as the parametric bias of an RNNPB): per step the update direction is

    gₜ = W_c·[(W_fᵀ ε'ₜ) ⊙ (W_pᵀ tanh h*ₜ₋₁)]                            (:func:`cause_gradient`)

and a trajectory's causes move by −α_c times its mean over the steps, once per iteration (the
episode schedule of the weights). The letters become clusters in cause space
(:class:`StyleCauses`: the learned vectors, their letters, each letter's centre and spread).

Inference (:func:`observe`): the causes of a letter start at its centre and descend the same
update online while the prefix is seen, with the hidden state corrected towards it by α_h (the
paper's posterior); each presentation of the prefix restarts h from h_init and keeps the causes.
A Gaussian prior centred on the letter's centre pulls them back (``prior_weight``: 0 is none).
The continuation is the free run of the network from the state reached at the prefix's end
(:func:`continue_free`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np

from pcaif_model.pcrnn import PCRNN, PCRNNState, Posterior, Prior, check_rate
from pcaif_model.validation import check_array, check_positive_int

__all__ = ["StyleCauses", "cause_gradient", "observe", "continue_free", "check_prefix", "continuation_distance"]


@dataclass(frozen=True)
class StyleCauses:
    """The causes (N, p) learned for the N training trajectories, and their letters (N,)."""

    causes: np.ndarray
    labels: np.ndarray

    def __post_init__(self) -> None:
        causes = check_array("style causes", self.causes, (None, None))
        labels = np.asarray(self.labels, dtype=int)
        if labels.shape != (causes.shape[0],):
            raise ValueError(f"{causes.shape[0]} style cause vectors for {labels.shape} labels")
        if labels.size and (labels.min() < 0 or labels.max() >= causes.shape[1]):
            raise ValueError(f"style labels outside [0, {causes.shape[1]})")
        missing = sorted(set(range(causes.shape[1])) - set(labels.tolist()))
        if missing:
            raise ValueError(f"no style causes for letter indices {missing}")
        object.__setattr__(self, "causes", causes.copy())
        object.__setattr__(self, "labels", labels.copy())

    @property
    def centres(self) -> np.ndarray:
        """Each letter's mean cause vector (p, p)."""
        p = self.causes.shape[1]
        return np.stack([self.causes[self.labels == c].mean(axis=0) for c in range(p)])

    def spread(self) -> np.ndarray:
        """Each letter's mean squared distance of its causes from its centre (p,)."""
        p = self.causes.shape[1]
        centres = self.centres
        return np.array([float(np.mean(np.sum((self.causes[self.labels == c] - centres[c]) ** 2, axis=1)))
                         for c in range(p)])


def cause_gradient(model: PCRNN, prior: Prior, post: Posterior) -> np.ndarray:
    """The paper's cause-update direction gₜ (B, p) of one step (zeros at t = 0)."""
    if prior.a_prev is None:
        return np.zeros_like(prior.c_prev)
    w = model.weights
    return cast(np.ndarray, ((post.eps_h @ w.w_f) * prior.a_prev) @ w.w_c.T)


def check_prefix(prefix: np.ndarray, steps: int, n_out: int) -> np.ndarray:
    """An observed prefix (B, t₀, k) of a letter of ``steps`` steps: 0 < t₀ < steps, finite."""
    prefix = np.asarray(prefix, dtype=float)
    if prefix.ndim != 3 or prefix.shape[2] != n_out:
        raise ValueError(f"the observed prefix must have shape (trajectories, steps, {n_out}), got {prefix.shape}")
    if prefix.shape[1] == 0:
        raise ValueError("the observed prefix has no steps: nothing to infer the style from")
    if prefix.shape[1] >= steps:
        raise ValueError(f"the observed prefix has {prefix.shape[1]} steps, the letter only {steps}: nothing is left to continue")
    if not np.isfinite(prefix).all():
        raise ValueError("the observed prefix holds NaN or infinite values")
    return prefix


def observe(model: PCRNN, prefix: np.ndarray, causes: np.ndarray, alpha_h: float, alpha_c: float,
            presentations: int = 1, centre: np.ndarray | None = None, prior_weight: float = 0.0) -> tuple[PCRNNState, np.ndarray]:
    """See ``prefix`` (B, t₀, k) online from ``causes`` (B, p); returns the state after its last
    step (of the last presentation) and the inferred causes (B, p). ``centre`` (B, p) and
    ``prior_weight``: the Gaussian prior's pull, added to every step's cause update."""
    check_rate("alpha_h", alpha_h)
    check_rate("alpha_c", alpha_c)
    check_rate("prior_weight", prior_weight)
    check_positive_int("presentations", presentations)
    c = np.array(causes, dtype=model.dtype)
    state = model.reset(c)
    for _ in range(presentations):
        state = model.reset(c)
        for t in range(prefix.shape[1]):
            pr = model.prior(state)
            post = model.posterior(pr, prefix[:, t], alpha_h)
            if alpha_c:
                step = cause_gradient(model, pr, post)
                if prior_weight and centre is not None:
                    step = step + prior_weight * (c - centre)
                c = c - alpha_c * step
                post = Posterior(eps=post.eps, h=post.h, eps_h=post.eps_h, c=c)
            state = model.advance(pr, post)
    return state, c


def continue_free(model: PCRNN, state: PCRNNState, steps: int) -> np.ndarray:
    """The network's free run (B, steps, k) from ``state``."""
    out = []
    for _ in range(steps):
        pr = model.prior(state)
        out.append(pr.x)
        state = model.advance(pr, model.posterior(pr, None, 0.0))
    return np.stack(out, axis=1)


def continuation_distance(predicted: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Mean distance per step of each trajectory's continuation to the truth, (B,)."""
    return cast(np.ndarray, np.linalg.norm(predicted - truth, axis=-1).mean(axis=1))
