"""Control through the measured pen: writing error against the sensor's delay
(0, 1, 2, 5, 10 steps) and noise σ, for three sensory errors (:mod:`pcaif_model.sensing`):

- ``forward_model``: eₜ = f(m̃ₜ) − T(oᵛₜ), the paper's (no sensor: flat in delay and noise);
- ``measured``: the latest pen reading yₜ₋₁₋ₖ in place of f(m̃ₜ);
- ``compensated``: f(m̃ₜ) + (yₜ₋₁₋ₖ − f(uₜ₋₁₋ₖ)), the delay compensated through the forward model.

On two bodies: the arm the controller's analytic f describes (``nominal``), and the arm after
its links changed to (7, 3, 2) while the controller's f stays the old one (``changed``: the
forward model is wrong, which only the measurement can tell). Control gains (α_m, α_hᵐ): chosen
for each sensory source on its own, on the training letters (:func:`source_gains`: the nominal
body, sensor σ ∈ {0, 0.3}, delays 0 and 2, noise seed disjoint from the evaluation's), from the
grid of :func:`~pcaif_apps.experiments.gains.control_gains` extended by α_m = 1/480 and α_hᵐ = 0.3.
Error: the mean distance of what the arm drew to the test letters. A sensory error "breaks
down" at the first delay where its error exceeds 1.5 × the forward-model controller's on the
nominal body at the same noise.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from pcaif_apps.experiments.body import NEW_LINKS
from pcaif_apps.experiments.context import Context
from pcaif_apps.experiments.distance import mean_distance
from pcaif_apps.experiments.figures import figure, save_figure
from pcaif_apps.experiments.gains import ALPHA_H_M_GRID, ALPHA_M_GRID, TUNING_SEED
from pcaif_apps.experiments.sweep import Run
from pcaif_model.arm import Arm
from pcaif_model.controller import ActiveInferenceController
from pcaif_model.data import LetterSplit
from pcaif_model.episode import ArmSimulator, EpisodeRunner, PCRNNUnit
from pcaif_model.pcrnn import PCRNN
from pcaif_model.sensing import (
    SensingConfig,
    SensorConfig,
    SensoryChannel,
    SensorySource,
)
from pcaif_model.settings import EpisodeSettings

DELAYS = (0, 1, 2, 5, 10)
SIGMAS = (0.0, 0.1, 0.3, 1.0)
QUICK_SIGMAS = (0.0, 0.3)
SOURCES = {"forward_model": (SensorySource.FORWARD_MODEL, False), "measured": (SensorySource.MEASURED, False),
           "compensated": (SensorySource.MEASURED, True)}
BREAKDOWN = 1.5
TUNING_SIGMAS, TUNING_DELAYS = (0.0, 0.3), (0, 2)
# the control-gain grid, extended on both sides: the raw measured pen wants a smaller α_m and a larger α_hᵐ
SENSING_ALPHA_M = (1 / 480,) + ALPHA_M_GRID
SENSING_ALPHA_H_M = ALPHA_H_M_GRID + (0.3,)


def write_sensed(visual: PCRNN, motor: PCRNN, model: Arm, body: Arm, labels: np.ndarray, settings: EpisodeSettings,
                 sensing: SensingConfig, sensor: SensorConfig, episodes: list[int] | None = None) -> np.ndarray:
    """One batch written with the sensory error ``sensing`` (controller's forward model ``model``,
    plant ``body``, pen sensor ``sensor``). Returns the pen (B, T, 2)."""
    channel = SensoryChannel(model, sensing, sensor)
    runner = EpisodeRunner(PCRNNUnit(visual, alpha_h=settings.alpha_h_v), PCRNNUnit(motor, alpha_h=settings.alpha_h_m),
                           ActiveInferenceController(channel.forward_model, settings.controller_config()),
                           ArmSimulator(body, settings.perturbation), sensing=channel)
    tr = runner.run(visual.one_hot(labels), motor.one_hot(labels), settings.steps, episodes=episodes)
    return tr["pen"]


def source_gain_error(visual: PCRNN, motor: PCRNN, arm: Arm, labels: np.ndarray, split: LetterSplit, source: str,
                      alpha_m: float, alpha_h_m: float) -> dict[str, Any]:
    """One point of a source's gain grid: the mean training-letter error over the tuning conditions."""
    src, comp = SOURCES[source]
    settings = EpisodeSettings(alpha_m=alpha_m, alpha_h_m=alpha_h_m)
    conditions = [(0.0, 0)] if src is SensorySource.FORWARD_MODEL else [(s, k) for s in TUNING_SIGMAS for k in TUNING_DELAYS]
    errs = []
    for sigma, k in conditions:
        pen = write_sensed(visual, motor, arm, arm, labels, settings, SensingConfig(src, comp, k),
                           SensorConfig(sigma, k, seed=TUNING_SEED))
        errs.append(float(mean_distance(pen, labels, split, which="train")["mean"]) if np.isfinite(pen).all() else float("inf"))
    return {"source": source, "alpha_m": alpha_m, "alpha_h_m": alpha_h_m, "train_error": float(np.mean(errs))}


def source_gains(ctx: Context, visual: PCRNN, motor: PCRNN, arm: Arm, split: LetterSplit) -> dict[str, Any]:
    """(α_m, α_hᵐ) for each sensory source, chosen on the training letters (see the module text)."""
    labels = np.repeat(np.arange(visual.config.n_causes), ctx.size(2, 4))
    grid = ctx.map("sensing gains", [Run(f"{s} alpha_m={am:.4g} alpha_h_m={ah:g}", source_gain_error,
                                         (visual, motor, arm, labels, split, s, am, ah))
                                     for s in SOURCES for am in SENSING_ALPHA_M for ah in SENSING_ALPHA_H_M])
    out: dict[str, Any] = {}
    for s in SOURCES:
        best = min((g for g in grid if g["source"] == s), key=lambda g: g["train_error"])
        out[s] = {"alpha_m": best["alpha_m"], "alpha_h_m": best["alpha_h_m"], "train_error": best["train_error"],
                  "on_grid_edge": bool(best["alpha_m"] in (SENSING_ALPHA_M[0], SENSING_ALPHA_M[-1])
                                       or best["alpha_h_m"] == SENSING_ALPHA_H_M[-1]),
                  "grid": [g for g in grid if g["source"] == s]}
    out["criterion"] = (f"mean distance to the training letters, nominal body, sensor sigma in {list(TUNING_SIGMAS)}, "
                        f"delays {list(TUNING_DELAYS)}, noise seed {TUNING_SEED}, {len(labels) // visual.config.n_causes} episodes per letter")
    return out


def run(ctx: Context) -> dict[str, Any]:
    setup = ctx.setup()
    visual, motor, split, old = setup.visual, setup.motor, setup.split, setup.arm
    bodies = {"nominal": old, "changed": Arm(replace(old.config, link_lengths=NEW_LINKS))}
    gains = source_gains(ctx, visual.model, motor.model, old, split)
    reps = ctx.size(2, 10)
    sigmas = ctx.size(QUICK_SIGMAS, SIGMAS)
    labels = np.repeat(np.arange(len(visual.letters)), reps)

    def error(pen: np.ndarray) -> float:
        if not np.isfinite(pen).all():
            return float("inf")
        return float(mean_distance(pen, labels, split)["mean"])

    # errors[body][source][sigma] = [error per delay]
    errors: dict[str, dict[str, dict[str, list[float]]]] = {}
    for bname, body in bodies.items():
        errors[bname] = {}
        for sname, (source, comp) in SOURCES.items():
            errors[bname][sname] = {}
            settings = EpisodeSettings(alpha_m=gains[sname]["alpha_m"], alpha_h_m=gains[sname]["alpha_h_m"])
            for sigma in sigmas:
                row: list[float] = []
                for k in DELAYS:
                    if source is SensorySource.FORWARD_MODEL and row:
                        row.append(row[0])  # no sensor: the same episodes at every delay
                        continue
                    pen = write_sensed(visual.model, motor.model, old, body, labels, settings,
                                       SensingConfig(source, comp, k), SensorConfig(sigma, k, seed=0))
                    row.append(error(pen))
                errors[bname][sname][str(sigma)] = row
            ctx.log(f"sensing: {bname} body, {sname}: " + "; ".join(
                f"σ={s}: " + " ".join(f"{v:.3f}" for v in errors[bname][sname][str(s)]) for s in sigmas))
    breakdown: dict[str, dict[str, dict[str, int | None]]] = {}
    for bname in bodies:
        breakdown[bname] = {}
        for sname in SOURCES:
            breakdown[bname][sname] = {}
            for sigma in sigmas:
                ref = errors["nominal"]["forward_model"][str(sigma)][0]
                bad = [k for k, e in zip(DELAYS, errors[bname][sname][str(sigma)]) if not e <= BREAKDOWN * ref]
                breakdown[bname][sname][str(sigma)] = bad[0] if bad else None

    fig, axes = figure(len(sigmas), len(bodies), size=3.0)
    for r, bname in enumerate(bodies):
        for c, sigma in enumerate(sigmas):
            ax = axes[r, c]
            for sname, style in (("forward_model", "k--"), ("measured", "o-"), ("compensated", "s-")):
                vals = np.array(errors[bname][sname][str(sigma)])
                ax.plot(DELAYS, np.where(np.isfinite(vals), vals, np.nan), style, ms=4, label=sname.replace("_", " "))
            ax.set_yscale("log")
            ax.set_title(f"{bname} body, sensor σ = {sigma}", fontsize=9)
            ax.set_xlabel("sensor delay k (steps)")
            ax.set_ylabel("mean distance to test letters")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=6)
    figures = [save_figure(fig, ctx.path("fig_sensing.png"))]
    numbers = {
        "delays": list(DELAYS), "sigmas": list(sigmas), "episodes_per_letter": reps,
        "bodies": {k: list(v.config.link_lengths) for k, v in bodies.items()},
        "errors": errors, "breaks_down_at_delay": breakdown, "breakdown_factor": BREAKDOWN,
        "gains": {s: ({k: v for k, v in g.items() if k != "grid"} if isinstance(g, dict) else g) for s, g in gains.items()},
        "gain_grids": {s: gains[s]["grid"] for s in SOURCES},
        "compensated_over_forward_model": {b: {str(s): [c / f for c, f in zip(errors[b]["compensated"][str(s)],
                                                                               errors[b]["forward_model"][str(s)])]
                                               for s in sigmas} for b in bodies},
    }
    ctx.write_result("sensing", {"numbers": numbers, "figures": figures, "models": setup.provenance}, setup.started)
    return numbers
