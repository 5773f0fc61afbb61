"""Fig. 5: the motor RNN, free-running after training, drawn through the arm, with the visual
prediction it was trained on and a few arm postures. Numbers: tracking distance (drawing to
visual prediction), test distance (drawing to test letters), visual prediction to test."""

from __future__ import annotations

from typing import Any

import numpy as np

from pcaif_apps.experiments.context import Context
from pcaif_apps.experiments.figures import figure, save_figure
from pcaif_apps.plots import draw_arm
from pcaif_apps.training import free_run_motor, motor_distances, predict_visual


def run(ctx: Context) -> dict[str, Any]:
    setup = ctx.setup()
    visual, motor, split, arm = setup.visual, setup.motor, setup.split, setup.arm
    p = len(visual.letters)
    steps = split.preprocessing.steps
    o_v = predict_visual(visual.model, np.arange(p), steps)
    m, drawn = free_run_motor(motor.model, np.arange(p), steps, arm)
    fig, axes = figure(p, size=3.0)
    picks = np.linspace(0, steps - 1, 5).astype(int)
    for i, c in enumerate(visual.letters):
        ax = axes[0, i]
        for pts in arm.link_points(m[i, picks]):
            draw_arm(ax, pts, alpha=0.35)
        ax.plot(o_v[i, :, 0], o_v[i, :, 1], "k--", lw=1.2, label="visual prediction")
        ax.plot(drawn[i, :, 0], drawn[i, :, 1], color="tab:red", lw=1.8, label="motor RNN through f")
        ax.set_title(c)
        ax.set_aspect("equal")
    axes[0, 0].legend(fontsize=6)
    figures = [save_figure(fig, ctx.path("fig05_motor.png"))]
    numbers = motor_distances(drawn, o_v, split)
    ctx.write_result("motor", {"numbers": numbers, "figures": figures, "models": setup.provenance}, setup.started)
    return numbers
