"""RNN+FM baseline: an RNN generating motor commands, drawn through the same forward model f (the
arm), trained by BPTT through f on the visual error.

Model: a leaky RNN (:mod:`pcaif_apps.baselines.bptt`), τ = 7 like the PC-RNNs, n units, a
shared learnable initial state (as the PC-RNNs' h_init) and the one-hot letter as a constant
input (as their hidden causes); motor output m̂ₜ (3 joints), drawing f(m̂ₜ).

Loss: L = mean over letters and steps of ½‖f(m̂ₜ) − o*ₜ‖², o* the mean training trajectory of
each letter (equal, up to a constant, to the loss against all its training samples). Its
gradient goes back through the Jacobian of f and through time; Adam applies it.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from pcaif_apps.baselines.bptt import Adam, ForwardCache, LeakyRNN
from pcaif_model.arm import Arm

__all__ = ["RNNFMConfig", "RNNFM", "rnn_fm_loss", "train_rnn_fm"]


@dataclass(frozen=True)
class RNNFMConfig:
    n_hidden: int = 50
    tau: float = 7.0
    iterations: int = 5000
    lr: float = 3e-3
    clip: float = 10.0
    seed: int = 0


class RNNFM:
    def __init__(self, cfg: RNNFMConfig, n_classes: int, n_joints: int = 3,
                 rng: np.random.Generator | None = None) -> None:
        rng = rng or np.random.default_rng(cfg.seed)
        self.cfg = cfg
        self.n_classes = n_classes
        self.rnn = LeakyRNN(np.full(cfg.n_hidden, cfg.tau), n_read=cfg.n_hidden, n_out=n_joints,
                            n_in=n_classes, rng=rng)
        self.rnn.params["u0"] = rng.standard_normal(cfg.n_hidden) * 0.5

    def generate(self, labels: np.ndarray, steps: int) -> ForwardCache:
        c = np.eye(self.n_classes)[np.asarray(labels, dtype=int)]
        u0 = np.broadcast_to(self.rnn.params["u0"], (c.shape[0], self.rnn.n)).copy()
        return self.rnn.forward(u0, steps, c)


def rnn_fm_loss(model: RNNFM, labels: np.ndarray, targets: np.ndarray, arm: Arm
                ) -> tuple[float, dict[str, np.ndarray], np.ndarray]:
    """(L, gradients of every parameter including u0, drawn trajectories (B, T, 2))."""
    batch, steps, _ = targets.shape
    cache = model.generate(labels, steps)
    m = cache.y
    pos, jac = arm.forward_and_jacobian(m.reshape(-1, m.shape[-1]))
    drawn = pos.reshape(batch, steps, 2)
    err = drawn - targets
    scale = 1.0 / (batch * steps)
    loss = 0.5 * np.sum(err**2) * scale
    dm = np.einsum("nij,ni->nj", jac, err.reshape(-1, 2)).reshape(m.shape) * scale
    grads, du0 = model.rnn.backward(cache, dm)
    grads["u0"] = du0.sum(axis=0)
    return loss, grads, drawn


def train_rnn_fm(targets: np.ndarray, cfg: RNNFMConfig = RNNFMConfig(), arm: Arm | None = None,
                 progress: Callable[[int], object] | None = None) -> dict[str, Any]:
    """Train on target visual trajectories ``targets`` (p, T, 2), one per letter."""
    arm = arm or Arm()
    p = targets.shape[0]
    model = RNNFM(cfg, p, arm.n_joints)
    opt = Adam(model.rnn.params, lr=cfg.lr, clip=cfg.clip)
    labels = np.arange(p)
    curve = []
    t0 = time.perf_counter()
    for it in range(cfg.iterations):
        loss, grads, _ = rnn_fm_loss(model, labels, targets, arm)
        opt.step(grads)
        if it % 100 == 0 or it + 1 == cfg.iterations:
            curve.append((it, float(loss)))
        if progress:
            progress(1)
    loss, _, drawn = rnn_fm_loss(model, labels, targets, arm)
    if not np.isfinite(drawn).all():
        raise FloatingPointError("RNN+FM training diverged")
    return {
        "model": model,
        "drawn": drawn,
        "final_loss": float(loss),
        "seconds": time.perf_counter() - t0,
        "parameters": int(sum(v.size for v in model.rnn.params.values())),
        "curve": curve,
        "config": asdict(cfg),
    }
