"""A forward model the controller learns, and a change of body.

(a) Motor babbling: the arm executes smooth random commands, f̂ (:class:`LearnedForwardModel`)
    learns from the observed pen; its held-out error ‖f̂(m) − f(m)‖ against babbling steps.
(b) Writing with f̂ against writing with the analytic f: the letters' error (mean distance of
    what the arm drew to the test letters), with the control gains chosen on the training
    letters (:func:`control_gains`), without and with the perturbation (σ² = 0.6, t > 10); f̂
    frozen after babbling, and f̂ adapting online from the pen while it writes (its learning
    rate chosen on the training letters and on another body change, (6, 4, 2) → (5, 5, 2),
    than the one it is evaluated on, :func:`adaptation_rate`).
(c) A change of body between episodes: link lengths (6, 4, 2) → (7, 3, 2) (the pen at m = 0
    moves from (0, 0) to (1, −1)). Blocks of episodes (every letter ``reps`` times, one batch)
    are written before and after the change by three controllers: f̂ adapting online from the
    pen, the analytic f of the old body (no adaptation) and the analytic f of the new body (the
    oracle). The claims are read on the mean of the last ``tail`` blocks after the change.

Claims: (b) writing with f̂ is within 15 % of writing with f; (c) after the change the adapting
f̂ recovers to within 20 % of the oracle while the old-body controller stays ≥ 50 % worse.
"""

from __future__ import annotations

from dataclasses import asdict, replace
from typing import Any

import numpy as np

from pcaif_apps.experiments.context import Context
from pcaif_apps.experiments.distance import mean_distance
from pcaif_apps.experiments.figures import figure, save_figure
from pcaif_apps.experiments.gains import control_gains
from pcaif_model.arm import Arm
from pcaif_model.babbling import BabblingConfig, babble
from pcaif_model.controller import ActiveInferenceController
from pcaif_model.episode import (
    ArmSimulator,
    EpisodeRunner,
    PCRNNUnit,
    PerturbationConfig,
)
from pcaif_model.forward_model import (
    ForwardModel,
    ForwardModelConfig,
    LearnedForwardModel,
)
from pcaif_model.pcrnn import PCRNN
from pcaif_model.settings import EpisodeSettings

NEW_LINKS = (7.0, 3.0, 2.0)
TUNING_LINKS = (5.0, 5.0, 2.0)  # the body change the adaptation rate is chosen on: the pen at m = 0 moves to (−1, 1)
WRITING_SIGMA2 = (0.0, 0.6)
FORWARD = ForwardModelConfig(n_hidden=64, lr=0.05, seed=0)
QUICK_BABBLING = BabblingConfig(steps=6000, batch=32, eval_every=500, seed=0)
FULL_BABBLING = BabblingConfig(steps=40000, batch=32, eval_every=2000, seed=0)
WITHIN_WRITING = 0.15  # (b): f̂ within 15 % of f
WITHIN_ORACLE = 0.20  # (c): adapting within 20 % of the oracle
OLD_WORSE = 0.50  # (c): the old body's controller at least 50 % worse than the oracle
ADAPT_LR_GRID = (0.0005, 0.001, 0.002, 0.005, 0.01, 0.02, 0.03, 0.05)  # the online learning rate of f̂ while writing
TUNING_BLOCKS = 3


def write(visual: PCRNN, motor: PCRNN, model: ForwardModel, body: Arm, labels: np.ndarray,
          settings: EpisodeSettings, learner: LearnedForwardModel | None = None,
          episodes: list[int] | None = None) -> np.ndarray:
    """One batch of episodes with the controller's forward model ``model`` and the plant ``body``;
    ``learner`` (the same object as ``model``) adapts online from the pen. Returns the pen (B, T, 2)."""
    runner = EpisodeRunner(
        visual=PCRNNUnit(visual, alpha_h=settings.alpha_h_v),
        motor=PCRNNUnit(motor, alpha_h=settings.alpha_h_m),
        controller=ActiveInferenceController(model, settings.controller_config()),
        plant=ArmSimulator(body, settings.perturbation),
        forward_learner=learner,
    )
    tr = runner.run(visual.one_hot(labels), motor.one_hot(labels), settings.steps, episodes=episodes)
    return tr["pen"]


def _error(pen: np.ndarray, labels: np.ndarray, split: Any, which: str = "test") -> float:
    if not np.isfinite(pen).all():
        return float("inf")
    return float(mean_distance(pen, labels, split, which=which)["mean"])


def adaptation_rate(visual: PCRNN, motor: PCRNN, learned: LearnedForwardModel, new: Arm, labels: np.ndarray,
                    settings: EpisodeSettings, split: Any) -> dict[str, Any]:
    """The online learning rate of f̂ while writing, chosen on the *training* letters: the
    error of the last of ``TUNING_BLOCKS`` blocks written on the body ``new`` (the tuning body,
    not the evaluation's), adapting from the babbled f̂ (a diverging rate counts as infinite error)."""
    grid = []
    for lr in ADAPT_LR_GRID:
        model = learned.copy(lr=lr)
        err = float("inf")
        try:
            for _ in range(TUNING_BLOCKS):
                err = _error(write(visual, motor, model, new, labels, settings, model), labels, split, "train")
        except ValueError:  # diverged
            err = float("inf")
        grid.append({"lr": lr, "train_error": err})
    best = min(grid, key=lambda g: g["train_error"])
    return {"lr": best["lr"], "grid": grid, "tuning_links": list(new.config.link_lengths),
            "criterion": f"mean distance to the training letters of block {TUNING_BLOCKS} written on the tuning body "
                         f"{tuple(new.config.link_lengths)}, adapting from the babbled model"}


def run(ctx: Context) -> dict[str, Any]:
    setup = ctx.setup()
    visual, motor, split, old = setup.visual, setup.motor, setup.split, setup.arm
    if old.n_joints != len(NEW_LINKS):
        raise ValueError(f"the body experiment changes a 3-link arm; this motor model's arm has {old.n_joints} links")
    new = Arm(replace(old.config, link_lengths=NEW_LINKS))
    gains = control_gains(ctx)
    p = len(visual.letters)
    reps = ctx.size(2, 10)
    labels = np.repeat(np.arange(p), reps)
    base = EpisodeSettings(alpha_m=gains["alpha_m"], alpha_h_m=gains["alpha_h_m"])

    # (a) babbling
    bab_cfg = ctx.size(QUICK_BABBLING, FULL_BABBLING)
    learned = LearnedForwardModel(replace(FORWARD, n_joints=old.n_joints))
    ctx.log(f"body: babbling {bab_cfg.steps} steps × {bab_cfg.batch} streams")
    babbling = babble(learned, old, bab_cfg)
    ctx.log(f"body: f̂ held-out error {babbling['final_error']:.4f} after babbling")

    tuning_body = Arm(replace(old.config, link_lengths=TUNING_LINKS))
    tuning = adaptation_rate(visual.model, motor.model, learned, tuning_body, labels, base, split)
    adapt_lr = float(tuning["lr"])
    ctx.log(f"body: online learning rate of f̂ while writing {adapt_lr} (chosen on the training letters)")

    # (b) writing with f̂ vs f
    writing: dict[str, dict[str, float]] = {}
    for s2 in WRITING_SIGMA2:
        st = replace(base, perturbation=PerturbationConfig(sigma2=s2, t0=10, seed=0))
        row = {"analytic": _error(write(visual.model, motor.model, old, old, labels, st), labels, split)}
        frozen = learned.copy()
        row["learned_frozen"] = _error(write(visual.model, motor.model, frozen, old, labels, st), labels, split)
        adapting = learned.copy(lr=adapt_lr)
        row["learned_adapting"] = _error(write(visual.model, motor.model, adapting, old, labels, st, adapting),
                                         labels, split)
        row["ratio_frozen"] = row["learned_frozen"] / row["analytic"]
        row["ratio_adapting"] = row["learned_adapting"] / row["analytic"]
        writing[str(s2)] = row

    # (c) the body changes between episodes
    before, after, tail = ctx.size((2, 8, 3), (3, 20, 5))
    adapting = learned.copy(lr=adapt_lr)
    controllers: dict[str, tuple[ForwardModel, LearnedForwardModel | None]] = {
        "learned_adapting": (adapting, adapting), "analytic_old_body": (old, None), "analytic_new_body": (new, None)}
    blocks: dict[str, list[float]] = {k: [] for k in controllers}
    change_examples: dict[str, np.ndarray] = {}
    for b in range(before + after):
        body = old if b < before else new
        for name, (fmodel, learner) in controllers.items():
            # the oracle knows the body it writes with: the old one before the change
            model = old if name == "analytic_new_body" and b < before else fmodel
            episodes = list(range(b * len(labels), (b + 1) * len(labels)))
            pen = write(visual.model, motor.model, model, body, labels, base, learner, episodes)
            blocks[name].append(_error(pen, labels, split))
            if b == before + after - 1:
                change_examples[name] = pen[::reps]
        ctx.log(f"body: block {b + 1}/{before + after} ({'old' if b < before else 'new'} body): "
                + ", ".join(f"{k} {v[-1]:.3f}" for k, v in blocks.items()))
    last = {k: float(np.mean(v[-tail:])) for k, v in blocks.items()}
    first_after = {k: v[before] for k, v in blocks.items()}
    oracle = last["analytic_new_body"]
    claims = {
        "writing_within_15pct": {
            "measured": {s: w["ratio_adapting"] - 1.0 for s, w in writing.items()},
            "measured_frozen": {s: w["ratio_frozen"] - 1.0 for s, w in writing.items()},
            "holds": bool(all(w["ratio_adapting"] <= 1.0 + WITHIN_WRITING for w in writing.values())),
            "holds_frozen": bool(all(w["ratio_frozen"] <= 1.0 + WITHIN_WRITING for w in writing.values()))},
        "adaptation_within_20pct_of_oracle": {
            "measured": last["learned_adapting"] / oracle - 1.0,
            "holds": bool(last["learned_adapting"] <= (1.0 + WITHIN_ORACLE) * oracle)},
        "old_body_at_least_50pct_worse": {
            "measured": last["analytic_old_body"] / oracle - 1.0,
            "holds": bool(last["analytic_old_body"] >= (1.0 + OLD_WORSE) * oracle)},
    }

    # figure: babbling curve, writing bars, error over blocks, examples after the change
    fig, axes = figure(4, size=3.2)
    ax = axes[0, 0]
    ax.semilogy(babbling["curve"]["steps"], babbling["curve"]["error"], "o-", ms=3)
    ax.set_xlabel("babbling steps")
    ax.set_ylabel("held-out ‖f̂(m) − f(m)‖")
    ax.set_title("(a) motor babbling", fontsize=9)
    ax.grid(alpha=0.3)
    ax = axes[0, 1]
    keys = ("analytic", "learned_frozen", "learned_adapting")
    x = np.arange(len(WRITING_SIGMA2))
    for i, k in enumerate(keys):
        ax.bar(x + (i - 1) * 0.27, [writing[str(s)][k] for s in WRITING_SIGMA2], 0.27, label=k.replace("_", " "))
    ax.set_xticks(x, [f"σ² = {s}" for s in WRITING_SIGMA2])
    ax.set_ylabel("mean distance to test letters")
    ax.set_title("(b) writing with f̂ vs f", fontsize=9)
    ax.legend(fontsize=6)
    ax = axes[0, 2]
    for name, style in (("learned_adapting", "o-"), ("analytic_old_body", "s-"), ("analytic_new_body", "^-")):
        ax.plot(np.arange(1, before + after + 1), blocks[name], style, ms=3, label=name.replace("_", " "))
    ax.axvline(before + 0.5, color="red", lw=1, ls="--", label="links → (7, 3, 2)")
    ax.set_xlabel(f"block of episodes ({len(labels)} each)")
    ax.set_ylabel("mean distance to test letters")
    ax.set_title("(c) change of body", fontsize=9)
    ax.legend(fontsize=6)
    ax.grid(alpha=0.3)
    ax = axes[0, 3]
    for name, color in (("learned_adapting", "0.3"), ("analytic_old_body", "tab:blue"), ("analytic_new_body", "tab:green")):
        for i, tr in enumerate(change_examples[name]):
            ax.plot(tr[:, 0], tr[:, 1], color=color, lw=1, label=name.replace("_", " ") if i == 0 else None)
    ax.set_aspect("equal")
    ax.set_title("after the change (last block)", fontsize=9)
    ax.legend(fontsize=6)
    figures = [save_figure(fig, ctx.path("fig_body.png"))]

    numbers = {
        "forward_model": {"kind": "one-hidden-layer tanh MLP, analytic Jacobian, online SGD",
                          "config": asdict(learned.config), "adaptation": tuning},
        "babbling": babbling,
        "writing": {"sigma2": list(WRITING_SIGMA2), "episodes_per_letter": reps, "errors": writing},
        "body_change": {"old_links": list(old.config.link_lengths), "new_links": list(NEW_LINKS),
                        "blocks_before": before, "blocks_after": after, "episodes_per_block": len(labels),
                        "tail_blocks": tail, "errors": blocks, "last_blocks_mean": last,
                        "first_block_after": first_after},
        "claims": claims,
        "gains": {k: v for k, v in gains.items() if k != "grid"},
        "example_letters": list(visual.letters),
    }
    ctx.write_result("body", {"numbers": numbers, "figures": figures, "models": setup.provenance}, setup.started)
    return numbers
