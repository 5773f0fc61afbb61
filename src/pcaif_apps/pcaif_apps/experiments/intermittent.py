"""Fig. 7: intermittent control. The controller corrects only where ‖e‖²/2 exceeds a threshold;
per threshold, the segments between two firings, the fraction of steps where control fired and
the error of the drawing (to the test letters, and to the visual prediction it tracks). Gains:
:func:`~pcaif_apps.experiments.gains.control_gains`; no perturbation. Each threshold is a run of
the sweep (:mod:`~pcaif_apps.experiments.sweep`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from pcaif_apps.experiments.context import Context
from pcaif_apps.experiments.distance import mean_distance
from pcaif_apps.experiments.figures import figure, save_figure
from pcaif_apps.experiments.gains import control_gains
from pcaif_apps.experiments.runner import run_architecture
from pcaif_apps.experiments.sweep import Run
from pcaif_model.arm import Arm
from pcaif_model.data import LetterSplit
from pcaif_model.pcrnn import PCRNN
from pcaif_model.settings import EpisodeSettings

THRESHOLDS = (3e-4, 1e-3, 3e-3, 1e-2, 3e-2)


def evaluate(visual: PCRNN, motor: PCRNN, arm: Arm, labels: np.ndarray, split: LetterSplit, alpha_m: float,
             alpha_h_m: float, threshold: float, letters: tuple[str, ...]) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """One threshold: how often control fired, the errors, and the trace (pen, goal, active)."""
    tr = run_architecture(visual, motor, arm, labels, EpisodeSettings(alpha_m, alpha_h_m, threshold=threshold))
    active = tr["active"]
    row = {
        "threshold": threshold,
        "fraction_controlled": float(active.mean()),
        "fraction_per_letter": {c: float(active[i].mean()) for i, c in enumerate(letters)},
        "test_error": mean_distance(tr["pen"], labels, split)["mean"],
        "tracking_error": float(np.linalg.norm(tr["pen"] - tr["goal"], axis=-1).mean()),
    }
    return row, {"pen": tr["pen"], "goal": tr["goal"], "active": active}


def run(ctx: Context) -> dict[str, Any]:
    setup = ctx.setup()
    visual, motor, split, arm = setup.visual, setup.motor, setup.split, setup.arm
    gains = control_gains(ctx)
    p = len(visual.letters)
    labels = setup.labels()
    runs = [Run(f"threshold={th:g}", evaluate, (visual.model, motor.model, arm, labels, split, gains["alpha_m"],
                                                 gains["alpha_h_m"], th, visual.letters))
            for th in (0.0,) + THRESHOLDS]
    done = ctx.map("intermittent", runs)
    rows = [row for row, _ in done]
    traces = [tr for _, tr in done]
    free = run_architecture(visual.model, motor.model, arm, labels, EpisodeSettings())
    free_row = {"test_error": mean_distance(free["pen"], labels, split)["mean"],
                "tracking_error": float(np.linalg.norm(free["pen"] - free["goal"], axis=-1).mean())}
    figures = []
    import matplotlib.cm as cm  # lazy: matplotlib only when a figure is drawn

    for li in range(min(p, 3)):
        fig, axes = figure(len(THRESHOLDS), size=2.6)
        for k, th in enumerate(THRESHOLDS):
            ax = axes[0, k]
            tr = traces[k + 1]
            pen, goal, act = tr["pen"][li], tr["goal"][li], tr["active"][li]
            ax.plot(goal[:, 0], goal[:, 1], "k--", lw=1)
            starts = [0] + [t for t in range(1, len(act)) if act[t]]
            bounds = starts + [len(act)]
            colors = cm.viridis(np.linspace(0, 1, max(len(starts), 2)))
            for j in range(len(starts)):
                a, b = bounds[j], min(bounds[j + 1] + 1, len(act))
                ax.plot(pen[a:b, 0], pen[a:b, 1], color=colors[j], lw=1.5)
            fired = np.flatnonzero(act)
            ax.plot(pen[fired, 0], pen[fired, 1], "+", color="tab:red", ms=5)
            ax.set_title(f"threshold {th:.0e}\n{rows[k + 1]['fraction_per_letter'][visual.letters[li]]:.0%} controlled",
                         fontsize=8)
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
        figures.append(save_figure(fig, ctx.path(f"fig07_intermittent_{visual.letters[li]}.png")))
    fig, axes = figure(2, size=3.0)
    ths = [r["threshold"] for r in rows[1:]]
    axes[0, 0].semilogx(ths, [r["fraction_controlled"] for r in rows[1:]], "o-")
    axes[0, 0].set_xlabel("threshold on ‖e‖²/2")
    axes[0, 0].set_ylabel("fraction of steps controlled")
    axes[0, 1].semilogx(ths, [r["test_error"] for r in rows[1:]], "o-", label="to test letters")
    axes[0, 1].semilogx(ths, [r["tracking_error"] for r in rows[1:]], "s-", label="to visual prediction")
    axes[0, 1].axhline(free_row["test_error"], color="C0", ls=":", label="free, to test")
    axes[0, 1].axhline(free_row["tracking_error"], color="C1", ls=":", label="free, to visual")
    axes[0, 1].set_xlabel("threshold on ‖e‖²/2")
    axes[0, 1].set_ylabel("mean distance")
    axes[0, 1].legend(fontsize=7)
    for ax in axes[0]:
        ax.grid(alpha=0.3)
    figures.append(save_figure(fig, ctx.path("fig07_intermittent_summary.png")))
    fr = [r["fraction_controlled"] for r in rows[1:]]
    numbers = {
        "thresholds": list(THRESHOLDS),
        "gains": {k: v for k, v in gains.items() if k != "grid"},
        "rows": rows,
        "free_running": free_row,
        "fraction_non_increasing": bool(all(a >= b for a, b in zip(fr, fr[1:]))),
    }
    ctx.write_result("intermittent", {"numbers": numbers, "figures": figures, "models": setup.provenance}, setup.started)
    return numbers
