#!/usr/bin/env python3
"""What a conditional of a letter's second half on its first half can reach with no network: the
bound the style experiment's continuation is measured against (docs/style.md).

Each conditional is told the letter and uses only that letter's training trajectories. Each
setting is chosen on the training split by cross-fitting (every training trajectory continued from
the other 19 of its letter); the test split (from all 20) is only reported. The ingredients:

- ``mixture``: a kernel-weighted mixture of the letter's training trajectories, weights
  exp(−E/2σ²) from each one's squared error on the first half (both moved to the last seen point),
  each moved to the last seen point (σ → ∞: the shifted prototype);
- ``+ size and slant``: each trajectory's similarity (complex scale a, prior N(1, v)) fitted on the
  first half about the last seen point and applied to its continuation;
- ``+ tempo``: each trajectory also at tempos: the seen half matched to its first m steps (m on a
  grid), the rest resampled from m to the end;
- ``linear-Gaussian``: the conditional mean of the second half given the first under the letter's
  Gaussian (ridge regression in its dual form, ridge λ relative to the kernel's mean diagonal);
- ``average``: the mean of the best mixture and the linear-Gaussian conditional.

    .venv/bin/python scripts/continuation_conditionals.py --out docs/figures/style/conditionals.json
"""

from __future__ import annotations

import argparse
import itertools
import json
from pathlib import Path

import numpy as np

from pcaif_model.data import ALPHABET, letter_split, load_character_trajectories

SEEN = 30
SIGMAS = (1.0, 1.5, 2.0, 3.0)
VARIANCES = (0.0, 0.003, 0.01)
TEMPO_ENDS = (SEEN - 1,), tuple(range(23, 37, 2))
RIDGES = (0.1, 0.3, 1.0, 3.0)


def _resample(u: np.ndarray, t: np.ndarray) -> np.ndarray:
    steps = u.shape[-1]
    t = np.clip(t, 0, steps - 1)
    i0 = np.floor(t).astype(int)
    i1 = np.minimum(i0 + 1, steps - 1)
    f = t - i0
    return u[..., i0] * (1 - f) + u[..., i1] * f


def mixture(x: np.ndarray, lib: np.ndarray, sigma: float, v: float, ends: tuple[int, ...]) -> np.ndarray:
    """Continuation (T − SEEN,) of x (T,) complex from the library (N, T) complex."""
    steps = lib.shape[1]
    z = x[:SEEN] - x[SEEN - 1]
    preds, errs = [], []
    for m in ends:
        uin = _resample(lib, np.linspace(0, m, SEEN))
        uout = _resample(lib, np.linspace(m, steps - 1, steps - SEEN + 1)[1:])
        ui, uo = uin - uin[:, -1:], uout - uin[:, -1:]
        a = ((np.conj(ui) * z).sum(1) + 1 / v) / ((np.abs(ui) ** 2).sum(1) + 1 / v) if v > 0 else np.ones(len(lib))
        errs.append((np.abs(z - a[:, None] * ui) ** 2).sum(1))
        preds.append(x[SEEN - 1] + a[:, None] * uo)
    e, p = np.concatenate(errs), np.concatenate(preds)
    w = np.exp(-(e - e.min()) / (2 * sigma ** 2))
    return (w[:, None] * p).sum(0) / w.sum()


def linear_gaussian(x: np.ndarray, lib: np.ndarray, ridge: float) -> np.ndarray:
    def parts(y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        z = y - y[:, SEEN - 1:SEEN]
        return np.concatenate([z[:, :SEEN].real, z[:, :SEEN].imag], 1), z[:, SEEN:]

    a, b = parts(lib)
    q, _ = parts(x[None])
    ma, mb = a.mean(0), b.mean(0)
    k = (a - ma) @ (a - ma).T
    alpha = np.linalg.solve(k + ridge * np.trace(k) / len(k) * np.eye(len(k)), b - mb)
    return x[SEEN - 1] + mb + (q[0] - ma) @ (a - ma).T @ alpha


def score(predict, train, tl, target, gl, loo: bool) -> float:
    out = []
    for i in range(len(target)):
        sel = np.flatnonzero(tl == gl[i])
        if loo:
            sel = sel[sel != i]
        out.append(np.abs(predict(target[i], train[sel]) - target[i, SEEN:]).mean())
    return float(np.mean(out))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", default=None)
    ap.add_argument("--split-seed", type=int, default=None)
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args()
    sp = letter_split(load_character_trajectories(args.data), tuple(ALPHABET), seed=args.split_seed)
    tr, te = (s[..., 0] + 1j * s[..., 1] for s in (sp.train, sp.test))
    tl, gl = sp.train_labels, sp.test_labels
    rows: dict[str, dict] = {}

    def best(name: str, grid: list[dict], make) -> dict:
        scored = [{**g, "train_cross_fitted": score(make(**g), tr, tl, tr, tl, True)} for g in grid]
        top = min(scored, key=lambda g: g["train_cross_fitted"])
        settings = {k: top[k] for k in grid[0]}
        rows[name] = {"settings": settings, "train_cross_fitted": top["train_cross_fitted"],
                      "test": score(make(**settings), tr, tl, te, gl, False), "grid": scored}
        print(f"{name:40s} train {top['train_cross_fitted']:.3f} test {rows[name]['test']:.3f} {settings}", flush=True)
        return settings

    def mix(sigma, v, tempo):
        return lambda x, lib: mixture(x, lib, sigma, v, TEMPO_ENDS[tempo])

    best("shifted prototype", [{"sigma": 1e9, "v": 0.0, "tempo": 0}], mix)
    best("mixture", [{"sigma": s, "v": 0.0, "tempo": 0} for s in SIGMAS], mix)
    m = best("mixture + size and slant", [{"sigma": s, "v": v, "tempo": 0} for s, v in itertools.product(SIGMAS, VARIANCES)], mix)
    best("mixture + size and slant + tempo", [{"sigma": s, "v": v, "tempo": 1} for s, v in itertools.product(SIGMAS, VARIANCES)], mix)
    g = best("linear-Gaussian", [{"ridge": r} for r in RIDGES], lambda ridge: lambda x, lib: linear_gaussian(x, lib, ridge))
    best("average of the two", [{"weight": w} for w in (0.5,)],
         lambda weight: lambda x, lib: weight * linear_gaussian(x, lib, g["ridge"]) + (1 - weight) * mix(**m)(x, lib))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"seen_steps": SEEN, "split_seed": args.split_seed, "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
