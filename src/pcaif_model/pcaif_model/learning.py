"""The paper's four local learning rules (no backpropagation through time), two schedules.

Per step t and per trajectory, from quantities the PC-RNN already computed::

    ΔW_out = −λ_out · tanh(hₜ) εₜᵀ
    ΔW_p   = −λ_p   · tanh(h*ₜ₋₁) [(W_fᵀ ε'ₜ) ⊙ (W_cᵀ cₜ₋₁)]ᵀ
    ΔW_f   = −λ_f   · ε'ₜ [(W_pᵀ tanh h*ₜ₋₁) ⊙ (W_cᵀ cₜ₋₁)]ᵀ
    ΔW_c   = −λ_c   · cₜ₋₁ [(W_fᵀ ε'ₜ) ⊙ (W_pᵀ tanh h*ₜ₋₁)]ᵀ

The recurrent rules pair step t's error with step t − 1's state and causes, so step 0 has no
recurrent term. A schedule only decides when the per-step terms are averaged and applied:

- ``"online"``: after every step, averaged over the batch (the paper's presentation);
- ``"episode"``: once per trajectory, averaged over all its steps and the batch (the notebook).

Both call :func:`local_gradients` on rows of per-step terms: one code path.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, Literal

import numpy as np

from pcaif_model.pcrnn import PCRNN, Posterior, Prior, check_rate

__all__ = ["LearningRates", "LocalLearner", "local_gradients", "Schedule"]

Schedule = Literal["online", "episode"]


@dataclass(frozen=True)
class LearningRates:
    """λ_out for W_out; λ_p, λ_f, λ_c for the recurrent factors (the notebook uses one λ_r)."""

    lr_out: float = 0.1
    lr_p: float = 3.0
    lr_f: float = 3.0
    lr_c: float = 3.0

    def __post_init__(self) -> None:
        for name in ("lr_out", "lr_p", "lr_f", "lr_c"):  # stored as Python floats (see PCRNNConfig.tau)
            object.__setattr__(self, name, check_rate(name, getattr(self, name)))

    @classmethod
    def uniform(cls, lr_out: float, lr_rec: float) -> LearningRates:
        return cls(lr_out=lr_out, lr_p=lr_rec, lr_f=lr_rec, lr_c=lr_rec)

    def scaled(self, out_factor: float = 1.0, rec_factor: float = 1.0) -> LearningRates:
        return replace(
            self,
            lr_out=self.lr_out * out_factor,
            lr_p=self.lr_p * rec_factor,
            lr_f=self.lr_f * rec_factor,
            lr_c=self.lr_c * rec_factor,
        )


def local_gradients(
    model: PCRNN,
    tanh_h: np.ndarray,
    eps: np.ndarray,
    rec: tuple[Any, ...] | None,  # arrays; the last (a ⊙ g) may be None
) -> tuple[dict[str, np.ndarray], int, int]:
    """Sums over rows of the four rules' terms (before the −λ factor), and the row counts.

    tanh_h (N, n) and eps (N, k) are rows of (tanh hₜ, εₜ); ``rec`` is None or rows
    (tanh h*ₜ₋₁, a = W_pᵀ tanh h*ₜ₋₁, cₜ₋₁, g = W_cᵀ cₜ₋₁, ε'ₜ[, a ⊙ g]) of steps that have a
    previous step (a ⊙ g, if given, saves recomputing it).
    Returns (sums, rows of the output rule, rows of the recurrent rules).
    """
    w = model.weights
    sums = {"w_out": tanh_h.T @ eps}
    n_rec = 0
    if rec is not None and rec[0].shape[0]:
        tanh_prev, a_prev, c_prev, g_prev, eps_h = rec[:5]
        u_prev = rec[5] if len(rec) > 5 and rec[5] is not None else a_prev * g_prev
        n_rec = tanh_prev.shape[0]
        back = eps_h @ w.w_f  # W_fᵀ ε'ₜ, (N, d)
        sums["w_p"] = tanh_prev.T @ (back * g_prev)
        sums["w_f"] = eps_h.T @ u_prev
        back *= a_prev  # (W_fᵀ ε'ₜ) ⊙ (W_pᵀ tanh h*ₜ₋₁), in place: W_fᵀ ε'ₜ is not needed any more
        sums["w_c"] = c_prev.T @ back
    return sums, tanh_h.shape[0], n_rec


class LocalLearner:
    """Applies the local rules to ``model.weights`` on a schedule.

    Call :meth:`observe` after each step's posterior, :meth:`finish` at the end of a trajectory.
    Steps without a target (free run) carry no error and are skipped. The episode schedule sums
    the per-step terms as they come (the weights do not change within a trajectory) and applies
    their mean at :meth:`finish`.
    """

    def __init__(self, model: PCRNN, rates: LearningRates, schedule: Schedule = "episode") -> None:
        if schedule not in ("online", "episode"):
            raise ValueError(f"learning schedule must be 'online' or 'episode', got {schedule!r}")
        self.model = model
        self.rates = rates
        self.schedule: Schedule = schedule
        self.updates = 0
        self.discard()

    def observe(self, prior: Prior, post: Posterior) -> None:
        if post.eps is None:
            return
        rec = None
        if prior.tanh_h_prev is not None:
            rec = (prior.tanh_h_prev, prior.a_prev, prior.c_prev, prior.g_prev, post.eps_h, prior.u_prev)
        sums, n_out, n_rec = local_gradients(self.model, prior.tanh_h, post.eps, rec)
        if self.schedule == "online":
            self._apply(sums, n_out, n_rec)
            return
        for name, value in sums.items():
            acc = self._sums.get(name)
            if acc is None:
                self._sums[name] = value  # a fresh array from the matmul: ours to add into
            else:
                acc += value
        self._n_out += n_out
        self._n_rec += n_rec

    def finish(self) -> None:
        """End of a trajectory: apply the mean of the accumulated terms (episode schedule)."""
        if self.schedule == "episode" and self._n_out:
            self._apply(self._sums, self._n_out, self._n_rec)
        self.discard()

    def discard(self) -> None:
        """Drop the terms of an unfinished trajectory (an aborted episode learns nothing)."""
        self._sums: dict[str, np.ndarray] = {}
        self._n_out = 0
        self._n_rec = 0

    def _apply(self, sums: dict[str, np.ndarray], n_out: int, n_rec: int) -> None:
        w = self.model.weights
        lr = {"w_out": self.rates.lr_out, "w_p": self.rates.lr_p, "w_f": self.rates.lr_f, "w_c": self.rates.lr_c}
        for name, total in sums.items():
            if lr[name]:
                rows = n_out if name == "w_out" else n_rec
                setattr(w, name, getattr(w, name) - (lr[name] / rows) * total)
        self.updates += 1
