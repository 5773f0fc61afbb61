"""A leaky (continuous-time) RNN with hand-written backpropagation through time, in numpy.

Both baselines are built on it: the MTRNN (two time constants) and the RNN+FM (one time
constant, a class input, its motor output drawn through the arm). No autodiff library is used;
the gradients are checked against central finite differences in ``tests/test_baselines.py``.

Per row of the batch, with u₀ the initial internal state::

    uₜ = (1 − 1/τ) ⊙ uₜ₋₁ + (1/τ) ⊙ (tanh(uₜ₋₁)·W + c·U + b)        t = 1 … T−1
    yₜ = tanh(uₜ)[:r]·W_o + b_o                                    t = 0 … T−1

τ is a vector (one time constant per unit); the readout uses the first r units only (the fast
units of an MTRNN, all units of a plain RNN); c (B, q) is a constant input (one-hot class), or
absent (q = 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["LeakyRNN", "ForwardCache", "Adam"]


@dataclass
class ForwardCache:
    u: np.ndarray  # (B, T, n) internal states
    a: np.ndarray  # (B, T, n) tanh(u)
    y: np.ndarray  # (B, T, k) outputs
    c: np.ndarray | None  # (B, q) constant input


class LeakyRNN:
    """Parameters in ``self.params`` (a dict of arrays): W (n, n), U (q, n), b (n,), W_o (r, k), b_o (k,)."""

    NAMES = ("W", "U", "b", "W_o", "b_o")

    def __init__(self, tau: np.ndarray, n_read: int, n_out: int, n_in: int = 0,
                 rng: np.random.Generator | None = None, w_scale: float = 1.0, out_scale: float = 0.5) -> None:
        rng = rng or np.random.default_rng(0)
        self.tau = np.asarray(tau, dtype=np.float64).reshape(-1)
        if np.any(self.tau < 1):
            raise ValueError(f"time constants must be ≥ 1, got {self.tau}")
        n = self.tau.size
        if not 1 <= n_read <= n:
            raise ValueError(f"readout size {n_read} not in 1..{n}")
        self.n, self.r, self.k, self.q = n, int(n_read), int(n_out), int(n_in)
        self.params = {
            "W": rng.standard_normal((n, n)) * w_scale / np.sqrt(n),
            "U": rng.standard_normal((self.q, n)) * 1.0 if self.q else np.zeros((0, n)),
            "b": np.zeros(n),
            "W_o": rng.standard_normal((self.r, self.k)) * out_scale / np.sqrt(self.r),
            "b_o": np.zeros(self.k),
        }

    def forward(self, u0: np.ndarray, steps: int, c: np.ndarray | None = None) -> ForwardCache:
        p = self.params
        batch = u0.shape[0]
        leak = 1.0 - 1.0 / self.tau
        inv = 1.0 / self.tau
        drive = p["b"] + (c @ p["U"] if (self.q and c is not None) else 0.0)
        u = np.empty((batch, steps, self.n))
        a = np.empty_like(u)
        u[:, 0] = u0
        a[:, 0] = np.tanh(u0)
        for t in range(1, steps):
            u[:, t] = leak * u[:, t - 1] + inv * (a[:, t - 1] @ p["W"] + drive)
            a[:, t] = np.tanh(u[:, t])
        y = a[:, :, : self.r] @ p["W_o"] + p["b_o"]
        return ForwardCache(u=u, a=a, y=y, c=c)

    def backward(self, cache: ForwardCache, dy: np.ndarray) -> tuple[dict[str, np.ndarray], np.ndarray]:
        """Gradients of a loss with ∂loss/∂y = ``dy`` (B, T, k): parameter gradients and ∂loss/∂u₀."""
        p = self.params
        batch, steps, _ = dy.shape
        leak = 1.0 - 1.0 / self.tau
        inv = 1.0 / self.tau
        a = cache.a
        grads = {
            "W_o": np.einsum("btr,btk->rk", a[:, :, : self.r], dy),
            "b_o": dy.sum(axis=(0, 1)),
        }
        # ∂loss/∂a from the readout, then back through time
        da_out = np.zeros((batch, steps, self.n))
        da_out[:, :, : self.r] = dy @ p["W_o"].T
        dW = np.zeros_like(p["W"])
        ddrive = np.zeros((batch, self.n))
        du_next = np.zeros((batch, self.n))  # ∂loss/∂u_{t+1}
        wt = p["W"].T
        for t in range(steps - 1, -1, -1):
            da = da_out[:, t]
            if t < steps - 1:
                g = du_next * inv  # ∂loss/∂(pre-drive of step t+1)
                dW += a[:, t].T @ g
                ddrive += g
                da = da + g @ wt
                du = du_next * leak + da * (1.0 - a[:, t] ** 2)
            else:
                du = da * (1.0 - a[:, t] ** 2)
            du_next = du
        grads["W"] = dW
        grads["b"] = ddrive.sum(axis=0)
        if self.q and cache.c is not None:
            grads["U"] = cache.c.T @ ddrive
        else:
            grads["U"] = np.zeros_like(p["U"])
        return grads, du_next

    def n_parameters(self) -> int:
        return int(sum(v.size for v in self.params.values()))


class Adam:
    """Adam on a dict of arrays (in place)."""

    def __init__(self, params: dict[str, np.ndarray], lr: float = 1e-3, beta1: float = 0.9,
                 beta2: float = 0.999, eps: float = 1e-8, clip: float | None = None) -> None:
        self.params, self.lr, self.b1, self.b2, self.eps, self.clip = params, lr, beta1, beta2, eps, clip
        self.m = {k: np.zeros_like(v) for k, v in params.items()}
        self.v = {k: np.zeros_like(v) for k, v in params.items()}
        self.t = 0

    def step(self, grads: dict[str, np.ndarray]) -> None:
        self.t += 1
        if self.clip is not None:
            norm = np.sqrt(sum(float(np.sum(g * g)) for g in grads.values()))
            if norm > self.clip:
                grads = {k: g * (self.clip / norm) for k, g in grads.items()}
        for k, g in grads.items():
            if k not in self.params or self.params[k].size == 0:
                continue
            self.m[k] = self.b1 * self.m[k] + (1 - self.b1) * g
            self.v[k] = self.b2 * self.v[k] + (1 - self.b2) * g * g
            mh = self.m[k] / (1 - self.b1**self.t)
            vh = self.v[k] / (1 - self.b2**self.t)
            self.params[k] -= self.lr * mh / (np.sqrt(vh) + self.eps)
