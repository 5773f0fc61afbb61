"""Fig. 3: hidden-cause inference. Test trajectories are presented 5 times to a trained visual
PC-RNN whose causes start uniform (1/p) and are clipped to [0, 1] and renormalised after every
update; the hidden state restarts from h_init at each presentation, the causes carry over. The
rates (α_h, α_c) are chosen on the *training* split (accuracy, ties broken by the mean inferred
probability of the true letter); accuracy is then measured on the whole test split. Besides the
3-letter model, visual models are trained here on 4 letters (the paper's figure) and more."""

from __future__ import annotations

import time
from dataclasses import asdict
from typing import Any, cast

import numpy as np

from pcaif_apps.experiments.cache import CACHE
from pcaif_apps.experiments.context import FULL_VISUAL, QUICK_VISUAL, Context
from pcaif_apps.experiments.figures import figure, save_figure
from pcaif_apps.experiments.runner import free_causes_run
from pcaif_apps.training import train_visual
from pcaif_model.cause_inference import classify, infer_causes, select_inference_rates
from pcaif_model.data import LetterSplit
from pcaif_model.pcrnn import PCRNN

ALPHA_H = (0.001, 0.01, 0.1, 0.3, 1.0)
ALPHA_C = (0.01, 0.1, 1.0, 10.0)
PRESENTATIONS = 5


def choose_rates(model: PCRNN, split: LetterSplit) -> dict[str, Any]:
    """(α_h, α_c) by :func:`pcaif_model.cause_inference.select_inference_rates` on the training split."""
    sel = select_inference_rates(model, split.train, split.train_labels, PRESENTATIONS,
                                 grid={"alpha_h": ALPHA_H, "alpha_c": ALPHA_C})
    grid = [{"alpha_h": g["alpha_h"], "alpha_c": g["alpha_c"], "train_accuracy": g["accuracy"],
             "train_true_prob": g["belief"]} for g in sel["grid"]]
    return {"alpha_h": sel["alpha_h"], "alpha_c": sel["alpha_c"], "grid": grid}


def visual_model_for(ctx: Context, letters: tuple[str, ...]) -> tuple[PCRNN, dict[str, Any]]:
    visual3, _, prov = ctx.models()
    if tuple(letters) == tuple(visual3.letters):
        return visual3.model, {"source": prov["visual"]}
    cfg = QUICK_VISUAL if ctx.quick else FULL_VISUAL
    key = ("visual_for", ctx.quick, ctx.data, tuple(letters))
    if key not in CACHE:
        t0 = time.perf_counter()
        mf, met = train_visual(ctx.split(letters), cfg, progress=ctx.progress)
        CACHE[key] = (mf.model, {"source": "trained here", "training": asdict(cfg), "final_mse": met["final_mse"],
                                  "training_seconds": time.perf_counter() - t0})
    return cast(tuple[PCRNN, dict[str, Any]], CACHE[key])


def run(ctx: Context) -> dict[str, Any]:
    started = time.perf_counter()
    ds = ctx.dataset()
    alphabet = ds.alphabet
    sizes = ctx.size((3, 4), (3, 4, 8))
    results = []
    figures = []
    for size in sizes:
        letters = tuple(alphabet[:size])
        split = ctx.split(letters)
        model, src = visual_model_for(ctx, letters)
        rates = choose_rates(model, split)
        hist = infer_causes(model, split.test, rates["alpha_h"], rates["alpha_c"], PRESENTATIONS)
        res = classify(hist, split.test_labels, size)
        results.append({"letters": "".join(letters), "model": src, "rates": rates, "test_trajectories": int(len(split.test)),
                        **res})
        # figure: the first test sample of a and of b
        steps = split.test.shape[1]
        fig, axes = figure(4, size=2.8)
        for col, li in enumerate((0, 1)):
            b = int(np.flatnonzero(split.test_labels == li)[0])
            ax = axes[0, 2 * col]
            ax.plot(split.test[b, :, 0], split.test[b, :, 1], "k", lw=2, label="target")
            for k, color in ((1, "tab:red"), (3, "tab:orange"), (5, "tab:green")):
                pred = free_causes_run(model, hist[k - 1, b:b + 1, -1], steps)[0]
                ax.plot(pred[:, 0], pred[:, 1], color=color, lw=1, label=f"after {k}")
            ax.set_aspect("equal")
            ax.set_title(f"test {letters[li]}")
            ax.legend(fontsize=6)
            ax = axes[0, 2 * col + 1]
            causes = hist[:, b].reshape(-1, size)
            for j in range(size):
                ax.plot(np.arange(len(causes)) / steps, causes[:, j], lw=1.2, label=letters[j])
            ax.set_xlabel("presentations")
            ax.set_ylabel("hidden causes")
            ax.set_ylim(-0.02, 1.02)
            ax.legend(fontsize=6, ncol=2)
        figures.append(save_figure(fig, ctx.path(f"fig03_inference_{size}letters.png")))
    numbers = {"presentations": PRESENTATIONS, "rate_grid": {"alpha_h": list(ALPHA_H), "alpha_c": list(ALPHA_C)},
               "selection": "highest training-split accuracy, ties broken by mean true-letter probability",
               "results": results}
    ctx.write_result("inference", {"numbers": numbers, "figures": figures}, started)
    return numbers
