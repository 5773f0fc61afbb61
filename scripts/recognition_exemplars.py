#!/usr/bin/env python3
"""Recognition by a per-letter mixture of styles with no network: each letter hypothesis is a
mixture whose components are its training trajectories (one style each, the letter's per-step
variances of the template recipe), its free energy −β·log mean_j exp(−Fⱼ/β) (β → 0: the nearest
training trajectory under the precisions; large β: the mean of the components' likelihoods).
β is chosen on the training split by 2-fold cross-fitting (the calibration's score, the mean
accuracy after 25, 50, 75 and 100 %); test accuracies are reported for every β, not used.

    .venv/bin/python scripts/recognition_exemplars.py --json docs/figures/recognition/recognition_exemplars.json
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy.special import logsumexp

from pcaif_model.data import ALPHABET, letter_split, load_character_trajectories
from pcaif_model.jsonio import write_json
from pcaif_model.letter_evidence import accuracy_at_steps, cross_fitted
from pcaif_model.template import Template

BETAS = (1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1000.0)


def mixture_energy(train: np.ndarray, labels: np.ndarray, test: np.ndarray, p: int, beta: float) -> np.ndarray:
    """F (B, p, T) of each letter's mixture of its training trajectories."""
    var = Template.fit(train, labels, p).variance[labels]  # (N, T, k): each component its letter's σ²
    err = train[None] - test[:, None]  # (B, N, T, k)
    comp = np.cumsum(0.5 * np.sum(err ** 2 / var + np.log(var), axis=-1), axis=-1)  # (B, N, T)
    return np.stack([-beta * (logsumexp(-comp[:, labels == c] / beta, axis=1) - np.log(np.sum(labels == c)))
                     for c in range(p)], axis=1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", help="Character Trajectories .mat file (default: the project's)")
    ap.add_argument("--json", help="write the numbers here")
    args = ap.parse_args()
    split = letter_split(load_character_trajectories(args.data), tuple(ALPHABET))
    p, yl = len(split.letters), split.train_labels
    rows = []
    for beta in BETAS:
        cf = cross_fitted(lambda fit, held, beta=beta: accuracy_at_steps(
            mixture_energy(split.train[fit], yl[fit], split.train[held], p, beta), yl[held]), yl, p)
        test = accuracy_at_steps(mixture_energy(split.train, yl, split.test, p, beta), split.test_labels)
        rows.append({"beta": beta, "train_cross_fitted": cf, "mean_cross_fitted": float(np.mean(list(cf.values()))),
                     "test": test})
        print(f"beta {beta:g}: cross-fitted {rows[-1]['mean_cross_fitted']:.4f}, test whole letter {test['1']:.4f}")
    chosen = max(rows, key=lambda r: r["mean_cross_fitted"])
    print(f"chosen on training: beta {chosen['beta']:g}, test {chosen['test']}")
    if args.json:
        write_json(args.json, {"letters": ALPHABET, "split": "file order", "rows": rows, "chosen": chosen})


if __name__ == "__main__":
    main()
