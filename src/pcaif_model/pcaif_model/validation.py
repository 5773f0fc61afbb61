"""Input checks shared by the core: every error names the quantity and what was wrong with it."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["all_finite", "check_array", "check_finite_scalar", "check_positive_int"]

SMALL_ARRAY = 48  # up to this many values, math.isfinite over a list beats numpy's ufunc and reduction


def all_finite(arr: np.ndarray) -> bool:
    """Whether every value of a real array is finite (no NaN, no ±inf). The graph checks a few
    small arrays per message: up to :data:`SMALL_ARRAY` values this takes about 0.4 µs here,
    against 1.6–1.9 µs for ``np.isfinite(arr).all()``."""
    if arr.size <= SMALL_ARRAY:
        return all(map(math.isfinite, arr.ravel().tolist()))
    return bool(np.isfinite(arr).all())


def check_array(name: str, value: Any, shape: Sequence[int | None] | None = None,
                dtype: np.dtype | type = np.float64) -> np.ndarray:
    """``value`` as a ``dtype`` (float64) array of ``shape`` (None entries match any size), all finite."""
    if type(value) is np.ndarray and value.dtype == dtype:
        arr = value
    else:
        try:
            arr = np.asarray(value, dtype=dtype)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{name} must be numeric: {exc}") from None
    if shape is not None and arr.shape != shape:
        shape = tuple(shape)
        if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape)):
            want = "(" + ", ".join("any" if s is None else str(s) for s in shape) + ")"
            raise ValueError(f"{name} has shape {arr.shape}, expected {want}")
    if not all_finite(arr):
        bad = int(np.size(arr) - np.count_nonzero(np.isfinite(arr)))
        raise ValueError(f"{name} contains {bad} non-finite value(s) (NaN or inf)")
    return arr


def check_finite_scalar(name: str, value: Any) -> float:
    """``value`` as a finite float."""
    if type(value) is float and math.isfinite(value):
        return value
    if isinstance(value, bool):
        raise ValueError(f"{name} must be a number, got {value!r}")
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(out):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return out


def check_positive_int(name: str, value: Any) -> int:
    """``value`` as an int > 0."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    if value <= 0:
        raise ValueError(f"{name} must be > 0, got {value}")
    return int(value)
