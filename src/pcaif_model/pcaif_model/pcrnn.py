"""Predictive-coding RNN (PC-RNN) of the paper, section "Predictive coding recurrent neural network".

One class serves both the visual model (output oᵛ, k = 2) and the motor model (output m, k = 3).
Every array has a leading batch axis B (one row per trajectory).

Symbols (paper → code):

===========  ===============  ==========================================================
paper        code             meaning
===========  ===============  ==========================================================
hₜ           ``Prior.h``      prior (top-down) hidden state, (B, n)
xₜ           ``Prior.x``      prediction W_outᵀ·tanh hₜ, (B, k); oᵛₜ or mₜ
x*ₜ          ``target``       the target the posterior is pulled towards, (B, k)
εₜ           ``Posterior.eps``    output prediction error xₜ − x*ₜ, (B, k)
h*ₜ          ``Posterior.h``      posterior (bottom-up) hidden state, (B, n)
ε'ₜ          ``Posterior.eps_h``  hidden-state error hₜ − h*ₜ, (B, n)
cₜ           ``Posterior.c``      hidden causes after the update, (B, p)
W_out        ``w_out``        (n, k) output weights
W_p, W_f     ``w_p, w_f``     (n, d) past-state and future-state factor weights
W_c          ``w_c``          (p, d) cause factor weights
===========  ===============  ==========================================================

Equations as implemented (per row of the batch)::

    hₜ  = (1 − 1/τ)·h*ₜ₋₁ + (1/τ)·W_f·[(W_pᵀ tanh h*ₜ₋₁) ⊙ (W_cᵀ cₜ₋₁)]
    xₜ  = W_outᵀ tanh hₜ
    εₜ  = xₜ − x*ₜ
    h*ₜ = hₜ − α_h·(1 − tanh² hₜ) ⊙ (W_out εₜ)        # tanh derivative: notebook, not paper eq. 5
    ε'ₜ = hₜ − h*ₜ
    cₜ  = cₜ₋₁ − α_c·W_c·[(W_fᵀ ε'ₜ) ⊙ (W_pᵀ tanh h*ₜ₋₁)]

At the first step of a trajectory (t = 0) there is no previous posterior: h₀ is the initial
hidden state itself (as in the authors' notebook), so the first prediction is W_outᵀ tanh h_init,
and the causes and the recurrent weights are not updated at that step.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np

from pcaif_model.pcrnn_parameters import PCRNNConfig, PCRNNWeights
from pcaif_model.validation import check_array, check_finite_scalar

__all__ = [
    "PCRNNState",
    "Prior",
    "Posterior",
    "PCRNN",
    "project_causes",
]


@dataclass
class PCRNNState:
    """What carries over from one step to the next: h*ₜ₋₁ (B, n), cₜ₋₁ (B, p) and the step index."""

    h: np.ndarray
    c: np.ndarray
    t: int = 0

    @property
    def batch(self) -> int:
        return int(self.h.shape[0])


@dataclass
class Prior:
    """Top-down pass of step t. ``tanh_h_prev``, ``a_prev`` are None at t = 0."""

    t: int
    h: np.ndarray  # hₜ (B, n)
    tanh_h: np.ndarray  # tanh hₜ
    x: np.ndarray  # xₜ = W_outᵀ tanh hₜ (B, k)
    c_prev: np.ndarray  # cₜ₋₁ (B, p)
    g_prev: np.ndarray  # W_cᵀ cₜ₋₁ (B, d), the cause gain of the factors
    tanh_h_prev: np.ndarray | None  # tanh h*ₜ₋₁ (B, n)
    a_prev: np.ndarray | None  # W_pᵀ tanh h*ₜ₋₁ (B, d)
    u_prev: np.ndarray | None = None  # (W_pᵀ tanh h*ₜ₋₁) ⊙ (W_cᵀ cₜ₋₁), the factors' input (B, d)


@dataclass
class Posterior:
    """Bottom-up pass of step t. ``eps`` is None when there was no target (free run)."""

    eps: np.ndarray | None  # εₜ (B, k)
    h: np.ndarray  # h*ₜ (B, n)
    eps_h: np.ndarray  # ε'ₜ = hₜ − h*ₜ (B, n)
    c: np.ndarray  # cₜ (B, p)


def project_causes(c: np.ndarray) -> np.ndarray:
    """Causes as a categorical belief: clip to [0, 1], renormalise each row to sum to 1.
    A row that clips to all zeros becomes uniform."""
    c = np.clip(c, 0.0, 1.0)
    s = c.sum(axis=-1, keepdims=True)
    uniform = np.full_like(c, 1.0 / c.shape[-1])
    return np.where(s > 0, c / np.where(s > 0, s, 1.0), uniform)


class PCRNN:
    """A PC-RNN: its config and weights, and the three operations of one step.

    The state is passed in and out (functional style), so one model object can run several
    independent batches, in-process or inside a ROS node. The weights are the only mutable part,
    changed by :mod:`pcaif_model.learning`.
    """

    def __init__(self, config: PCRNNConfig, weights: PCRNNWeights) -> None:
        weights.check(config)
        self.config = config
        self.weights = weights
        self._derived_cache: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        self._wc_cache: tuple[np.ndarray | None, np.ndarray | None, np.ndarray | None] = (None, None, None)

    def _derived(self, name: str) -> np.ndarray:
        """A contiguous matrix derived from one weight, recomputed only when that weight is
        replaced (weights are read-only and replaced, never edited): ``"w_f"`` gives W_fᵀ/τ (d, n),
        the recurrence; ``"w_out"`` gives W_outᵀ (k, n), the error's way back to the hidden state.
        The same products as with the transposed views, bit for bit, but cheaper for BLAS."""
        source = getattr(self.weights, name)
        cached = self._derived_cache.get(name)
        if cached is None or cached[0] is not source:
            derived = np.ascontiguousarray(source.T)
            if name == "w_f":
                derived = derived / self.config.tau
            derived.flags.writeable = False
            cached = self._derived_cache[name] = (source, derived)
        return cached[1]

    def _cause_gain(self, c: np.ndarray) -> np.ndarray:
        """W_cᵀ c (B, d), reused while neither the causes nor W_c change (α_c = 0)."""
        w_c = self.weights.w_c
        if self._wc_cache[0] is not c or self._wc_cache[1] is not w_c:
            self._wc_cache = (c, w_c, c @ w_c)
        return self._wc_cache[2]  # type: ignore[return-value]

    @property
    def dtype(self) -> np.dtype:
        """The precision every step computes in: that of the weights (float64 unless cast)."""
        return self.weights.w_out.dtype

    def astype(self, dtype: np.dtype | type) -> PCRNN:
        """A copy of this PC-RNN computing in ``dtype`` (np.float32 or np.float64). States,
        causes and targets given to it are cast to that precision."""
        if np.dtype(dtype) not in (np.dtype(np.float32), np.dtype(np.float64)):
            raise ValueError(f"a PC-RNN computes in float32 or float64, not {np.dtype(dtype)}")
        return PCRNN(self.config, self.weights.astype(dtype))

    @classmethod
    def random(cls, config: PCRNNConfig, seed: int | np.random.Generator = 0) -> PCRNN:
        rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
        return cls(config, PCRNNWeights.initialise(config, rng))

    # -- states -------------------------------------------------------------------------------
    def reset(self, causes: np.ndarray) -> PCRNNState:
        """The state before step 0: h_init for every row, causes c₋₁ given as (B, p)."""
        causes = check_array("causes", causes, (None, self.config.n_causes), self.dtype)
        batch = causes.shape[0]
        h = np.broadcast_to(self.weights.h_init, (batch, self.config.n_hidden)).copy()
        return PCRNNState(h=h, c=causes.copy(), t=0)

    def one_hot(self, labels: np.ndarray | list[int]) -> np.ndarray:
        """One-hot causes (B, p) for integer class indices in [0, p)."""
        labels = np.asarray(labels, dtype=int).reshape(-1)
        p = self.config.n_causes
        if labels.size and (labels.min() < 0 or labels.max() >= p):
            raise ValueError(f"cause index out of range [0, {p}): {labels.tolist()}")
        return cast(np.ndarray, np.eye(p, dtype=self.dtype)[labels])

    def uniform_causes(self, batch: int) -> np.ndarray:
        return np.full((batch, self.config.n_causes), 1.0 / self.config.n_causes, dtype=self.dtype)

    # -- one step -----------------------------------------------------------------------------
    def prior(self, state: PCRNNState) -> Prior:
        """Top-down prediction of step ``state.t``: hₜ from h*ₜ₋₁ and cₜ₋₁, then xₜ."""
        w = self.weights
        g_prev = self._cause_gain(state.c)
        if state.t == 0:
            h = state.h
            tanh_h_prev = a_prev = u_prev = None
        else:
            tanh_h_prev = np.tanh(state.h)
            a_prev = tanh_h_prev @ w.w_p
            u_prev = a_prev * g_prev
            h = u_prev @ self._derived("w_f")
            h += (1.0 - 1.0 / self.config.tau) * state.h
        tanh_h = np.tanh(h)
        return Prior(
            t=state.t,
            h=h,
            tanh_h=tanh_h,
            x=tanh_h @ w.w_out,
            c_prev=state.c,
            g_prev=g_prev,
            tanh_h_prev=tanh_h_prev,
            a_prev=a_prev,
            u_prev=u_prev,
        )

    def posterior(
        self,
        prior: Prior,
        target: np.ndarray | None,
        alpha_h: float,
        alpha_c: float = 0.0,
        project: bool = False,
    ) -> Posterior:
        """Bottom-up correction of step t towards ``target`` x*ₜ (B, k), with rates α_h, α_c.

        ``target=None`` is a free run: h*ₜ = hₜ, cₜ = cₜ₋₁ and no error. ``project`` clips and
        renormalises the causes after their update (inference as classification).
        """
        alpha_h = check_rate("alpha_h", alpha_h)
        alpha_c = check_rate("alpha_c", alpha_c)
        if target is None:
            return Posterior(eps=None, h=prior.h, eps_h=np.zeros_like(prior.h), c=prior.c_prev)
        target = check_array("target", target, prior.x.shape, prior.x.dtype)
        w = self.weights
        eps = prior.x - target
        if alpha_h:
            # ε'ₜ = α_h·(1 − tanh² hₜ) ⊙ (W_out εₜ), then h*ₜ = hₜ − ε'ₜ
            eps_h = eps @ self._derived("w_out")
            sech2 = prior.tanh_h * prior.tanh_h
            np.subtract(1.0, sech2, out=sech2)
            eps_h *= sech2
            eps_h *= alpha_h
            h_post = prior.h - eps_h
        else:
            h_post = prior.h
            eps_h = np.zeros_like(prior.h)
        c = prior.c_prev
        if alpha_c and prior.a_prev is not None:
            c = c - alpha_c * (((eps_h @ w.w_f) * prior.a_prev) @ w.w_c.T)
            if project:
                c = project_causes(c)
        return Posterior(eps=eps, h=h_post, eps_h=eps_h, c=c)

    @staticmethod
    def advance(prior: Prior, post: Posterior) -> PCRNNState:
        """The state that step t + 1 starts from: (h*ₜ, cₜ)."""
        return PCRNNState(h=post.h, c=post.c, t=prior.t + 1)


def check_rate(name: str, value: float) -> float:
    """A rate (α_h, α_c, α_m, λ): finite and ≥ 0."""
    value = check_finite_scalar(name, value)
    if value < 0:
        raise ValueError(f"{name} must be ≥ 0, got {value}")
    return value
