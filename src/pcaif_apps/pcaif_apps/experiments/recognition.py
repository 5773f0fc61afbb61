"""Recognition of the whole alphabet: accuracy against the number of letters (3, 8, 20) and
against the fraction of each test letter seen (25, 50, 75, 100 % of each recording's duration, one
presentation, online), for each variant of hidden-cause inference, beside the recognizers with no
network on the same split (:mod:`~pcaif_apps.experiments.recognition_references`: the template,
DTW and Euclidean 1-NN); the sensitivity to α_h; the confusion matrix at the largest letter count;
the default, the template and DTW on the file-order split and on shuffled splits
(:data:`SHUFFLED_SPLIT_SEEDS`, a visual model trained on each with the same recipe).

Variants (:mod:`pcaif_model.recognition`, :func:`pcaif_model.cause_inference.infer_causes`):

- ``gradient``: the paper's, causes from uniform, gradient descent with (α_h, α_c) chosen on the
  training split, one presentation (early recognition) and five (the paper's protocol);
- ``hypotheses, unit precision``: one clamped copy per letter, plain sum of squared errors;
- ``hypotheses + cause gradient``: learned precisions, each copy's causes also move (α_c = 0.1);
- ``hypotheses, learned precision``: the default of ``pcaif infer`` and of the visual node.

Every choice (rates, precisions, temperature) is made on the training split; test trajectories
are only classified. The training accuracies reported are cross-fitted (chosen or fitted on one
half of each letter's training trajectories, scored on the other half); the network's weights
saw all of them, so only the template's is out of sample in every respect.
"""

from __future__ import annotations

import time
from dataclasses import asdict
from typing import Any, cast

import numpy as np

from pcaif_apps.experiments.cache import CACHE
from pcaif_apps.experiments.context import Context
from pcaif_apps.experiments.figures import figure, save_figure
from pcaif_apps.experiments.paths import ALPHABET_VISUAL_FILE, DEFAULT_VISUAL
from pcaif_apps.experiments.recognition_references import references
from pcaif_apps.experiments.sweep import Run
from pcaif_apps.infer import recognition_metrics
from pcaif_apps.training import ALPHABET_VISUAL, VisualTrainingConfig, train_visual
from pcaif_model.cause_inference import infer_causes
from pcaif_model.data import ALPHABET, LetterSplit
from pcaif_model.letter_evidence import SHRINKAGE, folds
from pcaif_model.models import ModelFile, load_model
from pcaif_model.recognition import (
    ALPHA_H_GRID,
    EARLY_FRACTIONS,
    RecognitionCalibration,
    accuracy_at,
    calibrate,
    recognize,
)

LETTER_SETS = {3: "abc", 8: "abcdeghl", 20: ALPHABET}
QUICK_RECOGNITION_VISUAL = VisualTrainingConfig(iterations=600, n_hidden=100, halve_every=300, seed=0, precision="float32")
GRADIENT_GRID = {"alpha_h": (0.001, 0.01, 0.1), "alpha_c": (0.01, 0.1, 1.0, 10.0)}
CAUSE_GRADIENT_ALPHA_C = 0.1
SHUFFLED_SPLIT_SEEDS = (1, 2)


def _visual(ctx: Context, letters: str, split_seed: int | None) -> tuple[ModelFile, dict[str, Any]]:
    """The visual model for ``letters``: full runs use the shipped model when one has exactly these
    letters and the file-order split; otherwise one is trained here with the shipped alphabet
    model's recipe (quick runs: a small recipe), calibrated on its training split."""
    path = {"abc": DEFAULT_VISUAL, ALPHABET: ALPHABET_VISUAL_FILE}.get(letters)
    if not ctx.quick and split_seed is None and path is not None and path.is_file():
        mf = load_model(path, kind="visual")
        if "".join(mf.letters) == letters and mf.recognition is not None:
            return mf, {"source": str(path)}
    key = ("recognition_visual", ctx.quick, ctx.data, letters, split_seed)
    if key not in CACHE:
        cfg = QUICK_RECOGNITION_VISUAL if ctx.quick else ALPHABET_VISUAL
        split = ctx.split(tuple(letters), split_seed)
        t0 = time.perf_counter()
        mf, met = train_visual(split, cfg, progress=ctx.progress)
        mf.recognition = calibrate(mf.model, split.train, split.train_labels)
        CACHE[key] = (mf, {"source": "trained here", "training": asdict(cfg), "final_mse": met["final_mse"],
                            "seconds": time.perf_counter() - t0})
    return cast(tuple[ModelFile, dict[str, Any]], CACHE[key])


def _gradient_grid(model: Any, split: LetterSplit, presentations: int) -> list[dict[str, Any]]:
    """Every (α_h, α_c) of the grid on every training trajectory: right or wrong, belief in the truth."""
    out = []
    for ah in GRADIENT_GRID["alpha_h"]:
        for ac in GRADIENT_GRID["alpha_c"]:
            final = infer_causes(model, split.train, ah, ac, presentations)[-1, :, -1]
            out.append({"alpha_h": ah, "alpha_c": ac, "right": final.argmax(-1) == split.train_labels,
                        "belief": final[np.arange(len(split.train_labels)), split.train_labels]})
    return out


def _choose(grid: list[dict[str, Any]], rows: np.ndarray) -> dict[str, Any]:
    """The grid point of the best accuracy on ``rows``, ties broken by the larger mean belief."""
    return max(grid, key=lambda g: (float(np.mean(g["right"][rows])), float(np.mean(g["belief"][rows]))))


def _cross_fitted_gradient(grid: list[dict[str, Any]], split: LetterSplit) -> float:
    """The rates chosen on one half of each letter's training trajectories, scored on the other."""
    halves = folds(split.train_labels, len(split.letters))
    right = sum(int(_choose(grid, fit)["right"][held].sum()) for fit, held in (halves, halves[::-1]))
    return right / len(split.train_labels)


def variants(mf: ModelFile, split: LetterSplit) -> dict[str, Any]:
    """Every variant's test metrics and, where it can be cross-fitted, its training accuracy."""
    model, cal = mf.model, mf.recognition
    assert cal is not None
    out = {}
    for name, pres in (("gradient, 1 presentation", 1), ("gradient, 5 presentations", 5)):
        grid = _gradient_grid(model, split, pres)
        sel = _choose(grid, np.ones(len(split.train_labels), dtype=bool))
        hist = infer_causes(model, split.test, sel["alpha_h"], sel["alpha_c"], pres)
        res = recognition_metrics(hist[-1], split.test_labels, mf.letters)
        out[name] = _row(res, _cross_fitted_gradient(grid, split),
                         {"alpha_h": sel["alpha_h"], "alpha_c": sel["alpha_c"], "presentations": pres})
    unit = RecognitionCalibration.unit(model.config.n_causes, split.test.shape[1], model.config.n_out, cal.alpha_h)
    for name, c, ac in (("hypotheses, unit precision", unit, 0.0),
                        ("hypotheses + cause gradient", cal, CAUSE_GRADIENT_ALPHA_C),
                        ("hypotheses, learned precision", cal, 0.0)):
        res = recognition_metrics(recognize(model, split.test, c, alpha_c=ac), split.test_labels, mf.letters)
        # only the learned precisions were chosen by cross-fitting; the other two fit nothing to score
        train = cal.info["selected"]["accuracy"]["1"] if name == "hypotheses, learned precision" else None
        out[name] = _row(res, train, {"alpha_h": c.alpha_h, "alpha_c": ac, "temperature": c.temperature})
    return out


def alpha_h_sensitivity(mf: ModelFile, split: LetterSplit) -> list[dict[str, Any]]:
    """For every α_h of the calibration's grid (shrinkage 0.5): its cross-fitted training accuracy
    (the calibration's score) and the test accuracy with σ², β fitted at that α_h (reported, not used)."""
    assert mf.recognition is not None
    search = {(r["alpha_h"], r["shrinkage"]): r for r in mf.recognition.info["search"]}
    out = []
    for ah in ALPHA_H_GRID:
        cal = calibrate(mf.model, split.train, split.train_labels, alpha_h=(ah,), shrinkage=(SHRINKAGE,))
        test = accuracy_at(recognize(mf.model, split.test, cal), split.test_labels)
        scored = search.get((ah, SHRINKAGE), cal.info["selected"])
        out.append({"alpha_h": ah, "train_cross_fitted": scored["accuracy"], "test": test,
                    "chosen": bool(ah == mf.recognition.alpha_h)})
    return out


def _row(res: dict[str, Any], train_accuracy: float | None, settings: dict[str, Any]) -> dict[str, Any]:
    return {"accuracy": res["accuracy"], "accuracy_at": res["accuracy_at"], "train_accuracy_cross_fitted": train_accuracy,
            "mean_true_belief": res["mean_true_belief"], "settings": settings, "confusion": res["confusion"]}


def _split_row(ctx: Context, letters: str, seed: int | None, default: dict[str, Any] | None = None,
               refs: dict[str, Any] | None = None) -> dict[str, Any]:
    """The default, the template and DTW on one split (``seed`` None: file order)."""
    split = ctx.split(tuple(letters), seed)
    mf, src = _visual(ctx, letters, seed)
    assert mf.recognition is not None  # _visual calibrates every model it trains
    acc = default["accuracy_at"] if default is not None else accuracy_at(recognize(mf.model, split.test, mf.recognition),
                                                                         split.test_labels)
    refs = refs if refs is not None else references(split)
    return {"split_seed": seed, "model": src, "default": acc, "template": refs["template"], "dtw": refs["dtw"],
            "template_train_cross_fitted": refs["template_train_cross_fitted"],
            "default_train_cross_fitted": mf.recognition.info["selected"]["accuracy"]}


def run(ctx: Context) -> dict[str, Any]:
    started = time.perf_counter()
    counts = ctx.size((3, 8), (3, 8, 20))
    rows: list[dict[str, Any]] = []
    figures: list[str] = []
    for n in counts:
        letters = LETTER_SETS[n]
        split = ctx.split(tuple(letters))
        mf, src = _visual(ctx, letters, None)
        ctx.log(f"recognition: {n} letters")
        rows.append({"letters": letters, "model": src, "variants": variants(mf, split), "references": references(split)})
    largest = rows[-1]
    letters_l = str(largest["letters"])
    mf_l, _ = _visual(ctx, letters_l, None)
    sensitivity = alpha_h_sensitivity(mf_l, ctx.split(tuple(letters_l)))
    splits = _splits(ctx, letters_l, _split_row(ctx, letters_l, None, largest["variants"]["hypotheses, learned precision"],
                                                  largest["references"]))
    figures += _figures(ctx, rows)
    numbers = {"rows": rows, "splits": splits, "robustness": _robustness(letters_l, splits), "alpha_h_sensitivity": sensitivity,
               "fractions": list(EARLY_FRACTIONS)}
    ctx.write_result("recognition", {"numbers": numbers, "figures": figures}, started)
    return numbers


def _splits(ctx: Context, letters: str, file_order: dict[str, Any]) -> list[dict[str, Any]]:
    """The file-order row, then one per shuffled split (a visual model trained and calibrated on
    each; ``--jobs`` trains them in parallel)."""
    ctx.log(f"recognition: {letters}, split seeds {', '.join(map(str, SHUFFLED_SPLIT_SEEDS))}")
    runs = [Run(f"split seed {seed}", _shuffled_split_row, (ctx.out, ctx.quick, ctx.data, ctx.progress, letters, seed))
            for seed in SHUFFLED_SPLIT_SEEDS]
    return [file_order, *ctx.map("recognition splits", runs)]


def _shuffled_split_row(out: Any, quick: bool, data: str | None, progress: bool, letters: str, seed: int) -> dict[str, Any]:
    """:func:`_split_row` of one shuffled split, in a sweep's worker (a context made of what it needs)."""
    return _split_row(Context(out=out, quick=quick, data=data, progress=progress), letters, seed)


def _robustness(letters: str, splits: list[dict[str, Any]]) -> dict[str, Any]:
    file_order = splits[0]["default"]["1"]
    return {"letters": letters, "max_difference_from_file_order": max(abs(s["default"]["1"] - file_order) for s in splits),
            "default_minus_template": [s["default"]["1"] - s["template"]["1"] for s in splits]}


def run_splits(ctx: Context) -> dict[str, Any]:
    """Only the default, the template and DTW on the file-order split and the shuffled splits, at
    the largest letter count (the part of ``recognition`` that trains a visual model per split);
    ``recognition_splits.json`` and a figure."""
    started = time.perf_counter()
    letters = LETTER_SETS[ctx.size(8, 20)]
    splits = _splits(ctx, letters, _split_row(ctx, letters, None))
    numbers = {"splits": splits, "robustness": _robustness(letters, splits), "fractions": list(EARLY_FRACTIONS)}
    figures = [_splits_figure(ctx, splits, letters)]
    ctx.write_result("recognition_splits", {"numbers": numbers, "figures": figures}, started)
    return numbers


def _splits_figure(ctx: Context, splits: list[dict[str, Any]], letters: str) -> str:
    fig, axes = figure(1, size=3.6)
    ax = axes[0, 0]
    names = ["file order" if s["split_seed"] is None else f"split seed {s['split_seed']}" for s in splits]
    for i, (key, label) in enumerate((("default", "hypotheses (default)"), ("template", "template, no network"),
                                      ("dtw", "DTW 1-NN"))):
        ax.bar(np.arange(len(splits)) + (i - 1) * 0.27, [s[key]["1"] for s in splits], 0.27, color=f"C{i}", label=label)
    ax.set_xticks(range(len(splits)), names)
    ax.set_ylim(0.9, 1.0)
    ax.set_ylabel(f"test accuracy, {len(letters)} letters, whole letter")
    ax.legend(fontsize=6)
    ax.grid(alpha=0.3, axis="y")
    return save_figure(fig, ctx.path("recognition_splits.png"))


REFERENCE_STYLES = (("template", "k-", "template (no network)"), ("dtw", "k--", "DTW 1-NN"),
                    ("euclidean", "k:", "Euclidean 1-NN"))


def _figures(ctx: Context, rows: list[dict[str, Any]]) -> list[str]:
    out = []
    fig, axes = figure(2, size=3.4)
    names = list(rows[0]["variants"])
    counts = [len(r["letters"]) for r in rows]
    for i, name in enumerate(names):
        axes[0, 0].plot(counts, [r["variants"][name]["accuracy"] for r in rows], "o-", color=f"C{i}", label=name)
    for ref, style, label in REFERENCE_STYLES:
        axes[0, 0].plot(counts, [r["references"][ref]["1"] for r in rows], style, label=label)
    axes[0, 0].plot(counts, [1.0 / c for c in counts], color="grey", lw=0.8, label="chance")
    axes[0, 0].set_xlabel("letters")
    axes[0, 0].set_ylabel("test accuracy (whole letter seen)")
    axes[0, 0].set_xticks(counts, [str(c) for c in counts])
    last = rows[-1]
    fr = [float(k) for k in last["variants"][names[0]]["accuracy_at"]]
    for i, name in enumerate(names):
        axes[0, 1].plot(fr, list(last["variants"][name]["accuracy_at"].values()), "o-", color=f"C{i}")
    for ref, style, _ in REFERENCE_STYLES:
        axes[0, 1].plot(fr, list(last["references"][ref].values()), style)
    axes[0, 1].set_xlabel("fraction of the letter seen")
    axes[0, 1].set_ylabel(f"test accuracy, {len(last['letters'])} letters")
    for ax in axes[0]:
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=6)
    out.append(save_figure(fig, ctx.path("recognition_accuracy.png")))
    conf = np.array(last["variants"]["hypotheses, learned precision"]["confusion"])
    fig, axes = figure(1, size=4.2)
    ax = axes[0, 0]
    ax.imshow(conf / np.maximum(conf.sum(1, keepdims=True), 1), cmap="Blues", vmin=0, vmax=1)
    ticks = range(len(last["letters"]))
    ax.set_xticks(ticks, list(last["letters"]))
    ax.set_yticks(ticks, list(last["letters"]))
    ax.set_xlabel("recognised")
    ax.set_ylabel("written (test trajectories)")
    for (i, j), v in np.ndenumerate(conf):
        if v:
            ax.text(j, i, str(v), ha="center", va="center", fontsize=5, color="white" if i == j else "black")
    ax.set_title(f"hypotheses, learned precision: {np.trace(conf) / conf.sum():.3f}", fontsize=8)
    out.append(save_figure(fig, ctx.path("recognition_confusion.png")))
    return out
