"""The letters of the Character Trajectories data set and the authors' preprocessing of one
recording: drop the all-zero padding columns, integrate the velocities with a cumulative sum,
resample to T steps by index ⌊t·L/T⌋, keep x and y, divide by 10. A model file carries its
:class:`Preprocessing`, so it belongs to the model; loading the data set is the application's
(:mod:`pcaif_model.data`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, cast

import numpy as np

__all__ = ["ALPHABET", "parse_letters", "DataError", "Preprocessing", "preprocess"]

# the 20 letters of the data set (single strokes: no f, i, j, k, t, x), in its key order
ALPHABET = "abcdeghlmnopqrsuvwyz"


def parse_letters(text: str) -> tuple[str, ...]:
    """Letters written as "a,b,c", "abc", or "all" (the data set's 20 letters); ValueError otherwise."""
    if text.strip() == "all":
        return tuple(ALPHABET)
    parts = [p.strip() for p in text.replace(" ", "").split(",")]
    if len(parts) == 1 and len(parts[0]) > 1:
        parts = list(parts[0])
    if not parts or any(len(p) != 1 for p in parts):  # an empty entry ("a,,b") too
        raise ValueError(f"letters must be single characters separated by commas, or 'all', got {text!r}")
    return tuple(parts)


class DataError(ValueError):
    """The data file is missing, unreadable or not laid out as expected, or a recording is empty."""


@dataclass(frozen=True)
class Preprocessing:
    """steps: T after resampling; divisor: the positions are divided by it."""

    steps: int = 60
    divisor: float = 10.0

    def __post_init__(self) -> None:
        if int(self.steps) != self.steps or self.steps < 2:
            raise ValueError(f"preprocessing steps must be an integer ≥ 2, got {self.steps}")
        if not np.isfinite(self.divisor) or self.divisor <= 0:
            raise ValueError(f"preprocessing divisor must be > 0, got {self.divisor}")

    def to_dict(self) -> dict[str, Any]:
        return {"steps": int(self.steps), "divisor": float(self.divisor)}


def preprocess(raw: np.ndarray, pre: Preprocessing = Preprocessing()) -> np.ndarray:
    """(T, 2) pen positions from one (3, L) velocity recording."""
    keep = ~np.all(raw == 0, axis=0)
    vel = raw[:, keep]
    if vel.shape[1] < 1:
        raise DataError("a recording has no non-zero samples")
    pos = np.cumsum(vel[:2], axis=1)
    length = pos.shape[1]
    idx = (np.arange(pre.steps) * length) // pre.steps
    return cast(np.ndarray, (pos[:, idx] / pre.divisor).T)
