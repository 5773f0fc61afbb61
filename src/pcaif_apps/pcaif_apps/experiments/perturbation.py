"""Fig. 8 and appendix fig. 13: noise N(0, σ²·I₃) added to the motor output for t > 10, with the
visual→motor control (gains chosen on the training letters) and without (the motor RNN runs
free, the noise still reaches the arm). Error: mean distance of what the arm drew to the test
letters. The notebook's gains (α_m = 1/24, α_hᵐ = 1e-4) are reported as a third curve.

The paper's text ("added to the motor output for all timesteps t > 10") and its caption ("at the
10th time step, we apply a random perturbation, represented in red") allow two readings; both
are run with the same gains and seeds:

- ``white`` (figs. 8 and 13, the core's :class:`PerturbationConfig`, as the node graph): a fresh
  draw at every step t > 10;
- ``offset`` (fig. 8b): one draw per episode, held as a constant offset for t > 10.

The evaluation episodes run through ``ctx.runner`` (in-process, or the node graph with a bag:
``pcaif graph experiment perturbation``); each (σ², gains, seed) is a run of the sweep
(:mod:`~pcaif_apps.experiments.sweep`, in this process unless the runner is the in-process one)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np

from pcaif_apps.experiments.context import Context
from pcaif_apps.experiments.distance import mean_distance
from pcaif_apps.experiments.figures import figure, save_figure
from pcaif_apps.experiments.gains import control_gains
from pcaif_apps.experiments.sweep import Run
from pcaif_model.arm import Arm
from pcaif_model.controller import NOTEBOOK_ALPHA_M
from pcaif_model.data import LetterSplit
from pcaif_model.episode import PerturbationConfig
from pcaif_model.pcrnn import PCRNN
from pcaif_model.settings import EpisodeBatchRunner, EpisodeSettings

SIGMA2 = (0.0, 0.2, 0.4, 0.6, 0.8, 1.0)
T0 = 10


def examples_grid(ax_rows: Any, values: Any, label_fmt: Callable[[Any], str], letters: Any, free: Any, ctrl: Any, goal: Any,
                  extra: Any = None) -> None:
    """Appendix grids: one row per value, one column per letter; blue uncontrolled, green the
    visual trajectory (goal), grey the corrected one."""
    for r, v in enumerate(values):
        for i, c in enumerate(letters):
            ax = ax_rows[r, i]
            ax.plot(goal[r][i, :, 0], goal[r][i, :, 1], color="tab:green", lw=1.2)
            ax.plot(free[r][i, :, 0], free[r][i, :, 1], color="tab:blue", lw=1.0)
            ax.plot(ctrl[r][i, :, 0], ctrl[r][i, :, 1], color="0.4", lw=1.2)
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
            if i == 0:
                ax.set_ylabel(label_fmt(v), fontsize=8)
            if r == 0:
                ax.set_title(c, fontsize=9)


def evaluate(runner: EpisodeBatchRunner, visual: PCRNN, motor: PCRNN, arm: Arm, labels: np.ndarray, split: LetterSplit,
             alpha_m: float, alpha_h_m: float, pcfg: PerturbationConfig, every: int) -> dict[str, Any]:
    """One (σ², gains, seed) run: white-noise and offset episodes through ``runner``, their errors
    to the test letters; with ``every`` > 0 also the examples (every ``every``-th episode)."""
    tr = runner.run(visual, motor, arm, labels, EpisodeSettings(alpha_m, alpha_h_m, perturbation=pcfg))
    d = mean_distance(tr["pen"], labels, split)
    otr = runner.run(visual, motor, arm, labels, EpisodeSettings(alpha_m, alpha_h_m, perturbation=replace(pcfg, kind="offset")))
    out: dict[str, Any] = {"mean": d["mean"], "per_letter": d["per_letter"],
                           "offset_mean": mean_distance(otr["pen"], labels, split)["mean"]}
    if every:
        out.update(pen=tr["pen"][::every], offset_pen=otr["pen"][::every], goal=tr["goal"][::every])
    return out


def run(ctx: Context) -> dict[str, Any]:
    setup = ctx.setup()
    visual, motor, split, arm = setup.visual, setup.motor, setup.split, setup.arm
    gains = control_gains(ctx)
    p = len(visual.letters)
    reps = ctx.size(4, 20)
    seeds = ctx.n_seeds(1, 3)
    labels = np.repeat(np.arange(p), reps)
    settings = {
        "controlled": (gains["alpha_m"], gains["alpha_h_m"]),
        "uncontrolled": (0.0, 0.0),
        "controlled_notebook_gains": (NOTEBOOK_ALPHA_M, 1e-4),
    }
    curves: dict[str, dict[str, list[Any]]] = {k: {"mean": [], "std_over_seeds": [], "per_letter": []} for k in settings}
    examples: dict[str, list[Any]] = {k: [] for k in settings}
    goal_ex = []
    offset_curves: dict[str, dict[str, list[Any]]] = {k: {"mean": [], "std_over_seeds": []} for k in settings}
    offset_examples: dict[str, list[Any]] = {k: [] for k in settings}
    runs = [Run(f"sigma2={s2:g} {name} seed={seed}", evaluate,
                (ctx.runner, visual.model, motor.model, arm, labels, split, am, ah,
                 PerturbationConfig(sigma2=s2, t0=T0, seed=seed), reps if seed == 0 else 0))
            for s2 in SIGMA2 for name, (am, ah) in settings.items() for seed in range(seeds)]
    results = iter(ctx.map("perturbation", runs, episodes=True))
    for _s2 in SIGMA2:
        for name in settings:
            res = [next(results) for _ in range(seeds)]
            errs, per, oerrs = [r["mean"] for r in res], [r["per_letter"] for r in res], [r["offset_mean"] for r in res]
            examples[name].append(res[0]["pen"])
            offset_examples[name].append(res[0]["offset_pen"])
            if name == "controlled":
                goal_ex.append(res[0]["goal"])
            curves[name]["mean"].append(float(np.mean(errs)))
            curves[name]["std_over_seeds"].append(float(np.std(errs)))
            curves[name]["per_letter"].append({c: float(np.mean([q[c] for q in per])) for c in per[0]})
            offset_curves[name]["mean"].append(float(np.mean(oerrs)))
            offset_curves[name]["std_over_seeds"].append(float(np.std(oerrs)))
    figures = []
    k06 = SIGMA2.index(0.6)
    for suffix, cv, ex in (("", curves, examples), ("b_offset", offset_curves, offset_examples)):
        # fig. 8: letters a and b at σ² = 0.6, and the error curve
        fig, axes = figure(3, size=3.0)
        for col, li in enumerate((0, 1)[: min(2, p)]):
            ax = axes[0, col]
            g = goal_ex[k06][li]
            ax.plot(g[:, 0], g[:, 1], "k--", lw=1, label="visual prediction")
            f = ex["uncontrolled"][k06][li]
            c = ex["controlled"][k06][li]
            ax.plot(f[:, 0], f[:, 1], color="tab:blue", lw=1, label="without control")
            ax.plot(c[:, 0], c[:, 1], color="0.35", lw=1.4, label="with control")
            ax.plot(f[T0:T0 + 2, 0], f[T0:T0 + 2, 1], color="red", lw=3, label="perturbation starts")
            ax.set_title(f"{visual.letters[li]}, σ² = 0.6 ({'offset' if suffix else 'white noise'})", fontsize=9)
            ax.set_aspect("equal")
            ax.legend(fontsize=6)
        ax = axes[0, 2]
        for name, style in (("uncontrolled", "o-"), ("controlled", "s-"), ("controlled_notebook_gains", "^:")):
            m = np.array(cv[name]["mean"])
            sd = np.array(cv[name]["std_over_seeds"])
            ax.plot(SIGMA2, m, style, label=name.replace("_", " "))
            ax.fill_between(SIGMA2, m - sd, m + sd, alpha=0.2)
        ax.set_xlabel("σ²ₚ")
        ax.set_ylabel("mean distance to test letters")
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
        figures.append(save_figure(fig, ctx.path(f"fig08{suffix}_perturbation.png")))
    # fig. 13: examples for every σ²
    fig, axes = figure(p, len(SIGMA2), size=1.6)
    examples_grid(axes, SIGMA2, lambda v: f"σ²={v:.1f}", visual.letters, examples["uncontrolled"],
                  examples["controlled"], goal_ex)
    figures.append(save_figure(fig, ctx.path("fig13_perturbation_examples.png"), dpi=65))
    ctrl = np.array(curves["controlled"]["mean"])
    free = np.array(curves["uncontrolled"]["mean"])
    numbers = {
        "sigma2": list(SIGMA2),
        "t0": T0,
        "episodes_per_letter": reps,
        "seeds": seeds,
        "gains": {k: v for k, v in gains.items() if k != "grid"},
        "gain_grid": gains["grid"],
        "curves": curves,
        "control_reduces_error": {str(s): bool(c < f) for s, c, f in zip(SIGMA2, ctrl, free)},
        "offset_curves": offset_curves,
        "offset_control_reduces_error": {str(s): bool(c < f) for s, c, f in zip(
            SIGMA2, offset_curves["controlled"]["mean"], offset_curves["uncontrolled"]["mean"])},
    }
    ctx.write_result("perturbation", {"numbers": numbers, "figures": figures, "models": setup.provenance}, setup.started)
    return numbers
