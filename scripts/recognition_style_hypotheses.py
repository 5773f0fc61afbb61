#!/usr/bin/env python3
"""Recognition by the network with one hypothesis per style (docs/recognition.md): on the shipped
20-letter network, weights fixed, one cause vector fitted to each training trajectory
(pcaif_model.style_fit); each letter's evidence is the soft minimum over its styles of their free
energies, F_k(t) = −(1/β)·log mean_j exp(−β·F_j(t)), each style's hypothesis the network's free run
from its causes, with the size-and-slant cause (similarity, v) inferred online inside it
(pcaif_model.letter_transform). The variances are each letter's errors of its fitting trajectories
under their nearest other style of the letter (their own would fit them too well), shrunk as the
template's (shrinkage, floor 1e-2). Beside it, the mixture's mean hypothesis of
scripts/recognition_fitted_causes.py (0.9775) over a grid of shrinkages.

Every setting is scored on the training split by 2-fold cross-fitting (styles and variances from
one half of each letter's training trajectories, scored on the other); the criterion is the
cross-fitted accuracy on the whole letter, ties broken by the mean over 25/50/75/100 %. The test
accuracy of the chosen setting is reported, every row's for the record, and the template's.

``--split-seed N`` shuffles the split; the shipped visual_all.npz saw some of its test letters, so a
network is trained on its training set by pcaif experiment recognition's recipe (its ``_visual``),
kept in ``--visual-file`` (read back when it exists).
    .venv/bin/python scripts/recognition_style_hypotheses.py --out docs/figures/recognition/recognition_style_hypotheses.json
    .venv/bin/python scripts/recognition_style_hypotheses.py --split-seed 1 --visual-file /tmp/visual_seed1.npz \
        --out docs/figures/recognition/recognition_style_hypotheses_seed1.json
"""

from __future__ import annotations

import argparse
import itertools
import json
import time
from pathlib import Path

import numpy as np

from pcaif_apps.experiments.context import Context
from pcaif_apps.experiments.recognition import _visual
from pcaif_model.data import ALPHABET
from pcaif_model.letter_evidence import (
    VARIANCE_FLOOR,
    accuracy_at_steps,
    cross_fitted,
    letter_variance,
)
from pcaif_model.letter_transform import (
    TransformKind,
    fit_transform,
    transformed_free_energy,
)
from pcaif_model.models import load_model, save_model
from pcaif_model.paths import models_dir
from pcaif_model.style_fit import fit_style_causes
from pcaif_model.style_mixture import component_runs
from pcaif_model.template import Template

KIND = TransformKind.SIMILARITY
STYLE_GRID = list(itertools.product((1.0, 0.3, 0.1), (0.003, 0.01), (0.5, 0.25)))  # β × v × shrinkage
MEAN_GRID = list(itertools.product((0.003, 0.01), (0.75, 0.5, 0.25, 0.0)))  # v × shrinkage
CHUNK = 20


def _nearest_other(runs: np.ndarray, traj: np.ndarray, labels: np.ndarray, v: float) -> np.ndarray:
    """Each trajectory's prediction (N, T, 2) under its nearest other style of its letter (after
    each style's MAP similarity)."""
    out = np.empty_like(traj)
    for i in range(len(traj)):
        idx = np.flatnonzero((labels == labels[i]) & (np.arange(len(traj)) != i))
        fits = fit_transform(runs[idx], np.repeat(traj[i:i + 1], len(idx), axis=0), KIND, v)
        out[i] = fits[np.argmin(np.sum((fits - traj[i]) ** 2, axis=(1, 2)))]
    return out


def style_energy(runs: np.ndarray, labels: np.ndarray, variance: np.ndarray, observed: np.ndarray, p: int,
                 beta: float, v: float) -> np.ndarray:
    """F_k(t) (B, p, T): the soft minimum over each letter's styles (``runs`` (N, T, 2))."""
    out = np.empty((len(observed), p, observed.shape[1]))
    var = variance[labels]
    for lo in range(0, len(observed), CHUNK):
        obs = observed[lo:lo + CHUNK]
        f = transformed_free_energy(np.broadcast_to(runs[None], (len(obs), *runs.shape)), obs, var, KIND, v)
        for k in range(p):
            g = -beta * f[:, labels == k]
            top = g.max(axis=1)
            out[lo:lo + CHUNK, k] = -(top + np.log(np.mean(np.exp(g - top[:, None]), axis=1))) / beta
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", default=None)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--split-seed", type=int, default=None, help="shuffle the split (default: file order)")
    ap.add_argument("--visual-file", type=Path, default=None, help="with --split-seed: where its network is kept")
    args = ap.parse_args()
    started = time.perf_counter()
    ctx = Context(out=args.out.parent, data=args.data)
    sp = ctx.split(tuple(ALPHABET), args.split_seed)
    p = len(ALPHABET)
    source: dict = {"source": str(models_dir() / "visual_all.npz")}
    if args.split_seed is None:
        mf = load_model(models_dir() / "visual_all.npz", kind="visual")
    elif args.visual_file is not None and args.visual_file.is_file():
        mf, source = load_model(args.visual_file, kind="visual"), {"source": str(args.visual_file)}
    else:
        mf, source = _visual(ctx, ALPHABET, args.split_seed)
        if args.visual_file is not None:
            save_model(args.visual_file, mf)
    assert "".join(mf.letters) == ALPHABET, mf.letters
    model = mf.model
    print("visual network:", source, f"{time.perf_counter() - started:.0f} s", flush=True)
    causes = fit_style_causes(model, sp.train, sp.train_labels).causes
    runs = component_runs(model, causes, np.zeros((len(causes), 0, 2)), sp.train.shape[1], 0.0, 0.0)
    nearest = {v: _nearest_other(runs, sp.train, sp.train_labels, v) for v in (0.003, 0.01)}

    def styles(idx: np.ndarray, observed: np.ndarray, beta: float, v: float, shrink: float) -> np.ndarray:
        lab = sp.train_labels[idx]
        # within a fold the nearest other style is searched among the fold's own (N/2) styles
        near = _nearest_other(runs[idx], sp.train[idx], lab, v) if len(idx) < len(sp.train) else nearest[v]
        var = letter_variance(sp.train[idx] - near, lab, p, shrink, VARIANCE_FLOOR)
        return style_energy(runs[idx], lab, var, observed, p, beta, v)

    def mean_template(idx: np.ndarray, v: float, shrink: float) -> Template:
        lab = sp.train_labels[idx]
        means = np.stack([runs[idx][lab == k].mean(0) for k in range(p)])
        var = letter_variance(sp.train[idx] - fit_transform(means[lab], sp.train[idx], KIND, v), lab, p, shrink,
                              VARIANCE_FLOOR)
        return Template(means=means, variance=var, transform=KIND, prior_variance=v)

    everything = np.arange(len(sp.train))
    rows = []
    for v, shrink in MEAN_GRID:
        cf = cross_fitted(lambda fit, held, v=v, s=shrink: mean_template(np.flatnonzero(fit), v, s).accuracy(
            sp.train[held], sp.train_labels[held]), sp.train_labels, p)
        rows.append({"hypotheses": "mixture mean", "prior_variance": v, "shrinkage": shrink, "train_cross_fitted": cf,
                     "test": mean_template(everything, v, shrink).accuracy(sp.test, sp.test_labels)})
        print(rows[-1], flush=True)
    for beta, v, shrink in STYLE_GRID:
        cf = cross_fitted(lambda fit, held, b=beta, v=v, s=shrink: accuracy_at_steps(
            styles(np.flatnonzero(fit), sp.train[held], b, v, s), sp.train_labels[held]), sp.train_labels, p)
        rows.append({"hypotheses": "one per style", "beta": beta, "prior_variance": v, "shrinkage": shrink,
                     "train_cross_fitted": cf,
                     "test": accuracy_at_steps(styles(everything, sp.test, beta, v, shrink), sp.test_labels)})
        print(rows[-1], flush=True)
    chosen = max(range(len(rows)), key=lambda i: (rows[i]["train_cross_fitted"]["1"],
                                                   np.mean(list(rows[i]["train_cross_fitted"].values()))))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    template = Template.fit(sp.train, sp.train_labels, p).accuracy(sp.test, sp.test_labels)
    args.out.write_text(json.dumps({"split_seed": args.split_seed, "visual": source, "rows": rows, "chosen": chosen,
                                    "template": template, "wall_seconds": time.perf_counter() - started,
                                    "criterion": "cross-fitted accuracy on the whole letter, then the mean over "
                                                 "25/50/75/100 %"}, indent=1))
    print("chosen on training:", rows[chosen])


if __name__ == "__main__":
    main()
