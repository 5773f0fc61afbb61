"""The recognizers with no network that the recognition experiment reports beside the visual
network's: the template (:mod:`pcaif_model.template`: per-letter training mean, the network's
precision recipe) and 1-NN among the training trajectories by DTW (dtaidistance, 2-D) and by the
Euclidean distance, each on the same prefixes (the same fraction of each recording's duration:
the data set is resampled to 60 steps per recording)."""

from __future__ import annotations

from typing import Any

import numpy as np
from dtaidistance import dtw_ndim

from pcaif_model.data import LetterSplit
from pcaif_model.letter_evidence import EARLY_FRACTIONS
from pcaif_model.template import Template, cross_fitted_accuracy

__all__ = ["nearest_neighbour", "template_row", "references"]


def nearest_neighbour(split: LetterSplit, fractions: tuple[float, ...] = EARLY_FRACTIONS) -> dict[str, Any]:
    """1-NN accuracy of the test prefixes among the training prefixes of the same length: DTW
    (dtaidistance, 2-D) and Euclidean."""
    out: dict[str, Any] = {"dtw": {}, "euclidean": {}}
    steps = split.train.shape[1]
    for f in fractions:
        t = max(int(round(f * steps)), 1)
        train = np.ascontiguousarray(split.train[:, :t], dtype=np.double)
        test = np.ascontiguousarray(split.test[:, :t], dtype=np.double)
        # one C call for the test × train block (the same numbers as a distance_fast per pair, a
        # third of the time); one thread: the experiments run their own processes side by side
        both = np.concatenate([test, train])
        dtw = dtw_ndim.distance_matrix_fast(both, block=((0, len(test)), (len(test), len(both))),
                                            parallel=False, only_triu=False)[:len(test), len(test):]
        euc = np.linalg.norm((test[:, None] - train[None]).reshape(len(test), len(train), -1), axis=-1)
        out["dtw"][f"{f:g}"] = float(np.mean(split.train_labels[dtw.argmin(1)] == split.test_labels))
        out["euclidean"][f"{f:g}"] = float(np.mean(split.train_labels[euc.argmin(1)] == split.test_labels))
    return out


def template_row(split: LetterSplit) -> dict[str, Any]:
    """The template's test accuracy after each fraction and its cross-fitted training accuracy."""
    p = len(split.letters)
    tpl = Template.fit(split.train, split.train_labels, p)
    return {"accuracy_at": tpl.accuracy(split.test, split.test_labels),
            "train_accuracy_cross_fitted": cross_fitted_accuracy(split.train, split.train_labels, p)}


def references(split: LetterSplit) -> dict[str, Any]:
    """Template, DTW and Euclidean 1-NN on one split; each maps fraction → test accuracy."""
    out = nearest_neighbour(split)
    tpl = template_row(split)
    out["template"] = tpl["accuracy_at"]
    out["template_train_cross_fitted"] = tpl["train_accuracy_cross_fitted"]
    return out
