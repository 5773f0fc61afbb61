"""Figs. 9 and 10, appendix figs. 14 and 15: the visual prediction is scaled by s or rotated by θ
about the letters' start before it reaches the controller; the motor RNN, controlled with the
gains chosen on the training letters (:func:`~pcaif_apps.experiments.gains.control_gains`), has to draw the transformed
letter. Error: mean distance of the arm's drawing to the test letters transformed the same way,
with control and without (the motor RNN's free drawing). Each (value, control) is a run of the
sweep (:mod:`~pcaif_apps.experiments.sweep`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from pcaif_apps.experiments.context import Context
from pcaif_apps.experiments.distance import mean_distance
from pcaif_apps.experiments.figures import figure, save_figure
from pcaif_apps.experiments.gains import control_gains
from pcaif_apps.experiments.perturbation import examples_grid
from pcaif_apps.experiments.runner import run_architecture
from pcaif_apps.experiments.sweep import Run
from pcaif_model.arm import Arm
from pcaif_model.data import LetterSplit
from pcaif_model.pcrnn import PCRNN
from pcaif_model.settings import EpisodeSettings

SCALES = (0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8, 2.0)
ANGLES = (-np.pi / 4, -np.pi / 6, -np.pi / 12, 0.0, np.pi / 12, np.pi / 6, np.pi / 4)
ANGLE_NAMES = ("-π/4", "-π/6", "-π/12", "0", "π/12", "π/6", "π/4")


def evaluate(visual: PCRNN, motor: PCRNN, arm: Arm, labels: np.ndarray, split: LetterSplit, alpha_m: float,
             alpha_h_m: float, kind: str, value: float) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """One (transform value, gains) run: its error to the transformed test letters and its trace."""
    kw: dict[str, Any] = {"scale": value} if kind == "scaling" else {"rotation": value}
    tr = run_architecture(visual, motor, arm, labels, EpisodeSettings(alpha_m, alpha_h_m, **kw))
    return mean_distance(tr["pen"], labels, split, **kw), {"pen": tr["pen"], "goal": tr["goal"]}


def _sweep(ctx: Context, kind: str) -> dict[str, Any]:
    setup = ctx.setup()
    visual, motor, split, arm = setup.visual, setup.motor, setup.split, setup.arm
    gains = control_gains(ctx)
    p = len(visual.letters)
    labels = np.arange(p)  # no noise: the runs are deterministic, one episode per letter
    values = SCALES if kind == "scaling" else ANGLES
    curves: dict[str, list[Any]] = {"controlled": [], "uncontrolled": []}
    per_letter: dict[str, list[Any]] = {"controlled": [], "uncontrolled": []}
    ex: dict[str, list[Any]] = {"controlled": [], "uncontrolled": [], "goal": []}
    modes = (("controlled", (gains["alpha_m"], gains["alpha_h_m"])), ("uncontrolled", (0.0, 0.0)))
    runs = [Run(f"{kind}={v:.4g} {name}", evaluate, (visual.model, motor.model, arm, labels, split, am, ah, kind, v))
            for v in values for name, (am, ah) in modes]
    for run_, (d, tr) in zip(runs, ctx.map(kind, runs)):
        name = run_.label.split()[-1]
        curves[name].append(d["mean"])
        per_letter[name].append(d["per_letter"])
        ex[name].append(tr["pen"])
        if name == "controlled":
            ex["goal"].append(tr["goal"])
    figures = []
    show = values.index(0.6) if kind == "scaling" else values.index(np.pi / 4)
    show_name = "s = 0.6" if kind == "scaling" else "θ = π/4"
    fig, axes = figure(3, size=3.0)
    for col, li in enumerate(range(min(2, p))):
        ax = axes[0, col]
        g, f, c = ex["goal"][show][li], ex["uncontrolled"][show][li], ex["controlled"][show][li]
        ax.plot(g[:, 0], g[:, 1], "k--", lw=1, label="transformed visual prediction")
        ax.plot(f[:, 0], f[:, 1], color="tab:blue", lw=1, label="without control")
        ax.plot(c[:, 0], c[:, 1], color="0.35", lw=1.4, label="with control")
        ax.set_title(f"{visual.letters[li]}, {show_name}")
        ax.set_aspect("equal")
        ax.legend(fontsize=6)
    ax = axes[0, 2]
    xs = values if kind == "scaling" else np.degrees(values)
    ax.plot(xs, curves["uncontrolled"], "o-", label="without control")
    ax.plot(xs, curves["controlled"], "s-", label="with control")
    ax.set_xlabel("scale s" if kind == "scaling" else "rotation θ (degrees)")
    ax.set_ylabel("mean distance to transformed test letters")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fnum = "09" if kind == "scaling" else "10"
    figures.append(save_figure(fig, ctx.path(f"fig{fnum}_{kind}.png")))
    fig, axes = figure(p, len(values), size=1.5)
    fmt = (lambda v: f"s={v:.1f}") if kind == "scaling" else (lambda v: f"θ={ANGLE_NAMES[ANGLES.index(v)]}")
    examples_grid(axes, values, fmt, visual.letters, ex["uncontrolled"], ex["controlled"], ex["goal"])
    anum = "14" if kind == "scaling" else "15"
    figures.append(save_figure(fig, ctx.path(f"fig{anum}_{kind}_examples.png"), dpi=65))
    key = "scale" if kind == "scaling" else "rotation"
    numbers = {
        key: list(values),
        "gains": {k: v for k, v in gains.items() if k != "grid"},
        "curves": curves,
        "per_letter": per_letter,
        "control_reduces_error": {f"{v:.4g}": bool(c < f) for v, c, f in zip(values, curves["controlled"], curves["uncontrolled"])},
    }
    if kind == "rotation":
        numbers["rotation_names"] = list(ANGLE_NAMES)
    ctx.write_result(kind, {"numbers": numbers, "figures": figures, "models": setup.provenance}, setup.started)
    return numbers


def run_scaling(ctx: Context) -> dict[str, Any]:
    return _sweep(ctx, "scaling")


def run_rotation(ctx: Context) -> dict[str, Any]:
    return _sweep(ctx, "rotation")
