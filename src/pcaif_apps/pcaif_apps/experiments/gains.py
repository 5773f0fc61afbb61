"""The gains the experiments use, chosen once per pair of models on the *training* letters: the
visual→motor control gains (α_m, α_hᵐ) of the perturbation, intermittent, scaling and rotation
experiments (:func:`control_gains`), and the motor→visual gain α_hᵛ of the impairment experiment
(:func:`correction_gain`, on visual models impaired by :func:`impair`). Both are written into
every result and never looked at on test letters. The grid points are the runs of a sweep
(:mod:`~pcaif_apps.experiments.sweep`)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, cast

import numpy as np

from pcaif_apps.experiments.cache import CACHE
from pcaif_apps.experiments.context import Context
from pcaif_apps.experiments.distance import mean_distance
from pcaif_apps.experiments.runner import run_architecture
from pcaif_apps.experiments.sweep import Run
from pcaif_model.arm import Arm
from pcaif_model.controller import NOTEBOOK_ALPHA_M
from pcaif_model.data import LetterSplit
from pcaif_model.episode import PerturbationConfig
from pcaif_model.models import ModelFile
from pcaif_model.pcrnn import PCRNN
from pcaif_model.settings import EpisodeSettings

__all__ = ["control_gains", "correction_gain", "impair"]


ALPHA_M_GRID = (1 / 240, 1 / 120, 1 / 90, 1 / 60, 1 / 45, 1 / 30, NOTEBOOK_ALPHA_M)
ALPHA_H_M_GRID = (0.0, 1e-3, 1e-2, 3e-2, 1e-1)
TUNING_SIGMA2 = (0.2, 0.6, 1.0)
TUNING_SEED = 10_000  # perturbation seed of the gain selection: never the evaluation seeds

_Selection = Callable[[Context, ModelFile, ModelFile], dict[str, Any]]


def _once_per_models(ctx: Context, kind: str, select: _Selection) -> dict[str, Any]:
    """``select(ctx, visual, motor)`` for the context's models, once per pair of models (quick or full)."""
    visual, motor, _ = ctx.models()
    key = (kind, id(visual), id(motor), ctx.quick)
    if key not in CACHE:
        CACHE[key] = select(ctx, visual, motor)
    return cast(dict[str, Any], CACHE[key])


def _train_error(produced: np.ndarray, labels: np.ndarray, split: LetterSplit) -> float:
    """Mean distance to the training letters; inf when the run diverged."""
    if not np.isfinite(produced).all():
        return float("inf")
    return float(mean_distance(produced, labels, split, which="train")["mean"])


def control_gains(ctx: Context) -> dict[str, Any]:
    """(α_m, α_hᵐ) minimising the mean distance of the controlled, perturbed drawing to the
    *training* letters, averaged over σ² ∈ {0.2, 0.6, 1.0}; noise seeds disjoint from the
    evaluation's. Returns the choice and the whole grid."""
    return _once_per_models(ctx, "gains", _select_control_gains)


def control_gain_error(visual: PCRNN, motor: PCRNN, arm: Arm, labels: np.ndarray, split: LetterSplit,
                       alpha_m: float, alpha_h_m: float) -> dict[str, Any]:
    """One point of the control-gain grid: the mean training-letter error over :data:`TUNING_SIGMA2`."""
    errs = []
    for s2 in TUNING_SIGMA2:
        settings = EpisodeSettings(alpha_m, alpha_h_m, perturbation=PerturbationConfig(sigma2=s2, t0=10, seed=TUNING_SEED))
        tr = run_architecture(visual, motor, arm, labels, settings)
        errs.append(_train_error(tr["pen"], labels, split))
    return {"alpha_m": alpha_m, "alpha_h_m": alpha_h_m, "train_error": float(np.mean(errs))}


def _select_control_gains(ctx: Context, visual: ModelFile, motor: ModelFile) -> dict[str, Any]:
    split = ctx.split(visual.letters)
    arm = ctx.arm(motor)
    p = len(visual.letters)
    reps = ctx.size(4, 10)
    labels = np.repeat(np.arange(p), reps)
    grid = ctx.map("control gains", [Run(f"alpha_m={am:.4g} alpha_h_m={ah:g}", control_gain_error,
                                         (visual.model, motor.model, arm, labels, split, am, ah))
                                     for am in ALPHA_M_GRID for ah in ALPHA_H_M_GRID])
    best = min(grid, key=lambda g: g["train_error"])
    return {"alpha_m": best["alpha_m"], "alpha_h_m": best["alpha_h_m"], "train_error": best["train_error"],
            "criterion": "mean distance to the training letters, controlled and perturbed (sigma2 in "
                         f"{list(TUNING_SIGMA2)}, t>10, noise seed {TUNING_SEED}), {reps} episodes per letter",
            "grid": grid}


ALPHA_H_V_GRID = (1e-2, 3e-2, 1e-1, 3e-1, 1.0, 3.0)
TUNING_SIGMA_I2 = (0.04, 0.1)


def impair(model: PCRNN, sigma2: float, rng: np.random.Generator) -> PCRNN:
    """A copy with W_out, W_p, W_f, W_c multiplied entry-wise by N(1, σᵢ²) noise."""
    w = model.weights.copy()
    for name in ("w_out", "w_p", "w_f", "w_c"):
        arr = getattr(w, name)
        setattr(w, name, arr * (1.0 + np.sqrt(sigma2) * rng.standard_normal(arr.shape)))
    return PCRNN(model.config, w)


def correction_gain(ctx: Context) -> dict[str, Any]:
    """α_hᵛ of the motor→visual correction, chosen on the training letters: mean distance of the
    corrected visual prediction to the training letters, σᵢ² ∈ {0.04, 0.1}, impairment seeds
    disjoint from the evaluation's."""
    return _once_per_models(ctx, "vgain", _select_correction_gain)


def correction_gain_error(impaired: list[PCRNN], motor: PCRNN, arm: Arm, labels: np.ndarray, split: LetterSplit,
                          alpha_h_v: float) -> dict[str, Any]:
    """One point of the correction-gain grid: the corrected visual prediction's mean training-letter
    error over the impaired models."""
    errs = []
    for vm in impaired:
        tr = run_architecture(vm, motor, arm, labels, EpisodeSettings(alpha_h_v=alpha_h_v))
        errs.append(_train_error(tr["o_v"], labels, split))
    return {"alpha_h_v": alpha_h_v, "train_error": float(np.mean(errs))}


def _select_correction_gain(ctx: Context, visual: ModelFile, motor: ModelFile) -> dict[str, Any]:
    split = ctx.split(visual.letters)
    arm = ctx.arm(motor)
    p = len(visual.letters)
    labels = np.arange(p)
    reps = ctx.size(3, 8)
    impaired = [impair(visual.model, s2, np.random.default_rng([TUNING_SEED, k, int(s2 * 1000)]))
                for s2 in TUNING_SIGMA_I2 for k in range(reps)]
    grid = ctx.map("correction gain", [Run(f"alpha_h_v={ah:g}", correction_gain_error,
                                           (impaired, motor.model, arm, labels, split, ah)) for ah in ALPHA_H_V_GRID])
    best = min(grid, key=lambda g: g["train_error"])
    return {"alpha_h_v": best["alpha_h_v"], "train_error": best["train_error"],
            "criterion": f"mean distance of the corrected visual prediction to the training letters, sigma_i2 in "
                         f"{list(TUNING_SIGMA_I2)}, {reps} impaired models each (seed {TUNING_SEED})",
            "grid": grid}
