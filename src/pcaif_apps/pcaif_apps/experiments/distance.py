"""The error measure of every experiment, as the paper's captions: the mean distance between a
produced trajectory and the test trajectories of the same letter, mean_t ‖yₜ − T(o_testₜ)‖,
averaged over the test trajectories of the letter, over the produced trajectories of that
letter, then over the letters; T is the scaling / rotation of the experiment (identity
otherwise)."""

from __future__ import annotations

from typing import Any

import numpy as np

from pcaif_model.controller import visual_transform
from pcaif_model.data import LetterSplit

__all__ = ["mean_distance"]


def mean_distance(produced: np.ndarray, labels: np.ndarray, split: LetterSplit, scale: float = 1.0,
                  rotation: float = 0.0, which: str = "test") -> dict[str, Any]:
    """Mean distance of ``produced`` (B, T, 2) to the ``which`` trajectories of the same letter,
    transformed by (scale, rotation) about the start (0, 0). Returns the mean over letters and
    the per-letter means."""
    refs = split.test if which == "test" else split.train
    ref_labels = split.test_labels if which == "test" else split.train_labels
    refs = visual_transform(refs.reshape(-1, 2), scale, rotation).reshape(refs.shape)
    per = {}
    for i, c in enumerate(split.letters):
        rows = produced[labels == i]
        if not rows.size:
            continue
        r = refs[ref_labels == i]
        d = np.linalg.norm(rows[:, None] - r[None], axis=-1).mean()
        per[c] = float(d)
    return {"mean": float(np.mean(list(per.values()))), "per_letter": per}
