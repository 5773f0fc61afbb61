"""Recognition by one hypothesis per style (:mod:`pcaif_model.style_recognition`), at the largest
letter count, on the file-order split and the shuffled splits of the recognition experiment
(:data:`~pcaif_apps.experiments.recognition.SHUFFLED_SPLIT_SEEDS`): on each split's visual
network (file order: the shipped 20-letter model; a shuffle: one trained on its training set by
the recognition experiment's recipe), weights fixed, one cause vector fitted to each training
trajectory; every style a hypothesis of its own, with size and slant inferred inside it, a letter's
evidence the soft minimum over its styles. Beside it on every split: the mixture's mean
prediction as one hypothesis per letter (with the same transform), the default (the network's
one hypothesis per letter, ``pcaif infer``'s) and the template with no network.

Every setting (β, the similarity's prior variance v, the variances' shrinkage; for the mixture's
mean v and the shrinkage) is scored on the training split by 2-fold cross-fitting (styles and
variances from one half of each letter's training trajectories, scored on the other; within a
half, the nearest other style is searched among that half's). The criterion: the cross-fitted
accuracy on the whole letter, ties broken by the mean over 25/50/75/100 %. Test trajectories are
only classified: every row's test accuracy is reported, the chosen row's is the result.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from pcaif_apps.experiments.context import Context
from pcaif_apps.experiments.figures import figure, save_figure
from pcaif_apps.experiments.recognition import (
    LETTER_SETS,
    SHUFFLED_SPLIT_SEEDS,
    _visual,
)
from pcaif_apps.experiments.sweep import Run
from pcaif_model.data import LetterSplit
from pcaif_model.letter_evidence import cross_fitted
from pcaif_model.pcrnn import PCRNN
from pcaif_model.recognition import accuracy_at, recognize
from pcaif_model.style_fit import fit_style_causes
from pcaif_model.style_mixture import free_runs
from pcaif_model.style_recognition import (
    StyleHypotheses,
    mixture_mean_template,
    nearest_other_style,
)
from pcaif_model.template import Template

__all__ = ["STYLE_GRID", "MEAN_GRID", "QUICK_STYLE_GRID", "QUICK_MEAN_GRID", "style_runs", "split_rows", "chosen_row", "run"]

STYLE_GRID = tuple(itertools.product((1.0, 0.3, 0.1), (0.003, 0.01), (0.5, 0.25)))  # β × v × shrinkage
MEAN_GRID = tuple(itertools.product((0.003, 0.01), (0.75, 0.5, 0.25, 0.0)))  # v × shrinkage
QUICK_STYLE_GRID = tuple(itertools.product((1.0, 0.1), (0.003,), (0.5,)))
QUICK_MEAN_GRID = ((0.003, 0.5),)
CRITERION = "cross-fitted accuracy on the whole letter, then the mean over 25/50/75/100 %"


def style_runs(model: PCRNN, split: LetterSplit) -> np.ndarray:
    """The free runs (N, T, 2) of the causes fitted to each training trajectory."""
    causes = fit_style_causes(model, split.train, split.train_labels).causes
    return free_runs(model, causes, split.train.shape[1])


def chosen_row(rows: list[dict[str, Any]]) -> int:
    """The index of the row the criterion picks (:data:`CRITERION`)."""
    return max(range(len(rows)), key=lambda i: (rows[i]["train_cross_fitted"]["1"],
                                                 float(np.mean(list(rows[i]["train_cross_fitted"].values())))))


def split_rows(model: PCRNN, split: LetterSplit, style_grid: tuple[tuple[float, float, float], ...],
               mean_grid: tuple[tuple[float, float], ...], log: Callable[[str], None]) -> dict[str, Any]:
    """Every setting of both grids scored by cross-fitting on ``split``'s training trajectories,
    with its test accuracy; the chosen row; the template with no network."""
    p, x, y = len(split.letters), split.train, split.train_labels
    runs = style_runs(model, split)
    nearest = {v: nearest_other_style(runs, x, y, v) for v in sorted({v for _, v, _ in style_grid})}
    everyone = np.ones(len(y), dtype=bool)

    def styles(fit: np.ndarray, beta: float, v: float, shrink: float) -> StyleHypotheses:
        return StyleHypotheses.fit(runs[fit], x[fit], y[fit], p, beta, v, shrink, nearest[v] if fit.all() else None)

    rows: list[dict[str, Any]] = []
    for v, shrink in mean_grid:
        def mean_on_held(fit: np.ndarray, held: np.ndarray, v: float = v, s: float = shrink) -> dict[str, float]:
            return mixture_mean_template(runs[fit], x[fit], y[fit], p, v, s).accuracy(x[held], y[held])

        rows.append({"hypotheses": "mixture mean", "prior_variance": v, "shrinkage": shrink,
                     "train_cross_fitted": cross_fitted(mean_on_held, y, p),
                     "test": mixture_mean_template(runs, x, y, p, v, shrink).accuracy(split.test, split.test_labels)})
        log(f"recognition-styles: {rows[-1]}")
    for beta, v, shrink in style_grid:
        def style_on_held(fit: np.ndarray, held: np.ndarray, b: float = beta, v: float = v,
                          s: float = shrink) -> dict[str, float]:
            return styles(fit, b, v, s).accuracy(x[held], y[held])

        rows.append({"hypotheses": "one per style", "beta": beta, "prior_variance": v, "shrinkage": shrink,
                     "train_cross_fitted": cross_fitted(style_on_held, y, p),
                     "test": styles(everyone, beta, v, shrink).accuracy(split.test, split.test_labels)})
        log(f"recognition-styles: {rows[-1]}")
    chosen = chosen_row(rows)
    return {"rows": rows, "chosen": chosen, "styles": rows[chosen]["test"],
            "template": Template.fit(x, y, p).accuracy(split.test, split.test_labels)}


def _split(ctx: Context, letters: str, seed: int | None) -> dict[str, Any]:
    split = ctx.split(tuple(letters), seed)
    mf, src = _visual(ctx, letters, seed)
    assert mf.recognition is not None  # _visual calibrates every model it trains
    t0 = time.perf_counter()
    grids = ctx.size((QUICK_STYLE_GRID, QUICK_MEAN_GRID), (STYLE_GRID, MEAN_GRID))
    out = split_rows(mf.model, split, *grids, ctx.log)
    default = accuracy_at(recognize(mf.model, split.test, mf.recognition), split.test_labels)
    return {"split_seed": seed, "model": src, "default": default, **out, "seconds": time.perf_counter() - t0}


def _shuffled(out: Any, quick: bool, data: str | None, progress: bool, letters: str, seed: int) -> dict[str, Any]:
    """:func:`_split` of one shuffled split, in a sweep's worker (a context made of what it needs)."""
    return _split(Context(out=out, quick=quick, data=data, progress=progress), letters, seed)


def run(ctx: Context) -> dict[str, Any]:
    started = time.perf_counter()
    letters = LETTER_SETS[ctx.size(8, 20)]
    ctx.log(f"recognition-styles: {letters}, file order")
    splits = [_split(ctx, letters, None)]
    runs = [Run(f"split seed {seed}", _shuffled, (ctx.out, ctx.quick, ctx.data, ctx.progress, letters, seed))
            for seed in SHUFFLED_SPLIT_SEEDS]
    splits += ctx.map("recognition-styles splits", runs)
    whole = [s["styles"]["1"] for s in splits]
    numbers = {"letters": letters, "criterion": CRITERION, "splits": splits,
               "robustness": {"max_difference_from_file_order": max(abs(w - whole[0]) for w in whole),
                              "styles_minus_template": [s["styles"]["1"] - s["template"]["1"] for s in splits],
                              "styles_minus_default": [s["styles"]["1"] - s["default"]["1"] for s in splits]}}
    figures = [_figure(ctx, splits, letters)]
    ctx.write_result("recognition_styles", {"numbers": numbers, "figures": figures}, started)
    return numbers


def _figure(ctx: Context, splits: list[dict[str, Any]], letters: str) -> str:
    fig, axes = figure(2, size=3.4)
    names = ["file\norder" if s["split_seed"] is None else f"split\nseed {s['split_seed']}" for s in splits]
    keys = (("styles", "one hypothesis per style (chosen)"), ("default", "the network's hypotheses (default)"),
            ("template", "template, no network"))
    for i, (key, label) in enumerate(keys):
        axes[0, 0].bar(np.arange(len(splits)) + (i - 1) * 0.27, [s[key]["1"] for s in splits], 0.27,
                       color=f"C{i}", label=label)
    axes[0, 0].set_xticks(range(len(splits)), names)
    axes[0, 0].set_ylim(0.9, 1.0)
    axes[0, 0].set_ylabel(f"test accuracy, {len(letters)} letters, whole letter")
    fr = [float(f) for f in splits[0]["styles"]]
    for i, (key, label) in enumerate(keys):
        axes[0, 1].plot(fr, list(splits[0][key].values()), "o-", color=f"C{i}", label=label)
    axes[0, 1].set_xlabel("fraction of the letter seen")
    axes[0, 1].set_ylabel("test accuracy, file order")
    axes[0, 1].legend(fontsize=6)  # the same colours as the bars
    for ax in axes[0]:
        ax.grid(alpha=0.3)
    return save_figure(fig, ctx.path("recognition_styles.png"))
