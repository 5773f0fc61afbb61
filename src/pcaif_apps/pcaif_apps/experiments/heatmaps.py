"""Fig. 2: the visual PC-RNN's free predictions for each letter, every predicted position drawn
as a Gaussian; the heatmap is their sum. Numbers: distance of each prediction to the training and
test letters."""

from __future__ import annotations

import time
from typing import Any, cast

import numpy as np

from pcaif_apps.experiments.context import Context
from pcaif_apps.experiments.distance import mean_distance
from pcaif_apps.experiments.figures import figure, save_figure
from pcaif_apps.training import predict_visual

SIGMA = 0.25  # width of each Gaussian, in data units (the letters span about 6)


def heatmap(traj: np.ndarray, xs: np.ndarray, ys: np.ndarray, sigma: float = SIGMA) -> np.ndarray:
    gx = np.exp(-((xs[None, :] - traj[:, 0:1]) ** 2) / (2 * sigma**2))  # (T, X)
    gy = np.exp(-((ys[None, :] - traj[:, 1:2]) ** 2) / (2 * sigma**2))  # (T, Y)
    return cast(np.ndarray, gy.T @ gx)  # (Y, X)


def run(ctx: Context) -> dict[str, Any]:
    started = time.perf_counter()
    visual, _, prov = ctx.models()
    split = ctx.split(visual.letters)
    p = len(visual.letters)
    steps = split.preprocessing.steps
    o_v = predict_visual(visual.model, np.arange(p), steps)
    labels = np.arange(p)
    lo = np.minimum(o_v.min(axis=(0, 1)), split.test.min(axis=(0, 1))) - 1.0
    hi = np.maximum(o_v.max(axis=(0, 1)), split.test.max(axis=(0, 1))) + 1.0
    xs, ys = np.linspace(lo[0], hi[0], 160), np.linspace(lo[1], hi[1], 160)
    fig, axes = figure(p, size=2.8)
    for i, c in enumerate(visual.letters):
        ax = axes[0, i]
        ax.imshow(heatmap(o_v[i], xs, ys), origin="lower", extent=(xs[0], xs[-1], ys[0], ys[-1]), cmap="inferno")
        ax.set_title(c)
        ax.set_xticks([])
        ax.set_yticks([])
    figures = [save_figure(fig, ctx.path("fig02_heatmaps.png"))]
    numbers = {
        "letters": list(visual.letters),
        "gaussian_sigma": SIGMA,
        "test_distance": mean_distance(o_v, labels, split),
        "train_distance": mean_distance(o_v, labels, split, which="train"),
        "visual_training_mse": visual.info.get("final_mse", prov.get("visual_final_mse")),
    }
    ctx.write_result("heatmaps", {"numbers": numbers, "figures": figures, "models": prov}, started)
    return numbers
