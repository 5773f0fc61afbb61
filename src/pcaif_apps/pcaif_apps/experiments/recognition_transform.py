"""Recognition with a continuous style cause inside each letter hypothesis
(:mod:`pcaif_model.letter_transform`: the size, and the slant, a letter is written at, inferred
online; the hypothesis' free energy is the evidence with it integrated out), against the same
recognizers without it, at the largest letter count:

- the template (:mod:`pcaif_model.template`), with and without the transform and a tempo (a time
  warp, its evidence averaged over a grid of γ), on the file-order split and on the shuffled
  splits of the recognition experiment;
- the visual network's hypotheses (one clamped copy per letter, their priors corrected by α_h),
  with and without the transform (no tempo), on the file-order split with the shipped model.

Every setting (the transform's kind and prior variance; for the network also α_h) is chosen on the
training split by 2-fold cross-fitting, by the calibration's score (the mean accuracy after 25, 50,
75 and 100 % of each letter); test trajectories are only classified. The shrinkage of the
variances is 0.5 (the template's) for every row here.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from pcaif_apps.experiments.context import Context
from pcaif_apps.experiments.figures import figure, save_figure
from pcaif_apps.experiments.paths import ALPHABET_VISUAL_FILE
from pcaif_apps.experiments.recognition import (
    LETTER_SETS,
    SHUFFLED_SPLIT_SEEDS,
    _visual,
)
from pcaif_model.data import LetterSplit
from pcaif_model.letter_evidence import (
    accuracy_at_steps,
    cross_fitted,
    free_energy,
    letter_variance,
)
from pcaif_model.letter_transform import (
    TransformKind,
    fit_transform,
    transformed_free_energy,
)
from pcaif_model.models import load_model
from pcaif_model.recognition_calibration import hypothesis_errors
from pcaif_model.template import (
    TRANSFORM_GRID,
    Template,
    cross_fitted_accuracy,
    select_transform,
)

NETWORK_ALPHA_H = (0.0, 0.001, 0.003, 0.01, 0.03, 0.1)
QUICK_NETWORK_ALPHA_H = (0.0, 0.01)


def _chosen(split: LetterSplit, grid: Any) -> dict[str, Any]:
    chosen, search = select_transform(split.train, split.train_labels, len(split.letters), grid)
    return {"test": chosen.accuracy(split.test, split.test_labels),
            "transform": None if chosen.transform is None else chosen.transform.value,
            "prior_variance": chosen.prior_variance, "tempi": list(chosen.tempi), "search": search}


def template_rows(split: LetterSplit) -> dict[str, Any]:
    """The template without a style cause, with the size and slant chosen on the training split
    (no tempo), and with the transform and tempos chosen on the training split from the whole grid."""
    p = len(split.letters)
    plain = Template.fit(split.train, split.train_labels, p)
    return {"template": {"test": plain.accuracy(split.test, split.test_labels),
                         "train_cross_fitted": cross_fitted_accuracy(split.train, split.train_labels, p)},
            "template + transform": _chosen(split, [g for g in TRANSFORM_GRID if g[2] == (1.0,)]),
            "template + transform + tempo": _chosen(split, TRANSFORM_GRID)}


def _energy(pred: np.ndarray, obs: np.ndarray, own_pred: np.ndarray, own_obs: np.ndarray, own_labels: np.ndarray,
            p: int, kind: TransformKind | None, v: float) -> np.ndarray:
    """F (B, p, T) of predictions ``pred`` (B, p, T, 2) for ``obs``, the variances from the fitting
    trajectories' own-letter predictions (after their own transform)."""
    own = own_pred if kind is None else fit_transform(own_pred, own_obs, kind, v)
    var = letter_variance(own_obs - own, own_labels, p)
    if kind is None:
        return free_energy(pred - obs[:, None], var)
    return transformed_free_energy(pred, obs, var, kind, v)


def _scored_on_held(ptr: np.ndarray, own: np.ndarray, train: np.ndarray, yl: np.ndarray, p: int,
                    kind: TransformKind | None, v: float) -> Callable[[np.ndarray, np.ndarray], dict[str, float]]:
    """The cross-fitting's score: the hypotheses' accuracy on the held half, their variances (and
    the transform's) from the fitted half."""
    def accuracy_of(fit: np.ndarray, held: np.ndarray) -> dict[str, float]:
        return accuracy_at_steps(_energy(ptr[held], train[held], own[fit], train[fit], yl[fit], p, kind, v), yl[held])

    return accuracy_of


def network_rows(model: Any, split: LetterSplit, progress: Any, alphas: tuple[float, ...] = NETWORK_ALPHA_H) -> dict[str, Any]:
    """The network's hypotheses with (α_h, transform) and with α_h alone chosen by cross-fitting."""
    p, yl = len(split.letters), split.train_labels
    search: list[dict[str, Any]] = []
    test: dict[tuple[Any, ...], dict[str, float]] = {}
    for ah in alphas:
        progress(f"recognition-transform: network hypotheses, alpha_h {ah:g}")
        ptr = hypothesis_errors(model, split.train, ah) + split.train[:, None]
        pte = hypothesis_errors(model, split.test, ah) + split.test[:, None]
        own = ptr[np.arange(len(yl)), yl]
        for kind, v in [(kind, v) for kind, v, tempi in TRANSFORM_GRID if tempi == (1.0,)]:
            hits = cross_fitted(_scored_on_held(ptr, own, split.train, yl, p, kind, v), yl, p)
            search.append({"alpha_h": ah, "transform": None if kind is None else kind.value, "prior_variance": v,
                           "accuracy": hits, "mean_accuracy": float(np.mean(list(hits.values())))})
            test[(ah, kind, v)] = accuracy_at_steps(_energy(pte, split.test, own, split.train, yl, p, kind, v),
                                                    split.test_labels)
    out: dict[str, Any] = {}
    for name, rows in (("hypotheses", [r for r in search if r["transform"] is None]), ("hypotheses + transform", search)):
        best = max(rows, key=lambda r: r["mean_accuracy"])
        kind = None if best["transform"] is None else TransformKind(best["transform"])
        out[name] = {"test": test[(best["alpha_h"], kind, best["prior_variance"])], "alpha_h": best["alpha_h"],
                     "transform": best["transform"], "prior_variance": best["prior_variance"],
                     "train_cross_fitted": best["accuracy"]}
    out["search"] = [dict(r, test=test[(r["alpha_h"], None if r["transform"] is None else TransformKind(r["transform"]),
                                          r["prior_variance"])]) for r in search]
    return out


def run(ctx: Context) -> dict[str, Any]:
    started = time.perf_counter()
    letters = LETTER_SETS[ctx.size(8, 20)]
    splits = []
    for seed in (None, *SHUFFLED_SPLIT_SEEDS):
        ctx.log(f"recognition-transform: template, split seed {seed}")
        split = ctx.split(tuple(letters), seed)
        splits.append({"split_seed": seed, **template_rows(split)})
    if ctx.quick or not ALPHABET_VISUAL_FILE.is_file():
        mf, src = _visual(ctx, letters, None)
    else:
        mf, src = load_model(ALPHABET_VISUAL_FILE, kind="visual"), {"source": str(ALPHABET_VISUAL_FILE)}
    network = {"model": src, **network_rows(mf.model, ctx.split(tuple(letters)), ctx.log,
                                                     ctx.size(QUICK_NETWORK_ALPHA_H, NETWORK_ALPHA_H))}
    numbers = {"letters": letters, "splits": splits, "network_file_order": network}
    figures = [_figure(ctx, splits, network)]
    ctx.write_result("recognition_transform", {"numbers": numbers, "figures": figures}, started)
    return numbers


ROWS = ("template", "template + transform", "template + transform + tempo")


def _figure(ctx: Context, splits: list[dict[str, Any]], network: dict[str, Any]) -> str:
    fig, axes = figure(2, size=3.4)
    names = ["file order" if s["split_seed"] is None else f"split seed {s['split_seed']}" for s in splits]
    for i, key in enumerate(ROWS):
        axes[0, 0].bar(np.arange(len(splits)) + (i - 1) * 0.27, [s[key]["test"]["1"] for s in splits], 0.27,
                       color=f"C{i}", label=key)
    axes[0, 0].set_xticks(range(len(splits)), names)
    axes[0, 0].set_ylim(0.9, 1.0)
    axes[0, 0].set_ylabel("test accuracy, whole letter")
    fr = [float(k) for k in splits[0]["template"]["test"]]
    for i, key in enumerate(ROWS):
        axes[0, 1].plot(fr, list(splits[0][key]["test"].values()), "o-", color=f"C{i}", label=f"{key} (file order)")
    for i, key in enumerate(("hypotheses", "hypotheses + transform")):
        axes[0, 1].plot(fr, list(network[key]["test"].values()), "s--", color=f"C{i + 3}", label=f"network {key}")
    axes[0, 1].set_xlabel("fraction of the letter seen")
    axes[0, 1].set_ylabel("test accuracy, file order")
    for ax in axes[0]:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6)
    return save_figure(fig, ctx.path("recognition_transform.png"))
