"""MTRNN baseline (Mochizuki et al. 2013), trained as in appendix A of the paper.

Model: a leaky RNN (:mod:`pcaif_core.baselines.bptt`) with n/2 fast units (τ_f = 5) and n/2 slow
units (τ_s = 10), fully connected; the outputs, read from the fast units, are the motor command m
(3 joints) and the visual position o (2) together. Nothing else drives it: the trajectory it
generates is set by its initial internal state u₀ alone.

Training (appendix A):

1. Motor babbling, I₁ iterations: draw random initial states u₀, generate motor trajectories,
   perform them on the arm (exploration noise added, see below), collect the visual trajectories
   o = f(m), train the MTRNN by BPTT on the visuomotor pair (m, o) from the same u₀.
2. Imitation, I₂ iterations, for every target visual trajectory o*ₖ: infer u₀ₖ by BPTT (gradient
   steps on ‖ô(u₀) − o*ₖ‖², weights fixed, warm-started from the previous iteration's u₀ₖ),
   generate the motor trajectory from u₀ₖ, perform it, collect o = f(m), train the weights on
   (m, o) from u₀ₖ.

Choices the appendix leaves open, made here and recorded in ``MTRNNConfig``:

- the targets o*ₖ are the mean training trajectory of each letter (the loss against all 20
  training samples of a letter equals the loss against their mean, up to a constant);
- babbling explores: the performed command is the generated one plus a smooth random walk
  (σ_b per step), otherwise the motor targets equal the model's own outputs and babbling cannot
  widen its repertoire; babbling initial states are N(0, σ₀²);
- the p letters of one imitation iteration are processed as one batch (one weight update with the
  mean gradient) instead of p sequential updates;
- BPTT gradients are applied with Adam (weights: lr_w; initial states: lr_u0, K steps per
  iteration); the inference acts on the whole initial state (fast and slow units), starting
  from the best of ``init_pool`` random initial states (by the visual error of their prediction).

Evaluation: the drawn trajectory f(m) generated from the inferred u₀ₖ, against the test letters.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from typing import Optional

import numpy as np

from pcaif_core.arm import Arm
from pcaif_core.baselines.bptt import Adam, LeakyRNN

__all__ = ["MTRNNConfig", "MTRNN", "mtrnn_loss", "train_mtrnn"]


@dataclass(frozen=True)
class MTRNNConfig:
    n_hidden: int = 50  # n = n_f + n_s
    tau_fast: float = 5.0
    tau_slow: float = 10.0
    babbling_iterations: int = 3000  # I₁
    imitation_iterations: int = 2000  # I₂
    babbling_batch: int = 16
    babbling_init_std: float = 0.3  # σ₀
    babbling_noise: float = 0.05  # σ_b, per-step std of the exploration random walk
    inference_steps: int = 10  # K BPTT steps on u₀ per imitation iteration
    lr_weights: float = 3e-3
    lr_u0: float = 0.05
    motor_weight: float = 1.0  # weight of the motor part of the visuomotor loss
    recurrent_scale: float = 1.0  # W ~ N(0, g²/n) at initialisation
    init_pool: int = 256  # initial guess of each u₀ₖ: the best of this many babbling-like draws (0: u₀ = 0)
    clip: float = 10.0
    seed: int = 0


class MTRNN:
    """Two-timescale RNN emitting (m, o); ``n_joints`` motor outputs then 2 visual outputs."""

    def __init__(self, cfg: MTRNNConfig, n_joints: int = 3, rng: Optional[np.random.Generator] = None) -> None:
        if cfg.n_hidden < 2:
            raise ValueError("the MTRNN needs at least 2 units (fast and slow)")
        self.cfg = cfg
        self.n_joints = n_joints
        n_fast = cfg.n_hidden // 2
        n_slow = cfg.n_hidden - n_fast
        tau = np.concatenate([np.full(n_fast, cfg.tau_fast), np.full(n_slow, cfg.tau_slow)])
        self.rnn = LeakyRNN(tau, n_read=n_fast, n_out=n_joints + 2, rng=rng or np.random.default_rng(cfg.seed),
                             w_scale=cfg.recurrent_scale)

    @property
    def n(self) -> int:
        return self.rnn.n

    def generate(self, u0: np.ndarray, steps: int):
        cache = self.rnn.forward(u0, steps)
        return cache, cache.y[..., : self.n_joints], cache.y[..., self.n_joints :]


def mtrnn_loss(model: MTRNN, u0: np.ndarray, m_target: Optional[np.ndarray], o_target: np.ndarray,
               motor_weight: float = 1.0):
    """L = mean over rows and steps of ½·(w_m·‖m̂ − m*‖² + ‖ô − o*‖²); ``m_target`` None drops the
    motor term (inference of u₀ from a visual target). Returns (L, parameter grads, ∂L/∂u₀)."""
    batch, steps, _ = o_target.shape
    cache, m_hat, o_hat = model.generate(u0, steps)
    scale = 1.0 / (batch * steps)
    dy = np.zeros_like(cache.y)
    e_o = o_hat - o_target
    loss = 0.5 * np.sum(e_o**2)
    dy[..., model.n_joints :] = e_o
    if m_target is not None and motor_weight:
        e_m = m_hat - m_target
        loss += 0.5 * motor_weight * np.sum(e_m**2)
        dy[..., : model.n_joints] = motor_weight * e_m
    grads, du0 = model.rnn.backward(cache, dy * scale)
    return loss * scale, grads, du0


def _smooth_noise(rng: np.random.Generator, batch: int, steps: int, dim: int, std: float) -> np.ndarray:
    if std <= 0:
        return np.zeros((batch, steps, dim))
    return np.cumsum(rng.standard_normal((batch, steps, dim)) * std, axis=1)


def train_mtrnn(targets: np.ndarray, cfg: MTRNNConfig = MTRNNConfig(), arm: Optional[Arm] = None,
                progress=None) -> dict:
    """Train on target visual trajectories ``targets`` (p, T, 2). Returns a dict with the model,
    the inferred initial states u0 (p, n), the drawn trajectories f(m) (p, T, 2) and curves."""
    arm = arm or Arm()
    rng = np.random.default_rng(cfg.seed)
    model = MTRNN(cfg, arm.n_joints, rng)
    p, steps, _ = targets.shape
    opt = Adam(model.rnn.params, lr=cfg.lr_weights, clip=cfg.clip)
    t0 = time.perf_counter()

    def perform(m: np.ndarray) -> np.ndarray:
        return arm.forward(m.reshape(-1, arm.n_joints)).reshape(m.shape[0], m.shape[1], 2)

    babble_curve = []
    for it in range(cfg.babbling_iterations):
        u0 = rng.standard_normal((cfg.babbling_batch, model.n)) * cfg.babbling_init_std
        _, m_gen, _ = model.generate(u0, steps)
        m_exec = m_gen + _smooth_noise(rng, cfg.babbling_batch, steps, arm.n_joints, cfg.babbling_noise)
        o = perform(m_exec)
        loss, grads, _ = mtrnn_loss(model, u0, m_exec, o, cfg.motor_weight)
        opt.step(grads)
        if it % 100 == 0 or it + 1 == cfg.babbling_iterations:
            babble_curve.append((it, float(loss)))
        if progress:
            progress(1)
    u0 = np.zeros((p, model.n))
    if cfg.init_pool:
        pool = rng.standard_normal((cfg.init_pool, model.n)) * cfg.babbling_init_std
        _, _, o_pool = model.generate(pool, steps)
        cost = np.linalg.norm(o_pool[:, None] - targets[None], axis=-1).mean(axis=-1)  # (pool, p)
        u0 = pool[cost.argmin(axis=0)].copy()
    u_opt = Adam({"u0": u0}, lr=cfg.lr_u0)
    imit_curve = []
    for it in range(cfg.imitation_iterations):
        for _ in range(cfg.inference_steps):
            _, _, du0 = mtrnn_loss(model, u0, None, targets)
            u_opt.step({"u0": du0})
        _, m_gen, o_hat = model.generate(u0, steps)
        o = perform(m_gen)
        loss, grads, _ = mtrnn_loss(model, u0, m_gen, o, cfg.motor_weight)
        opt.step(grads)
        if it % 50 == 0 or it + 1 == cfg.imitation_iterations:
            drawn_err = float(np.linalg.norm(o - targets, axis=-1).mean())
            imit_curve.append((it, float(loss), drawn_err))
        if progress:
            progress(1)
    # final inference with the final weights, then the drawing
    for _ in range(cfg.inference_steps):
        _, _, du0 = mtrnn_loss(model, u0, None, targets)
        u_opt.step({"u0": du0})
    _, m_gen, o_hat = model.generate(u0, steps)
    drawn = perform(m_gen)
    if not np.isfinite(drawn).all():
        raise FloatingPointError("MTRNN training diverged")
    return {
        "model": model,
        "u0": u0.copy(),
        "m": m_gen,
        "drawn": drawn,
        "o_hat": o_hat,
        "seconds": time.perf_counter() - t0,
        "parameters": model.rnn.n_parameters(),
        "babbling_curve": babble_curve,
        "imitation_curve": imit_curve,
        "config": asdict(cfg),
    }
