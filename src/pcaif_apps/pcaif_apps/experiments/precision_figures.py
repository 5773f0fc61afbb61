"""The precision experiment's figures (:mod:`~pcaif_apps.experiments.precision`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from pcaif_apps.experiments.context import Context
from pcaif_apps.experiments.figures import figure, save_figure

__all__ = ["draw"]


def draw(ctx: Context, values: dict[str, tuple[float, ...]], errors: dict[str, dict[str, list[float]]],
         mean_errors: dict[str, dict[str, float]], series: dict[str, dict[str, Any]], conditions: dict[str, str],
         settings: tuple[str, ...], fixed: tuple[str, ...], within_best: float) -> list[str]:
    """precision_over_time.png (precisions and trust at the largest σ of each condition) and
    precision_errors.png (errors against σ, the means, the means over the best fixed setting)."""
    out = []
    fig, axes = figure(len(series), 2, size=3.0)
    for col, (c, ser) in enumerate(series.items()):
        prec = np.concatenate(ser["precision"])  # (B, T, 6)
        trust = np.concatenate(ser["trust"])
        t = np.arange(prec.shape[1])
        ax = axes[0, col]
        for k, (label, color, ls) in enumerate((("sensory e", "0.3", ":"), ("visual", "tab:green", "-"),
                                                ("motor", "tab:blue", "-"))):
            pooled = 1.0 / (1.0 / prec[:, :, 2 * k:2 * k + 2]).mean(axis=2)  # 1 / mean Σ
            ax.plot(t, np.median(pooled, axis=0), color=color, ls=ls, label=f"Π̄ {label} (median)")
        ax.set_yscale("log")
        ax.set_title({"impaired": f"impaired, σᵢ² = {values[c][-1]}", "perturbed": f"perturbed, σ² = {values[c][-1]}"}
                     .get(c, c) + ", precision-weighted", fontsize=8)
        ax.set_xlabel("t")
        ax.legend(fontsize=6)
        ax = axes[1, col]
        ax.plot(t, trust[:, :, 0].mean(axis=0), color="tab:green", label="w_v (visual→motor)")
        ax.plot(t, trust[:, :, 1].mean(axis=0), color="tab:blue", label="w_m (motor→visual)")
        ax.set_ylim(0, 1)
        ax.set_xlabel("t")
        ax.legend(fontsize=6)
    out.append(save_figure(fig, ctx.path("precision_over_time.png")))
    fig, axes = figure(len(conditions) + 1, size=3.0)
    styles = {"neither": "x:", "visual_to_motor": "o-", "motor_to_visual": "s-", "both_fixed": "^--", "precision": "D-"}
    for col, c in enumerate(("impaired", "perturbed")):
        ax = axes[0, col]
        for n in settings:
            ax.plot(values[c], errors[c][n], styles[n], label=n.replace("_", " "), lw=2 if n == "precision" else 1)
        ax.set_xlabel("σᵢ²" if c == "impaired" else "σ²")
        ax.set_ylabel(f"mean distance to test letters ({conditions[c]})")
        ax.set_title(c, fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6)
    ax = axes[0, 2]
    x = np.arange(len(conditions))
    width = 0.8 / len(settings)
    for k, n in enumerate(settings):
        ax.bar(x + (k - 2) * width, [mean_errors[c][n] for c in conditions], width, label=n.replace("_", " "))
    ax.set_xticks(x)
    ax.set_xticklabels(list(conditions))
    ax.set_ylabel("mean over the condition's grid")
    ax.legend(fontsize=6)
    ax = axes[0, 3]
    for k, n in enumerate(settings):
        ax.bar(x + (k - 2) * width, [mean_errors[c][n] / min(mean_errors[c][f] for f in fixed) for c in conditions], width,
               label=n.replace("_", " "))
    ax.axhline(1.0 + within_best, color="k", ls=":", lw=1, label="best fixed + 10 %")
    ax.set_xticks(x)
    ax.set_xticklabels(list(conditions))
    ax.set_ylabel("error / best fixed-gain error")
    ax.legend(fontsize=6)
    out.append(save_figure(fig, ctx.path("precision_errors.png")))
    return out
