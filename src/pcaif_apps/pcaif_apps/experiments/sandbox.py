"""Fig. 4: the sandbox. A PC-RNN with a 2-D output stands for a motor space with direct
supervision, and the target m* is one fixed point.

(a) Random weights, control only: the posterior pulls the hidden state towards the target with
    gain α_h; the natural (α_h = 0) trajectory for reference.
(b) Learning with the local rules (α_h = 0.025 while learning, as the paper's caption): the
    natural trajectories after increasing numbers of iterations.
(c) After learning, a perturbation of the hidden state at step 20 (N(0, σ_h²) added to h*),
    without control and with control (α_h = 0.2).

Numbers: the final distance to the target (mean over the last 10 steps) for each case."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from pcaif_apps.experiments.context import Context
from pcaif_apps.experiments.figures import figure, save_figure
from pcaif_model.learning import LearningRates, LocalLearner
from pcaif_model.pcrnn import PCRNN, Posterior
from pcaif_model.pcrnn_parameters import PCRNNConfig

TARGET = np.array([0.8, -0.6])
STEPS = 60
ALPHAS = (0.0, 0.2, 1.0, 3.0, 10.0)
LEARN_ALPHA = 0.025
CONTROL_ALPHA = 0.2
PERTURB_STEP = 20
PERTURB_STD = 1.0


def trajectory(model: PCRNN, alpha_h: float, perturb: np.ndarray | None = None, learner: LocalLearner | None = None) -> np.ndarray:
    state = model.reset(np.ones((1, 1)))
    xs = []
    target = TARGET[None]
    for t in range(STEPS):
        prior = model.prior(state)
        xs.append(prior.x[0])
        post = model.posterior(prior, target, alpha_h)
        if learner is not None:
            learner.observe(prior, post)
        if perturb is not None and t == PERTURB_STEP:
            post = Posterior(eps=post.eps, h=post.h + perturb, eps_h=post.eps_h, c=post.c)
        state = model.advance(prior, post)
    if learner is not None:
        learner.finish()
    return np.array(xs)


def final_distance(xs: np.ndarray) -> float:
    return float(np.linalg.norm(xs[-10:] - TARGET, axis=-1).mean())


def run(ctx: Context) -> dict[str, Any]:
    started = time.perf_counter()
    cfg = PCRNNConfig(n_hidden=50, n_causes=1, n_out=2, tau=7.0)
    model = PCRNN.random(cfg, 0)
    controlled = {a: trajectory(model, a) for a in ALPHAS}
    iterations = ctx.size(300, 2000)
    snapshots = sorted({0, 10, 100, iterations // 2, iterations} if not ctx.quick else {0, 10, 100, iterations})
    learner = LocalLearner(model, LearningRates.uniform(0.1, 3.0), "episode")
    natural = {0: trajectory(model, 0.0)}
    for it in range(1, iterations + 1):
        trajectory(model, LEARN_ALPHA, learner=learner)
        if it in snapshots:
            natural[it] = trajectory(model, 0.0)
    rng = np.random.default_rng(1)
    kick = rng.standard_normal((1, cfg.n_hidden)) * PERTURB_STD
    pert_free = trajectory(model, 0.0, kick)
    pert_ctrl = trajectory(model, CONTROL_ALPHA, kick)
    fig, axes = figure(3, size=3.2)
    ax = axes[0, 0]
    ax.plot(controlled[0.0][:, 0], controlled[0.0][:, 1], "k--", lw=1, label="natural")
    for a in ALPHAS[1:]:
        ax.plot(controlled[a][:, 0], controlled[a][:, 1], lw=1.2, label=f"α_h={a}")
    ax.set_title("(a) control, random weights", fontsize=9)
    ax = axes[0, 1]
    for it, xs in natural.items():
        ax.plot(xs[:, 0], xs[:, 1], "k--" if it == 0 else "-", lw=1, label=f"{it} it.")
    ax.set_title(f"(b) natural, during learning (α_h={LEARN_ALPHA})", fontsize=9)
    ax = axes[0, 2]
    ax.plot(pert_free[:, 0], pert_free[:, 1], color="tab:blue", lw=1, label="without control")
    ax.plot(pert_ctrl[:, 0], pert_ctrl[:, 1], color="0.35", lw=1.2, label=f"with control (α_h={CONTROL_ALPHA})")
    ax.plot(pert_free[PERTURB_STEP:PERTURB_STEP + 2, 0], pert_free[PERTURB_STEP:PERTURB_STEP + 2, 1], color="red", lw=3,
            label="perturbation")
    ax.set_title("(c) perturbation of h at step 20", fontsize=9)
    for ax in axes[0]:
        ax.plot(*TARGET, "P", color="k", ms=9)
        ax.legend(fontsize=6)
        ax.grid(alpha=0.3)
    figures = [save_figure(fig, ctx.path("fig04_sandbox.png"))]
    numbers = {
        "target": TARGET.tolist(),
        "hidden": cfg.n_hidden,
        "controlled_final_distance": {str(a): final_distance(xs) for a, xs in controlled.items()},
        "learning_iterations": iterations,
        "natural_final_distance": {str(it): final_distance(xs) for it, xs in natural.items()},
        "perturbation": {"step": PERTURB_STEP, "std": PERTURB_STD,
                         "final_distance_without_control": final_distance(pert_free),
                         "final_distance_with_control": final_distance(pert_ctrl)},
    }
    ctx.write_result("sandbox", {"numbers": numbers, "figures": figures}, started)
    return numbers
