"""Causes that capture style: continuing a test letter from its first half, and recognising it.

After the first ``SEEN`` of 60 steps of a test letter have been seen online and the causes
inferred (:mod:`pcaif_model.continuation`), the network's free run of the rest against the true
rest: the mean distance per step. The default
(:data:`pcaif_apps.experiments.style_mixture.DEFAULT_VARIANT`): one cause vector fitted to each
training trajectory on the one-hot network, its weights fixed (:mod:`pcaif_model.style_fit`), and
the letter continued from the mixture of its letter's fitted causes (:mod:`pcaif_model.style_mixture`:
weights from each component's error on the seen half, each moved to the last seen point and
sized and slanted); its ablations, the same over every letter (inferring it), the mixture over the
style network's learned causes, and the conditional with no network are in
:mod:`pcaif_apps.experiments.style_mixture`. The earlier variants:

- ``one-hot network, told the letter``: the visual network of one-hot causes
  (:func:`pcaif_apps.training.train_visual`), its hidden state corrected towards the prefix (α_h);
- ``style network, told the letter, from the centre``: the network trained with one cause vector
  per training trajectory (:func:`pcaif_apps.style_training.train_style_visual`), causes from the
  letter's centre by the paper's gradient (α_c) while the prefix is seen;
- ``style network, told the letter, from the best learned vector``: the same from the letter's
  learned training vector that best explains the prefix (the RNNPB pre-search);
- ``style network, infers the letter``: the centre variant inside every letter hypothesis, the
  lowest prefix error kept.

References, each told the letter: the letter's training-mean prototype; the same shifted to the
last seen point; the nearest same-letter training trajectory on the seen part, continued and
shifted; the per-step geometric median of the test letters' own rests (an oracle, unshifted).

The inference settings (:data:`INFERENCE_GRID`) are chosen on the training trajectories (their
own continuation; the weights and causes were learned on them, so the score is in-sample).
Recognition: each network's hypotheses (learned precisions, :func:`pcaif_model.recognition.calibrate`)
beside the template with no network.
"""

from __future__ import annotations

import copy
import itertools
import textwrap
import time
from typing import Any, cast

import numpy as np

from pcaif_apps.experiments.context import Context
from pcaif_apps.experiments.figures import figure, save_figure
from pcaif_apps.experiments.paths import ALPHABET_VISUAL_FILE
from pcaif_apps.experiments.style_mixture import (
    DEFAULT_VARIANT,
    EXEMPLAR_VARIANT,
    mixture_variants,
)
from pcaif_apps.experiments.style_motor import style_motor_rows
from pcaif_apps.experiments.style_writing import write_continuations
from pcaif_apps.style_training import StyleTrainingConfig, train_style_visual
from pcaif_apps.training import train_visual
from pcaif_model.continuation import ContinuationSettings, continue_letters
from pcaif_model.data import ALPHABET, LetterSplit
from pcaif_model.models import ModelFile, load_model
from pcaif_model.paths import default_model
from pcaif_model.recognition import accuracy_at, calibrate, recognize
from pcaif_model.style import StyleCauses, continuation_distance
from pcaif_model.style_fit import fit_style_causes
from pcaif_model.style_mixture import MixtureSettings
from pcaif_model.template import Template
from pcaif_model.training_config import ALPHABET_VISUAL, VisualTrainingConfig

__all__ = ["run", "references", "SEEN", "INFERENCE_GRID", "STYLE_ALPHA_C"]

SEEN = 30
QUICK_VISUAL = VisualTrainingConfig(iterations=1000, n_hidden=100, halve_every=500, seed=0)
# the per-trajectory causes' rate while training, (quick a, b, c; 20 letters), chosen on training
# MSE (docs/style.md): on a, b, c 3 beat 30; on 20 letters 3 oscillated (MSE 0.51–0.53 at
# iterations 1400–1800, the one-hot network 0.31), 1 follows the one-hot network's curve
STYLE_ALPHA_C = (3.0, 1.0)
INFERENCE_GRID = {"alpha_h": (0.0, 0.03, 0.1, 0.3), "alpha_c": (0.0, 0.1, 1.0), "presentations": (1, 3)}


def _geometric_median(x: np.ndarray, iterations: int = 300) -> np.ndarray:
    """Per-step geometric median (T, 2) of trajectories (N, T, 2), Weiszfeld's iteration."""
    y = x.mean(axis=0)
    for _ in range(iterations):
        w = 1.0 / np.maximum(np.linalg.norm(x - y, axis=-1), 1e-12)
        y = (w[..., None] * x).sum(axis=0) / w.sum(axis=0)[..., None]
    return cast(np.ndarray, y)


def references(split: LetterSplit, seen: int = SEEN) -> dict[str, np.ndarray]:
    """Each reference's continuation distance per test trajectory (B,)."""
    test, labels = split.test, split.test_labels
    rest, last = test[:, seen:], test[:, seen - 1:seen]
    p = len(split.letters)
    protos = np.stack([split.train[split.train_labels == c].mean(axis=0) for c in range(p)])[labels]
    nearest = np.empty_like(test)
    for i, (traj, c) in enumerate(zip(test, labels)):
        own = split.train[split.train_labels == c]
        nearest[i] = own[np.linalg.norm(own[:, :seen] - traj[:seen], axis=-1).mean(axis=1).argmin()]
    medians = {c: _geometric_median(rest[labels == c]) for c in range(p)}
    return {
        "prototype": continuation_distance(protos[:, seen:], rest),
        "prototype, shifted to the last seen point": continuation_distance(protos[:, seen:] - protos[:, seen - 1:seen] + last, rest),
        "nearest training trajectory, continued and shifted": continuation_distance(
            nearest[:, seen:] - nearest[:, seen - 1:seen] + last, rest),
        "geometric median of the test rests (oracle)": continuation_distance(np.stack([medians[c] for c in labels]), rest),
    }


def _models(ctx: Context, split: LetterSplit) -> tuple[ModelFile, ModelFile, dict[str, Any]]:
    """(one-hot network, style network, provenance): full runs take the shipped 20-letter model as
    the one-hot network and train the style network with its recipe."""
    cfg = ctx.size(QUICK_VISUAL, ALPHABET_VISUAL)
    alpha_c = ctx.size(*STYLE_ALPHA_C)
    prov: dict[str, Any] = {"recipe": cfg.__dict__, "style_alpha_c": alpha_c}
    t0 = time.perf_counter()
    if not ctx.quick and ALPHABET_VISUAL_FILE.is_file():
        onehot = load_model(ALPHABET_VISUAL_FILE, kind="visual")
        prov["one_hot"] = str(ALPHABET_VISUAL_FILE)
    elif ctx.quick and tuple(split.letters) == ("a", "b", "c"):
        onehot = copy.copy(ctx.quick_models(split.letters)[0])  # the run's quick visual model (the model cache's)
        prov["one_hot"] = "the quick a, b, c visual model (Context.quick_models)"
    else:
        onehot, _ = train_visual(split, cfg, progress=ctx.progress)
        prov["one_hot"] = "trained here"
    onehot.style = StyleCauses(causes=onehot.model.one_hot(split.train_labels), labels=split.train_labels)  # its causes: the labels
    ctx.log("style: training the style network")
    style, met = train_style_visual(split, StyleTrainingConfig(cfg, alpha_c), progress=ctx.progress)
    prov.update({"style_final_mse": met["final_mse"], "style_cause_spread": float(np.mean(met["cause_spread"])),
                 "training_seconds": time.perf_counter() - t0})
    return onehot, style, prov


def _choose(mf: ModelFile, split: LetterSplit, alpha_c: tuple[float, ...], search: bool) -> dict[str, Any]:
    """The inference settings of the lowest mean continuation distance on the training trajectories."""
    steps = split.train.shape[1]
    grid = []
    for ah, ac, pres in itertools.product(INFERENCE_GRID["alpha_h"], alpha_c, INFERENCE_GRID["presentations"]):
        if ac == 0.0 and pres > 1:
            continue  # without cause updates another presentation changes nothing
        s = ContinuationSettings(alpha_h=float(ah), alpha_c=float(ac), presentations=int(pres), search=search)
        pred, _, _ = continue_letters(mf, split.train[:, :SEEN], steps, s, split.train_labels)
        d = continuation_distance(pred, split.train[:, SEEN:])
        grid.append({"alpha_h": ah, "alpha_c": ac, "presentations": pres,
                     "train_distance": float(d.mean()) if np.isfinite(d).all() else float("inf")})
    best = min(grid, key=lambda g: g["train_distance"])
    return {"settings": {**{k: best[k] for k in ("alpha_h", "alpha_c", "presentations")}, "search": search},
            "train_distance": best["train_distance"],
            "grid": grid}


def run(ctx: Context) -> dict[str, Any]:
    started = time.perf_counter()
    letters = ctx.size("abc", ALPHABET)
    split = ctx.split(tuple(letters))
    steps = split.test.shape[1]
    rest = split.test[:, SEEN:]
    refs = references(split)
    onehot, style, prov = _models(ctx, split)
    variants: dict[str, Any] = {}
    examples: dict[str, np.ndarray] = {}
    centre = "style network, told the letter, from the centre"
    for name, mf, told, acs, search in (("one-hot network, told the letter", onehot, True, (0.0,), False),
                                        (centre, style, True, INFERENCE_GRID["alpha_c"], False),
                                        ("style network, told the letter, from the best learned vector", style, True,
                                         INFERENCE_GRID["alpha_c"], True),
                                        ("style network, infers the letter", style, False, INFERENCE_GRID["alpha_c"], False)):
        ctx.log(f"style: {name}")
        chosen = _choose(mf, split, acs, search) if told else variants[centre]["choice"]
        s = ContinuationSettings(**chosen["settings"])
        pred, _, used = continue_letters(mf, split.test[:, :SEEN], steps, s, split.test_labels if told else None)
        d = continuation_distance(pred, rest)
        variants[name] = {"distance": float(d.mean()), "choice": chosen,
                          "letter_accuracy_from_the_prefix": float(np.mean(used == split.test_labels))}
        examples[name] = pred
    ctx.log("style: fitting the one-hot network's causes to each training trajectory")
    fitted = fit_style_causes(onehot.model, split.train, split.train_labels)
    variants = {**mixture_variants(ctx, split, onehot, style, fitted, SEEN, examples), **variants}
    ctx.log("style: the motor network writes the default's continuation through the arm")
    motor = ctx.quick_models(split.letters)[1] if ctx.quick else load_model(default_model("motor", letters), kind="motor")
    writing = write_continuations(motor, ctx.arm(motor), split, SEEN, examples[DEFAULT_VARIANT])
    writing["style causes passed to the motor network"] = style_motor_rows(
        ctx, split, SEEN, onehot, fitted, MixtureSettings(**variants[DEFAULT_VARIANT]["choice"]["settings"]), motor,
        examples[DEFAULT_VARIANT])
    recognition = {"template": Template.fit(split.train, split.train_labels, len(letters)).accuracy(split.test, split.test_labels)}
    for name, mf in (("one-hot network", onehot), ("style network", style)):
        cal = mf.recognition or calibrate(mf.model, split.train, split.train_labels)
        recognition[name] = accuracy_at(recognize(mf.model, split.test, cal), split.test_labels)
    shifted = float(refs["prototype, shifted to the last seen point"].mean())
    numbers = {"letters": letters, "seen_steps": SEEN, "steps": steps, "models": prov,
               "references": {k: float(v.mean()) for k, v in refs.items()}, "variants": variants,
               "default": DEFAULT_VARIANT,
               "best_told": min(variants[k]["distance"] for k in variants if "told" in k) / shifted - 1.0,
               "default_against_the_shifted_prototype": variants[DEFAULT_VARIANT]["distance"] / shifted - 1.0,
               "recognition": recognition, "writing": writing}
    figures = [_figure(ctx, split, examples, refs)]
    ctx.write_result("style", {"numbers": numbers, "figures": figures}, started)
    return numbers


def _figure(ctx: Context, split: LetterSplit, examples: dict[str, np.ndarray], refs: dict[str, np.ndarray]) -> str:
    """One test letter per panel (the first of four letters): seen half, true rest, the shifted
    prototype's, the conditional with no network's and the networks' continuations (the default
    and the one-hot network whose state follows the seen half; the JSON has every variant)."""
    p = len(split.letters)
    fig, axes = figure(min(p, 4) + 1, size=3.0)  # the last panel holds the legend
    protos = np.stack([split.train[split.train_labels == c].mean(axis=0) for c in range(p)])
    for col, c in enumerate(range(0, p, max(p // 4, 1))[:4]):
        i = int(np.flatnonzero(split.test_labels == c)[0])
        traj, ax = split.test[i], axes[0, col]
        shifted = protos[c, SEEN:] - protos[c, SEEN - 1] + traj[SEEN - 1]
        ax.plot(traj[:SEEN, 0], traj[:SEEN, 1], "k-", lw=2, label="seen (first half)")
        ax.plot(traj[SEEN - 1:, 0], traj[SEEN - 1:, 1], "k:", lw=2, label="true second half")
        ax.plot(shifted[:, 0], shifted[:, 1], color="0.6", label="prototype, shifted")
        for k, name in enumerate((DEFAULT_VARIANT, EXEMPLAR_VARIANT, "one-hot network, told the letter")):
            ax.plot(examples[name][i, :, 0], examples[name][i, :, 1], color=f"C{k}", label=name)
        ax.set_aspect("equal")
        ax.set_title(f"test letter {split.letters[c]}", fontsize=9)
    legend = axes[0, -1]
    legend.axis("off")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    legend.legend(handles, [textwrap.fill(t, 34) for t in labels], loc="center", fontsize=6, frameon=False)
    return save_figure(fig, ctx.path("style_continuation.png"))
