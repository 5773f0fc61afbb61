"""Precision weighting: both pathways on at once, each correction scaled by the trust its learned
precisions give it (:mod:`pcaif_model.precision`), against the paper's fixed gains.

Conditions (evaluated on the test letters, with the paper's error measure):

- ``impaired``: the visual RNN impaired as in the impairment experiment (σᵢ² of its grid); error
  of the visual prediction oᵛ (fig. 12's measure);
- ``perturbed``: the motor output perturbed as in the perturbation experiment (white noise, σ² of
  its grid, t > 10); error of what the arm drew (fig. 8's measure);
- ``clean``: neither; error of what the arm drew.

Settings: ``neither`` pathway, ``visual_to_motor`` only (the perturbation experiment's gains α_m,
α_hᵐ), ``motor_to_visual`` only (the impairment experiment's α_hᵛ), ``both_fixed`` (those gains
together) and ``precision`` (the same gains, weighting ``precision``). The estimator's τ and prior
are chosen once on the training letters (:func:`precision_config`: impairment / perturbation seeds
disjoint from the evaluation's), never per condition.

The strongest fixed alternative, ``fixed_tuned``: for each condition its own fixed gains with the
lowest training-letter error, searched on a fine grid (:mod:`~pcaif_apps.experiments.fixed_gains`);
precision weighting keeps one setting for all three conditions.

Claim, restated on it: precision weighting is within 10 % of ``fixed_tuned`` in each condition and
at least 25 % better than the worst of the paper's four fixed settings.

The evaluation episodes run through ``ctx.run`` (in-process, or the node graph)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, cast

import numpy as np

from pcaif_apps.experiments.cache import CACHE
from pcaif_apps.experiments.context import Context
from pcaif_apps.experiments.distance import mean_distance
from pcaif_apps.experiments.fixed_gains import (
    ALPHA_H_V_FINE,
    QUICK_ALPHA_H_V,
    candidates,
    search,
)
from pcaif_apps.experiments.gains import (
    TUNING_SEED,
    TUNING_SIGMA2,
    control_gains,
    correction_gain,
    impair,
)
from pcaif_apps.experiments.impairment import SIGMA_I2
from pcaif_apps.experiments.perturbation import SIGMA2, T0
from pcaif_apps.experiments.precision_figures import draw
from pcaif_apps.experiments.runner import run_architecture
from pcaif_model.arm import Arm
from pcaif_model.data import LetterSplit
from pcaif_model.episode import PerturbationConfig, Trace
from pcaif_model.pcrnn import PCRNN
from pcaif_model.precision import PrecisionConfig, Weighting
from pcaif_model.settings import EpisodeSettings

__all__ = ["run", "precision_config", "tuning_error", "precision_settings", "fixed_settings", "SETTINGS", "CONDITIONS", "TAU_GRID", "PRIOR_FACTOR_GRID"]

SETTINGS = ("neither", "visual_to_motor", "motor_to_visual", "both_fixed", "precision")
FIXED = SETTINGS[:4]
CONDITIONS = {"impaired": "o_v", "perturbed": "pen", "clean": "pen"}  # condition -> the signal its error measures
TAU_GRID = (2.0, 5.0, 10.0, 20.0, 60.0)
PRIOR_FACTOR_GRID = (1.0, 3.0, 10.0, 30.0, 100.0)  # Σ₀ = factor × the clean runs' mean square visual error
QUICK_TAU_GRID, QUICK_PRIOR_FACTOR_GRID = (5.0, 20.0), (3.0, 10.0)  # a corner of the grid for --quick
PRIOR_WEIGHT = 1.0
TUNING_SIGMA_I2 = (0.04, 0.1)
WITHIN_BEST, BELOW_WORST = 0.10, 0.25

_Run = Callable[[PCRNN, PCRNN, Arm, np.ndarray, EpisodeSettings], Trace]


def fixed_settings(gains: Sequence[float], pert: PerturbationConfig) -> EpisodeSettings:
    """Fixed (unweighted) gains (α_m, α_hᵐ, α_hᵛ) with a perturbation."""
    return EpisodeSettings(alpha_m=gains[0], alpha_h_m=gains[1], alpha_h_v=gains[2], perturbation=pert)


def precision_settings(gains: dict[str, float], name: str, pert: PerturbationConfig, pc: PrecisionConfig) -> EpisodeSettings:
    am, ahm, ahv = gains["alpha_m"], gains["alpha_h_m"], gains["alpha_h_v"]
    table = {"neither": (0.0, 0.0, 0.0), "visual_to_motor": (am, ahm, 0.0), "motor_to_visual": (0.0, 0.0, ahv),
             "both_fixed": (am, ahm, ahv), "precision": (am, ahm, ahv)}
    weighting = Weighting.PRECISION if name == "precision" else Weighting.FIXED
    return EpisodeSettings(*table[name], perturbation=pert, weighting=weighting, precision=pc)


def _error(produced: np.ndarray, labels: np.ndarray, split: LetterSplit, which: str) -> float:
    if not np.isfinite(produced).all():
        return float("inf")
    return float(mean_distance(produced, labels, split, which=which)["mean"])


def _cases(visual: PCRNN, condition: str, values: tuple[float, ...], models: int, seed: int,
           noise_seeds: int) -> list[tuple[float, PCRNN, PerturbationConfig]]:
    """(σ value, visual model, perturbation) of every batch of a condition."""
    if condition == "impaired":
        return [(s2, impair(visual, s2, np.random.default_rng([seed, k, int(round(s2 * 1000))])), PerturbationConfig())
                for s2 in values for k in range(models)]
    if condition == "perturbed":
        return [(s2, visual, PerturbationConfig(sigma2=s2, t0=T0, seed=seed + k)) for s2 in values for k in range(noise_seeds)]
    return [(0.0, visual, PerturbationConfig())]


def _clean_visual_msq(visual: PCRNN, motor: PCRNN, arm: Arm, labels: np.ndarray) -> float:
    """Mean square of the visual error T(oᵛ) − f(m) of clean runs with both fixed pathways off:
    the scale of the prior Σ₀."""
    tr = run_architecture(visual, motor, arm, labels, EpisodeSettings())
    m = tr["m"]
    f_m = arm.forward(m.reshape(-1, m.shape[-1])).reshape(tr["goal"].shape)
    return float(np.mean((tr["goal"] - f_m) ** 2))


def tuning_error(ctx: Context, condition: str, settings: Callable[[PerturbationConfig], EpisodeSettings]) -> float:
    """Mean distance to the *training* letters over a condition's tuning cases (impairment and
    noise seeds disjoint from the evaluation's) of the episodes run with ``settings(perturbation)``."""
    visual, motor, _ = ctx.models()
    split, arm = ctx.split(visual.letters), ctx.arm(motor)
    labels, cases = _tuning_cases(ctx)
    errs = [_error(run_architecture(vm, motor.model, arm, labels, settings(pert))[CONDITIONS[condition]], labels, split, "train")
            for _, vm, pert in cases[condition]]
    return float(np.mean(errs))


def _tuning_cases(ctx: Context) -> tuple[np.ndarray, dict[str, list[tuple[float, PCRNN, PerturbationConfig]]]]:
    visual, _, _ = ctx.models()
    key = ("precision_tuning_cases", id(visual), ctx.quick)
    if key not in CACHE:
        labels = np.repeat(np.arange(len(visual.letters)), ctx.size(2, 4))
        tuning = {"impaired": TUNING_SIGMA_I2, "perturbed": TUNING_SIGMA2, "clean": (0.0,)}
        CACHE[key] = (labels, {c: _cases(visual.model, c, tuning[c], ctx.size(2, 4), TUNING_SEED, 1) for c in CONDITIONS})
    return cast(tuple[np.ndarray, dict[str, list[tuple[float, PCRNN, PerturbationConfig]]]], CACHE[key])


def precision_config(ctx: Context) -> dict[str, Any]:
    """τ and Σ₀ of the estimator, chosen on the *training* letters: the mean over the three
    conditions of the precision-weighted error divided by the best fixed-gain error (impairment
    σᵢ² ∈ {0.04, 0.1} and perturbation σ² ∈ {0.2, 0.6, 1.0} with seeds disjoint from the
    evaluation's). Once per pair of models; returns the choice and the whole grid, and the fixed
    gains tuned per condition on the same cases (``fixed_tuned``)."""
    visual, motor, _ = ctx.models()
    key = ("precision_config", id(visual), id(motor), ctx.quick)
    if key in CACHE:
        return cast(dict[str, Any], CACHE[key])
    arm = ctx.arm(motor)
    gains = _gains(ctx)
    labels, _ = _tuning_cases(ctx)
    msq = _clean_visual_msq(visual.model, motor.model, arm, labels)

    def mean_error(name: str, condition: str, pc: PrecisionConfig) -> float:
        return tuning_error(ctx, condition, lambda pert: precision_settings(gains, name, pert, pc))

    def fixed_error(condition: str, g: tuple[float, float, float]) -> float:
        return tuning_error(ctx, condition, lambda pert: fixed_settings(g, pert))

    default = PrecisionConfig()
    best_fixed = {c: min(mean_error(n, c, default) for n in FIXED) for c in CONDITIONS}

    control = (gains["alpha_m"], gains["alpha_h_m"])
    cands = candidates(control, ctx.size(QUICK_ALPHA_H_V, ALPHA_H_V_FINE))
    ctx.log(f"precision: fixed gains tuned per condition on the training letters, {len(cands)} candidates")
    tuned = search(tuple(CONDITIONS), cands, fixed_error)
    grid: list[dict[str, Any]] = []
    for tau in ctx.size(QUICK_TAU_GRID, TAU_GRID):
        for factor in ctx.size(QUICK_PRIOR_FACTOR_GRID, PRIOR_FACTOR_GRID):
            pc = PrecisionConfig(tau=tau, prior_variance=factor * msq, prior_weight=PRIOR_WEIGHT)
            errors = {c: mean_error("precision", c, pc) for c in CONDITIONS}
            ratio = float(np.mean([errors[c] / best_fixed[c] for c in CONDITIONS]))
            grid.append({"tau": tau, "prior_factor": factor, "prior_variance": pc.prior_variance,
                         "train_error": errors, "ratio_to_best_fixed": ratio})
    best = min(grid, key=lambda g: float(g["ratio_to_best_fixed"]))
    out = {"tau": best["tau"], "prior_variance": best["prior_variance"], "prior_weight": PRIOR_WEIGHT,
           "prior_factor": best["prior_factor"], "clean_visual_msq": msq, "train_best_fixed": best_fixed,
           "criterion": "mean over the impaired / perturbed / clean conditions of the precision-weighted error over the "
                        f"best fixed-gain error, training letters, sigma_i2 {list(TUNING_SIGMA_I2)}, sigma2 "
                        f"{list(TUNING_SIGMA2)}, seed {TUNING_SEED}",
           "grid": grid, "fixed_tuned": tuned}
    CACHE[key] = out
    return out


def _gains(ctx: Context) -> dict[str, float]:
    g, c = control_gains(ctx), correction_gain(ctx)
    return {"alpha_m": float(g["alpha_m"]), "alpha_h_m": float(g["alpha_h_m"]), "alpha_h_v": float(c["alpha_h_v"])}


def _claim(errors: dict[str, float]) -> dict[str, Any]:
    """The claim on one condition's mean errors: against ``fixed_tuned`` and the four presets."""
    fixed = {n: errors[n] for n in FIXED}
    best_name, worst_name = min(fixed, key=fixed.__getitem__), max(fixed, key=fixed.__getitem__)
    p = errors["precision"]
    vs_tuned = p / errors["fixed_tuned"] - 1.0
    vs_worst = 1.0 - p / fixed[worst_name]
    return {"best_fixed": best_name, "worst_fixed": worst_name, "precision_vs_best_preset": p / fixed[best_name] - 1.0,
            "precision_vs_fixed_tuned": vs_tuned, "precision_below_worst": vs_worst,
            "within_10pc_of_fixed_tuned": bool(vs_tuned <= WITHIN_BEST), "25pc_better_than_worst": bool(vs_worst >= BELOW_WORST),
            "better_than_fixed_tuned": bool(vs_tuned < 0.0)}


def run(ctx: Context) -> dict[str, Any]:
    setup = ctx.setup()
    visual, motor, split, arm = setup.visual, setup.motor, setup.split, setup.arm
    gains = _gains(ctx)
    chosen = precision_config(ctx)
    pc = PrecisionConfig(tau=chosen["tau"], prior_variance=chosen["prior_variance"], prior_weight=chosen["prior_weight"])
    labels = np.repeat(np.arange(len(visual.letters)), ctx.size(2, 10))
    values = {"impaired": SIGMA_I2[1:], "perturbed": SIGMA2[1:], "clean": (0.0,)}
    models, noise_seeds = ctx.n_seeds(2, 10), ctx.n_seeds(1, 3)
    errors: dict[str, dict[str, list[float]]] = {c: {n: [] for n in SETTINGS} for c in CONDITIONS}
    other: dict[str, dict[str, list[float]]] = {c: {n: [] for n in SETTINGS} for c in CONDITIONS}  # the other signal
    series: dict[str, dict[str, Any]] = {}
    for condition, signal in CONDITIONS.items():
        cases = _cases(visual.model, condition, values[condition], models, 0, noise_seeds)
        ctx.log(f"precision: {condition}, {len(cases)} batches x {len(SETTINGS)} settings")
        for name in SETTINGS:
            per_value: dict[float, list[tuple[float, float]]] = {}
            for s2, vm, pert in cases:
                tr = ctx.run(vm, motor.model, arm, labels, precision_settings(gains, name, pert, pc))
                second = "pen" if signal == "o_v" else "o_v"
                per_value.setdefault(s2, []).append((_error(tr[signal], labels, split, "test"),
                                                     _error(tr[second], labels, split, "test")))
                if name == "precision" and s2 == max(values[condition]):
                    ser = series.setdefault(condition, {"precision": [], "trust": []})
                    ser["precision"].append(tr["precision"])
                    ser["trust"].append(tr["trust"])
            errors[condition][name] = [float(np.mean([e for e, _ in v])) for v in per_value.values()]
            other[condition][name] = [float(np.mean([o for _, o in v])) for v in per_value.values()]
        g = chosen["fixed_tuned"][condition]["gains"]
        per: dict[float, list[float]] = {}
        for s2, vm, pert in cases:
            tr = ctx.run(vm, motor.model, arm, labels, fixed_settings(g, pert))
            per.setdefault(s2, []).append(_error(tr[signal], labels, split, "test"))
        errors[condition]["fixed_tuned"] = [float(np.mean(v)) for v in per.values()]
    mean_errors = {c: {n: float(np.mean(errors[c][n])) for n in (*SETTINGS, "fixed_tuned")} for c in CONDITIONS}
    claim = {c: _claim(mean_errors[c]) for c in CONDITIONS}
    trust_summary = {}
    for c, ser in series.items():
        tr_ = np.concatenate(ser["trust"])  # (B, T, 2)
        trust_summary[c] = {"visual_to_motor_after_t20": float(tr_[:, 20:, 0].mean()),
                            "motor_to_visual_after_t20": float(tr_[:, 20:, 1].mean())}
    figures = draw(ctx, values, errors, mean_errors, series, CONDITIONS, SETTINGS, FIXED, WITHIN_BEST)
    numbers = {
        "conditions": {c: {"signal": s, "values": list(values[c])} for c, s in CONDITIONS.items()},
        "settings": list(SETTINGS),
        "gains": gains,
        "precision_config": {k: v for k, v in chosen.items() if k not in ("grid", "fixed_tuned")},
        "precision_config_grid": chosen["grid"],
        "fixed_tuned": chosen["fixed_tuned"],
        "episodes_per_letter": int(labels.size // len(visual.letters)),
        "impaired_models_per_sigma": models,
        "noise_seeds": noise_seeds,
        "errors": errors,
        "errors_other_signal": other,
        "mean_errors": mean_errors,
        "claim": claim,
        "claim_holds": {c: bool(v["within_10pc_of_fixed_tuned"] and v["25pc_better_than_worst"]) for c, v in claim.items()},
        "trust": trust_summary,
    }
    ctx.write_result("precision", {"numbers": numbers, "figures": figures, "models": setup.provenance}, setup.started)
    return numbers
