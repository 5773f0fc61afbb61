"""The continuation from a mixture of styles (:mod:`pcaif_model.style_mixture`) in the style
experiment: its settings chosen on the training split, cross-fitted, and the conditional with no
network it is measured against.

- **Cross-fitting.** The style network's learned vectors were learned on the training
  trajectories, so a training trajectory's own vector would continue it from memory. The choice
  is made on the training trajectories with each one's own vector left out of its mixture (the
  other 19 of its letter); the test letters are continued from all 20.
- **The conditional with no network** (the bound): the same mixture with the letter's training
  trajectories themselves as the components (each moved to the last seen point, its size and slant
  fitted on the seen half), the same grid, chosen leaving each training trajectory out of its own.
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np

from pcaif_apps.experiments.context import Context
from pcaif_model.data import LetterSplit
from pcaif_model.models import ModelFile
from pcaif_model.pcrnn import PCRNN
from pcaif_model.style import StyleCauses, check_prefix, continuation_distance
from pcaif_model.style_mixture import (
    CHUNK,
    MixtureSettings,
    allowed_components,
    continue_from_mixture,
    free_runs,
    mix,
    mixture_runs,
)

__all__ = ["MIXTURE_GRID", "RATES", "VARIANTS", "DEFAULT_VARIANT", "EXEMPLAR_VARIANT", "choose_mixture",
           "exemplar_continuation", "choose_exemplars", "mixture_variants"]

# σ of the weights × v of the similarity (0: none); (α_h, α_c) of each component while it sees
# (the cause update needs the state's correction, α_h > 0)
MIXTURE_GRID = {"noise": (0.5, 0.75, 1.0, 1.5, 2.0, 3.0), "transform_variance": (0.0, 0.003, 0.01, 0.03)}
RATES = ((0.0, 0.0), (0.01, 0.0), (0.03, 0.0), (0.03, 0.1))
VARIANTS = ("one-hot network, causes fitted to each training trajectory, told the letter, mixture",
            "the same without size and slant",
            "the same, mixture of every letter's (infers the letter)",
            "style network, told the letter, mixture of its learned causes",
            "one-hot network, told the letter, moved and sized (one component per letter)")
DEFAULT_VARIANT = VARIANTS[0]
EXEMPLAR_VARIANT = "no network: mixture of the letter's training trajectories (the conditional's bound)"


def _grid_distances(runs_of: Any, prefix: np.ndarray, truth: np.ndarray, allowed: np.ndarray) -> dict[tuple[float, float], float]:
    """Mean continuation distance for every (σ, v) from the runs ``runs_of(slice)`` (B', N, T, k)."""
    sums: dict[tuple[float, float], float] = {}
    for lo in range(0, len(prefix), CHUNK):
        sl = slice(lo, lo + CHUNK)
        runs = runs_of(sl)
        for noise, v in itertools.product(MIXTURE_GRID["noise"], MIXTURE_GRID["transform_variance"]):
            cont, _ = mix(runs, prefix[sl], allowed[sl], noise, v)
            sums[(noise, v)] = sums.get((noise, v), 0.0) + float(continuation_distance(cont, truth[sl]).sum())
    return {key: total / len(prefix) for key, total in sums.items()}


def choose_mixture(model: PCRNN, style: StyleCauses, split: LetterSplit, seen: int,
                   rates: tuple[tuple[float, float], ...] | None = None) -> dict[str, Any]:
    """The mixture's settings of the lowest mean continuation distance on the training
    trajectories, each one's own learned vector left out (the grid's every point in ``grid``)."""
    train = split.train
    prefix = check_prefix(train[:, :seen], train.shape[1], model.config.n_out)
    own = np.arange(len(train)) if len(style.labels) == len(train) else None
    allowed = allowed_components(style, len(train), split.train_labels, own)
    grid = []
    for ah, ac in rates if rates is not None else RATES:
        dists = _grid_distances(lambda sl, ah=ah, ac=ac: mixture_runs(model, style.causes, prefix[sl], train.shape[1], allowed[sl], ah, ac),
                                prefix, train[:, seen:], allowed)
        grid += [{"noise": nz, "transform_variance": v, "alpha_h": ah, "alpha_c": ac, "train_distance": d}
                 for (nz, v), d in dists.items()]
    best = min(grid, key=lambda g: g["train_distance"])
    return {"settings": {k: best[k] for k in ("noise", "transform_variance", "alpha_h", "alpha_c")},
            "train_distance": best["train_distance"], "cross_fitted": own is not None, "grid": grid}


def _exemplar_runs(split: LetterSplit, batch: int) -> np.ndarray:
    return np.broadcast_to(split.train[None], (batch, *split.train.shape))


def exemplar_continuation(split: LetterSplit, observed: np.ndarray, labels: np.ndarray, seen: int,
                          settings: MixtureSettings, exclude: np.ndarray | None = None) -> np.ndarray:
    """The conditional with no network: continuations (B, T − t₀, 2) of ``observed`` (B, T, 2)
    from the mixture of their letters' training trajectories."""
    style = StyleCauses(causes=np.eye(len(split.letters))[split.train_labels], labels=split.train_labels)
    allowed = allowed_components(style, len(observed), labels, exclude)
    out = np.empty((len(observed), observed.shape[1] - seen, 2))
    for lo in range(0, len(observed), CHUNK):
        sl = slice(lo, lo + CHUNK)
        out[sl], _ = mix(_exemplar_runs(split, len(observed[sl])), observed[sl, :seen], allowed[sl],
                         settings.noise, settings.transform_variance)
    return out


def choose_exemplars(split: LetterSplit, seen: int) -> dict[str, Any]:
    """The bound's settings (σ, v) of the lowest mean distance on the training trajectories, each
    left out of its own mixture."""
    style = StyleCauses(causes=np.eye(len(split.letters))[split.train_labels], labels=split.train_labels)
    allowed = allowed_components(style, len(split.train), split.train_labels, np.arange(len(split.train)))
    dists = _grid_distances(lambda sl: _exemplar_runs(split, len(split.train[sl])), split.train[:, :seen],
                            split.train[:, seen:], allowed)
    grid = [{"noise": nz, "transform_variance": v, "train_distance": d} for (nz, v), d in dists.items()]
    best = min(grid, key=lambda g: g["train_distance"])
    return {"settings": {"noise": best["noise"], "transform_variance": best["transform_variance"]},
            "train_distance": best["train_distance"], "cross_fitted": True, "grid": grid}


def mixture_variants(ctx: Context, split: LetterSplit, onehot: ModelFile, style: ModelFile, fitted: StyleCauses,
                     seen: int, examples: dict[str, np.ndarray]) -> dict[str, Any]:
    """The mixture variants (:data:`VARIANTS`, the default first; ``fitted``: the one-hot
    network's causes fitted to each training trajectory) and the conditional with no network,
    each chosen on the training split, cross-fitted; their continuations go to ``examples``."""
    steps = split.test.shape[1]
    rest, prefix = split.test[:, seen:], split.test[:, :seen]
    assert style.style is not None
    letters = StyleCauses(causes=np.eye(len(split.letters)), labels=np.arange(len(split.letters)))
    ctx.log("style: choosing the mixtures' settings")
    chosen = choose_mixture(onehot.model, fitted, split, seen)
    plain = min((g for g in chosen["grid"] if g["transform_variance"] == 0.0), key=lambda g: g["train_distance"])
    plain_choice = {"settings": {k: plain[k] for k in MixtureSettings.__dataclass_fields__},
                    "train_distance": plain["train_distance"]}
    runs = [(VARIANTS[0], onehot.model, fitted, chosen, True), (VARIANTS[1], onehot.model, fitted, plain_choice, True),
            (VARIANTS[2], onehot.model, fitted, chosen, False),
            (VARIANTS[3], style.model, style.style, choose_mixture(style.model, style.style, split, seen), True),
            (VARIANTS[4], onehot.model, letters, choose_mixture(onehot.model, letters, split, seen), True)]
    out: dict[str, Any] = {}
    for name, model, causes, choice, told in runs:
        ctx.log(f"style: {name}")
        res = continue_from_mixture(model, causes, prefix, steps, MixtureSettings(**choice["settings"]),
                                    split.test_labels if told else None)
        out[name] = {"distance": float(continuation_distance(res.continuation, rest).mean()),
                     "choice": choice if told else {"as": VARIANTS[0]},
                     "letter_accuracy_from_the_prefix": float(np.mean(res.letters == split.test_labels))}
        examples[name] = res.continuation
    out[VARIANTS[0]]["fitted_causes_mse"] = _fit_mse(onehot.model, fitted, split.train)
    out[VARIANTS[0]]["one_hot_causes_mse"] = _fit_mse(onehot.model, StyleCauses(
        causes=np.eye(len(split.letters))[split.train_labels], labels=split.train_labels), split.train)
    bound = choose_exemplars(split, seen)
    cont = exemplar_continuation(split, split.test, split.test_labels, seen, MixtureSettings(**bound["settings"]))
    out[EXEMPLAR_VARIANT] = {"distance": float(continuation_distance(cont, rest).mean()), "choice": bound,
                             "letter_accuracy_from_the_prefix": 1.0}
    examples[EXEMPLAR_VARIANT] = cont
    return out


def _fit_mse(model: PCRNN, causes: StyleCauses, trajectories: np.ndarray) -> float:
    """Mean squared error of the network's free runs from the fitted causes to their trajectories."""
    runs = free_runs(model, causes.causes, trajectories.shape[1])
    return float(np.mean((runs - trajectories) ** 2))
