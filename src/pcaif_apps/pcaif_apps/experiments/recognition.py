"""Recognition of the whole alphabet: accuracy against the number of letters (3, 8, 20) and
against the fraction of each test letter seen (25, 50, 75, 100 %, one presentation, online), for
each variant of hidden-cause inference, beside the DTW and Euclidean 1-NN classifiers on the same
split (training trajectories as references); confusion matrix at the largest letter count; the
default on a shuffled split (``split_seed``) against the file-order split.

Variants (:mod:`pcaif_model.recognition`, :func:`pcaif_model.cause_inference.infer_causes`):

- ``gradient``: the paper's, causes from uniform, gradient descent with (α_h, α_c) chosen on the
  training split, one presentation (early recognition) and five (the paper's protocol);
- ``hypotheses, unit precision``: one clamped copy per letter, plain sum of squared errors;
- ``hypotheses + cause gradient``: learned precisions, each copy's causes also move (α_c = 0.1);
- ``hypotheses, learned precision``: the default of ``pcaif infer`` and of the visual node.

Every choice (rates, precisions, temperature) is made on the training split; test trajectories
are only classified.
"""

from __future__ import annotations

import time
from dataclasses import asdict
from typing import Any, Optional, cast

import numpy as np
from dtaidistance import dtw_ndim

from pcaif_model.data import ALPHABET, LetterSplit, letter_split
from pcaif_apps.experiments.cache import CACHE
from pcaif_apps.experiments.context import Context
from pcaif_apps.experiments.figures import figure, save_figure
from pcaif_apps.experiments.paths import ALPHABET_VISUAL_FILE, DEFAULT_VISUAL
from pcaif_apps.infer import recognition_metrics
from pcaif_model.models import ModelFile, load_model
from pcaif_model.recognition import EARLY_FRACTIONS, RecognitionCalibration, accuracy_at, calibrate, recognize
from pcaif_model.cause_inference import infer_causes, select_inference_rates
from pcaif_apps.training import ALPHABET_VISUAL, VisualTrainingConfig, train_visual

LETTER_SETS = {3: "abc", 8: "abcdeghl", 20: ALPHABET}
QUICK_RECOGNITION_VISUAL = VisualTrainingConfig(iterations=600, n_hidden=100, halve_every=300, seed=0, precision="float32")
GRADIENT_GRID = {"alpha_h": (0.001, 0.01, 0.1), "alpha_c": (0.01, 0.1, 1.0, 10.0)}
CAUSE_GRADIENT_ALPHA_C = 0.1
SHUFFLED_SPLIT_SEED = 1


def _visual(ctx: Context, letters: str, split_seed: Optional[int]) -> tuple[ModelFile, dict[str, Any]]:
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
        split = letter_split(ctx.dataset(), tuple(letters), seed=split_seed)
        t0 = time.perf_counter()
        mf, met = train_visual(split, cfg, progress=ctx.progress)
        mf.recognition = calibrate(mf.model, split.train, split.train_labels)
        CACHE[key] = (mf, {"source": "trained here", "training": asdict(cfg), "final_mse": met["final_mse"],
                            "seconds": time.perf_counter() - t0})
    return cast(tuple[ModelFile, dict[str, Any]], CACHE[key])


def nearest_neighbour(split: LetterSplit, fractions: tuple[float, ...] = EARLY_FRACTIONS) -> dict[str, Any]:
    """1-NN accuracy of the test prefixes among the training prefixes of the same length: DTW
    (dtaidistance, 2-D) and Euclidean."""
    out: dict[str, Any] = {"dtw": {}, "euclidean": {}}
    steps = split.train.shape[1]
    for f in fractions:
        t = max(int(round(f * steps)), 1)
        train = np.ascontiguousarray(split.train[:, :t], dtype=np.double)
        test = np.ascontiguousarray(split.test[:, :t], dtype=np.double)
        dtw = np.array([[dtw_ndim.distance_fast(a, b) for b in train] for a in test])
        euc = np.linalg.norm((test[:, None] - train[None]).reshape(len(test), len(train), -1), axis=-1)
        out["dtw"][f"{f:g}"] = float(np.mean(split.train_labels[dtw.argmin(1)] == split.test_labels))
        out["euclidean"][f"{f:g}"] = float(np.mean(split.train_labels[euc.argmin(1)] == split.test_labels))
    return out


def variants(mf: ModelFile, split: LetterSplit) -> dict[str, Any]:
    """Every variant's test metrics and its training-split accuracy (its selection score)."""
    model, cal = mf.model, mf.recognition
    assert cal is not None
    out = {}
    sel1 = select_inference_rates(model, split.train, split.train_labels, 1, GRADIENT_GRID)
    sel5 = select_inference_rates(model, split.train, split.train_labels, 5, GRADIENT_GRID)
    for name, sel, pres in (("gradient, 1 presentation", sel1, 1), ("gradient, 5 presentations", sel5, 5)):
        hist = infer_causes(model, split.test, sel["alpha_h"], sel["alpha_c"], pres)
        res = recognition_metrics(hist[-1], split.test_labels, mf.letters)
        best = max(sel["grid"], key=lambda r: (r["accuracy"], r["belief"]))
        out[name] = _row(res, best["accuracy"], {"alpha_h": sel["alpha_h"], "alpha_c": sel["alpha_c"], "presentations": pres})
    unit = RecognitionCalibration.unit(model.config.n_causes, split.test.shape[1], model.config.n_out, cal.alpha_h)
    for name, c, ac in (("hypotheses, unit precision", unit, 0.0),
                        ("hypotheses + cause gradient", cal, CAUSE_GRADIENT_ALPHA_C),
                        ("hypotheses, learned precision", cal, 0.0)):
        train_acc = float(np.mean(recognize(model, split.train, c, alpha_c=ac)[:, -1].argmax(-1) == split.train_labels))
        res = recognition_metrics(recognize(model, split.test, c, alpha_c=ac), split.test_labels, mf.letters)
        out[name] = _row(res, train_acc, {"alpha_h": c.alpha_h, "alpha_c": ac, "temperature": c.temperature})
    out["hypotheses, learned precision"]["train_accuracy_cross_fitted"] = cal.info["selected"]["accuracy"]["1"]
    return out


def _row(res: dict[str, Any], train_accuracy: float, settings: dict[str, Any]) -> dict[str, Any]:
    return {"accuracy": res["accuracy"], "accuracy_at": res["accuracy_at"], "train_accuracy": train_accuracy,
            "mean_true_belief": res["mean_true_belief"], "settings": settings, "confusion": res["confusion"]}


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
        rows.append({"letters": letters, "model": src, "variants": variants(mf, split), "references": nearest_neighbour(split)})
    largest = rows[-1]
    letters_l = str(largest["letters"])
    shuffled_split = letter_split(ctx.dataset(), tuple(letters_l), seed=SHUFFLED_SPLIT_SEED)
    mf_s, src_s = _visual(ctx, letters_l, SHUFFLED_SPLIT_SEED)
    assert mf_s.recognition is not None  # _visual calibrates every model it trains
    acc_s = accuracy_at(recognize(mf_s.model, shuffled_split.test, mf_s.recognition), shuffled_split.test_labels)
    default = largest["variants"]["hypotheses, learned precision"]
    shuffled = {"split_seed": SHUFFLED_SPLIT_SEED, "letters": letters_l, "model": src_s, "accuracy_at": acc_s,
                "file_order_accuracy": default["accuracy"],
                "difference": abs(acc_s["1"] - default["accuracy"])}
    figures += _figures(ctx, rows)
    numbers = {"rows": rows, "shuffled_split": shuffled, "fractions": list(EARLY_FRACTIONS)}
    ctx.write_result("recognition", {"numbers": numbers, "figures": figures}, started)
    return numbers


def _figures(ctx: Context, rows: list[dict[str, Any]]) -> list[str]:
    out = []
    fig, axes = figure(2, size=3.4)
    names = list(rows[0]["variants"])
    counts = [len(r["letters"]) for r in rows]
    for i, name in enumerate(names):
        axes[0, 0].plot(counts, [r["variants"][name]["accuracy"] for r in rows], "o-", color=f"C{i}", label=name)
    for j, ref in enumerate(("dtw", "euclidean")):
        axes[0, 0].plot(counts, [r["references"][ref]["1"] for r in rows], "k" + ("--" if j == 0 else ":"),
                        label=f"{ref} 1-NN")
    axes[0, 0].plot(counts, [1.0 / c for c in counts], color="grey", lw=0.8, label="chance")
    axes[0, 0].set_xlabel("letters")
    axes[0, 0].set_ylabel("test accuracy (whole letter seen)")
    axes[0, 0].set_xticks(counts, [str(c) for c in counts])
    last = rows[-1]
    fr = [float(k) for k in last["variants"][names[0]]["accuracy_at"]]
    for i, name in enumerate(names):
        axes[0, 1].plot(fr, list(last["variants"][name]["accuracy_at"].values()), "o-", color=f"C{i}")
    for j, ref in enumerate(("dtw", "euclidean")):
        axes[0, 1].plot(fr, list(last["references"][ref].values()), "k" + ("--" if j == 0 else ":"))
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
