#!/usr/bin/env python3
"""How close to the test letters any writer of one trajectory per letter can come.

The goals "visual prediction ≤ 0.55 from the test letters" and "motor writing ≤ 0.60" are
measured as the mean, over a letter's test trajectories and their steps, of the distance to one
trajectory per letter. This script computes that measure for the best such trajectories:

- the mean of each letter's training trajectories (the best prototype in squared error);
- their per-step geometric median (the best one for this measure, from the training letters);
- the same two computed from the *test* trajectories themselves: an oracle no model can beat;
  its geometric median is the optimum of the measure over all single trajectories per letter.

    .venv/bin/python scripts/prototype_floor.py [--letters all] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from pcaif_model.data import letter_split, load_character_trajectories
from pcaif_model.preprocessing import parse_letters

ROOT = Path(__file__).resolve().parents[1]


def geometric_median(x: np.ndarray, iterations: int = 500) -> np.ndarray:
    """Per-step geometric median (T, 2) of trajectories x (N, T, 2), by Weiszfeld's iteration."""
    y = x.mean(axis=0)
    for _ in range(iterations):
        w = 1.0 / np.maximum(np.linalg.norm(x - y, axis=-1), 1e-12)
        y = (w[..., None] * x).sum(axis=0) / w.sum(axis=0)[..., None]
    return y


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--letters", default="all", help="letters (default: all 20)")
    ap.add_argument("--data", help="data set file (default: $PCAIF_DATA or the shared data)")
    ap.add_argument("--json", help="write the numbers here")
    args = ap.parse_args()
    split = letter_split(load_character_trajectories(args.data), parse_letters(args.letters))
    rows: dict[str, list[float]] = {"train_mean": [], "train_geometric_median": [], "test_mean": [],
                                    "test_geometric_median": []}
    for i in range(len(split.letters)):
        train, test = split.train[split.train_labels == i], split.test[split.test_labels == i]
        for name, proto in (("train_mean", train.mean(axis=0)), ("train_geometric_median", geometric_median(train)),
                            ("test_mean", test.mean(axis=0)), ("test_geometric_median", geometric_median(test))):
            rows[name].append(float(np.linalg.norm(test - proto, axis=-1).mean()))
    out = {"letters": "".join(split.letters), "distance_to_the_test_letters": {k: float(np.mean(v)) for k, v in rows.items()},
           "per_letter": {k: dict(zip(split.letters, v)) for k, v in rows.items()}}
    for k, v in out["distance_to_the_test_letters"].items():
        print(f"{k:24s} {v:.3f}")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
