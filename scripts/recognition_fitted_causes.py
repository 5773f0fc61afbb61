#!/usr/bin/env python3
"""Recognition with hypotheses made by the network from causes fitted to each training trajectory
(pcaif_model.style_fit, the shipped 20-letter network, weights fixed; docs/recognition.md).

Each letter hypothesis predicts the network's free run from its letter's causes: from the mean of
the letter's fitted causes (``centre``), or the mean of the free runs from each of them (``mixture
mean``: the mean prediction of the letter's mixture of styles). Precisions and the similarity
cause (size and slant, inferred online, :mod:`pcaif_model.letter_transform`) as the template's
(:mod:`pcaif_model.template`: shrinkage 0.5, floor 1e-2). Each setting is scored on the training
split by 2-fold cross-fitting (the hypotheses from one half of each letter's fitted causes, scored
on the other half); the one of the best mean accuracy over 25/50/75/100 % is reported on the test.

    .venv/bin/python scripts/recognition_fitted_causes.py --out docs/figures/recognition/recognition_fitted_causes.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from pcaif_model.data import ALPHABET, letter_split, load_character_trajectories
from pcaif_model.letter_evidence import (
    SHRINKAGE,
    VARIANCE_FLOOR,
    cross_fitted,
    letter_variance,
)
from pcaif_model.letter_transform import TransformKind, fit_transform
from pcaif_model.models import load_model
from pcaif_model.paths import models_dir
from pcaif_model.style_fit import fit_style_causes
from pcaif_model.style_mixture import component_runs
from pcaif_model.template import Template

SETTINGS = [(how, kind, v) for how in ("centre", "mixture mean")
            for kind, v in ((None, 0.0), (TransformKind.SIMILARITY, 0.003), (TransformKind.SIMILARITY, 0.01))]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", default=None)
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args()
    sp = letter_split(load_character_trajectories(args.data), tuple(ALPHABET))
    p = len(ALPHABET)
    model = load_model(models_dir() / "visual_all.npz", kind="visual").model
    causes = fit_style_causes(model, sp.train, sp.train_labels).causes
    runs = component_runs(model, causes, np.zeros((len(causes), 0, 2)), sp.train.shape[1], 0.0, 0.0)

    def hypotheses(idx: np.ndarray, how: str, kind: TransformKind | None, v: float) -> Template:
        lab = sp.train_labels[idx]
        if how == "centre":
            centres = np.stack([causes[idx][lab == k].mean(0) for k in range(p)])
            means = component_runs(model, centres, np.zeros((p, 0, 2)), sp.train.shape[1], 0.0, 0.0)
        else:
            means = np.stack([runs[idx][lab == k].mean(0) for k in range(p)])
        own = means[lab] if kind is None else fit_transform(means[lab], sp.train[idx], kind, v)
        var = letter_variance(sp.train[idx] - own, lab, p, SHRINKAGE, VARIANCE_FLOOR)
        return Template(means=means, variance=var, transform=kind, prior_variance=v)

    rows = []
    for how, kind, v in SETTINGS:
        cf = cross_fitted(lambda fit, held, how=how, kind=kind, v=v: hypotheses(fit, how, kind, v).accuracy(
            sp.train[held], sp.train_labels[held]), sp.train_labels, p)
        test = hypotheses(np.arange(len(sp.train)), how, kind, v).accuracy(sp.test, sp.test_labels)
        rows.append({"hypotheses": how, "transform": None if kind is None else kind.value, "prior_variance": v,
                     "train_cross_fitted": cf, "train_mean": float(np.mean(list(cf.values()))), "test": test})
        print(rows[-1], flush=True)
    chosen = max(range(len(rows)), key=lambda i: rows[i]["train_mean"])
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"rows": rows, "chosen": chosen}, indent=1))
    print("chosen on training:", rows[chosen])


if __name__ == "__main__":
    main()
