"""Fig. 12 and appendix fig. 16: the visual RNN's W_out, W_p, W_f, W_c are multiplied entry-wise
by N(1, σᵢ²) noise; its prediction is corrected by the motor RNN through the motor→visual pathway
(the visual PC-RNN's posterior takes f(m) as target with gain α_hᵛ, chosen on the training
letters by :func:`~pcaif_apps.experiments.gains.correction_gain`; no visual→motor control, α_m = 0, the motor RNN runs
free). Error: mean distance of the visual prediction oᵛ to the test letters, with and without
correction; the motor RNN's own drawing is reported as the reference the correction pulls to.

The evaluation episodes run through ``ctx.runner`` (in-process, or the node graph with a bag:
``pcaif graph experiment impairment``); each impaired model is a run of the sweep
(:mod:`~pcaif_apps.experiments.sweep`, in this process unless the runner is the in-process one)."""

from __future__ import annotations

from typing import Any

import numpy as np

from pcaif_apps.experiments.context import Context
from pcaif_apps.experiments.distance import mean_distance
from pcaif_apps.experiments.figures import figure, save_figure
from pcaif_apps.experiments.gains import correction_gain, impair
from pcaif_apps.experiments.perturbation import examples_grid
from pcaif_apps.experiments.sweep import Run
from pcaif_model.arm import Arm
from pcaif_model.data import LetterSplit
from pcaif_model.pcrnn import PCRNN
from pcaif_model.settings import EpisodeBatchRunner, EpisodeSettings

SIGMA_I2 = (0.0, 0.02, 0.04, 0.06, 0.08, 0.1)
QUICK_SIGMA_I2 = (0.0, 0.04, 0.1)  # --quick: none, the smallest the claim is made at, the largest


def evaluate(runner: EpisodeBatchRunner, visual: PCRNN, motor: PCRNN, arm: Arm, labels: np.ndarray, split: LetterSplit,
             sigma2: float, k: int, alpha_h_v: float) -> dict[str, Any]:
    """Impaired model ``k`` of σᵢ² (its own seed), corrected (α_hᵛ) and not, through ``runner``:
    the errors of the visual prediction to the test letters, the predictions, the motor output."""
    vm = impair(visual, sigma2, np.random.default_rng([k, int(round(sigma2 * 1000))]))
    out: dict[str, Any] = {}
    for name, ah in (("corrected", alpha_h_v), ("uncorrected", 0.0)):
        tr = runner.run(vm, motor, arm, labels, EpisodeSettings(alpha_h_v=ah))
        ov = tr["o_v"]
        out[name] = mean_distance(ov, labels, split)["mean"] if np.isfinite(ov).all() else float("inf")
        out[f"{name}_o_v"] = ov
        if name == "corrected":
            out["o_m"] = tr["o_m"]
    return out


def run(ctx: Context) -> dict[str, Any]:
    setup = ctx.setup()
    visual, motor, split, arm = setup.visual, setup.motor, setup.split, setup.arm
    gain = correction_gain(ctx)
    p = len(visual.letters)
    labels = setup.labels()
    reps = ctx.n_seeds(3, 20)  # impaired models per σᵢ²
    sigmas = ctx.size(QUICK_SIGMA_I2, SIGMA_I2)
    curves: dict[str, list[Any]] = {"corrected": [], "uncorrected": []}
    spread: dict[str, list[Any]] = {"corrected": [], "uncorrected": []}
    ex: dict[str, list[Any]] = {"corrected": [], "uncorrected": [], "motor": []}
    motor_err = None
    runs = [Run(f"sigma_i2={s2:g} model={k}", evaluate, (ctx.runner, visual.model, motor.model, arm, labels, split, s2, k,
                                                         gain["alpha_h_v"]))
            for s2 in sigmas for k in range(reps if s2 > 0 else 1)]
    results = iter(ctx.map("impairment", runs, episodes=True))
    for s2 in sigmas:
        res = [next(results) for _ in range(reps if s2 > 0 else 1)]
        for name in curves:
            errs = [r[name] for r in res]
            curves[name].append(float(np.mean(errs)))
            spread[name].append(float(np.std(errs)))
            ex[name].append(res[0][f"{name}_o_v"])
        ex["motor"].append(res[0]["o_m"])
        if motor_err is None:
            motor_err = mean_distance(res[0]["o_m"], labels, split)["mean"]
    figures = []
    k01 = sigmas.index(0.1)
    fig, axes = figure(3, size=3.0)
    for col, li in enumerate(range(min(2, p))):
        ax = axes[0, col]
        m, u, c = ex["motor"][k01][li], ex["uncorrected"][k01][li], ex["corrected"][k01][li]
        ax.plot(m[:, 0], m[:, 1], color="tab:blue", lw=1, label="motor RNN through f")
        ax.plot(u[:, 0], u[:, 1], color="tab:green", lw=1, label="impaired visual, uncorrected")
        ax.plot(c[:, 0], c[:, 1], color="0.35", lw=1.4, label="impaired visual, corrected")
        ax.set_title(f"{visual.letters[li]}, σᵢ² = 0.1")
        ax.set_aspect("equal")
        ax.legend(fontsize=6)
    ax = axes[0, 2]
    for name, style in (("uncorrected", "o-"), ("corrected", "s-")):
        m, sd = np.array(curves[name]), np.array(spread[name])
        ax.plot(sigmas, m, style, label=f"{name}")
        ax.fill_between(sigmas, m - sd, m + sd, alpha=0.2)
    ax.axhline(motor_err, color="tab:blue", ls=":", label="motor RNN drawing")
    ax.set_xlabel("σᵢ²")
    ax.set_ylabel("mean distance to test letters")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    figures.append(save_figure(fig, ctx.path("fig12_impairment.png")))
    fig, axes = figure(p, len(sigmas), size=1.6)
    examples_grid(axes, sigmas, lambda v: f"σᵢ²={v:.2f}", visual.letters, ex["motor"], ex["corrected"],
                  ex["uncorrected"])
    figures.append(save_figure(fig, ctx.path("fig16_impairment_examples.png"), dpi=65))
    numbers = {
        "sigma_i2": list(sigmas),
        "impaired_models_per_sigma": reps,
        "gain": {k: v for k, v in gain.items() if k != "grid"},
        "gain_grid": gain["grid"],
        "curves": curves,
        "std_over_models": spread,
        "motor_drawing_error": motor_err,
        "correction_reduces_error": {str(s): bool(c < u) for s, c, u in zip(sigmas, curves["corrected"], curves["uncorrected"])},
    }
    ctx.write_result("impairment", {"numbers": numbers, "figures": figures, "models": setup.provenance}, setup.started)
    return numbers
