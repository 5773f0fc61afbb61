"""Comparing the numbers of two experiment results (in-process, graph, bag)."""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterator, Mapping
from typing import Any

import numpy as np

__all__ = ["compare_numbers"]

# -- comparing results ------------------------------------------------------------------------------------
_EMPTY = "<empty>"


def _leaves(x: Any, prefix: str = "") -> Iterator[tuple[str, Any]]:
    """(path, value) of every leaf; empty containers are leaves too, arrays become lists."""
    if isinstance(x, np.ndarray):
        x = x.tolist()
    if isinstance(x, dict):
        if not x:
            yield prefix, (_EMPTY, "dict")
        for k in sorted(x, key=str):
            yield from _leaves(x[k], f"{prefix}.{k}" if prefix else str(k))
    elif isinstance(x, (list, tuple)):
        if not x:
            yield prefix, (_EMPTY, "list")
        for i, v in enumerate(x):
            yield from _leaves(v, f"{prefix}[{i}]")
    else:
        yield prefix, x


def _is_number(x: Any) -> bool:
    return isinstance(x, numbers.Real) and not isinstance(x, (bool, np.bool_))


def compare_numbers(a: Mapping[str, Any], b: Mapping[str, Any]) -> dict[str, Any]:
    """Max |a − b| over the numeric leaves two results share, and the leaves that are missing on
    one side or differ in type or non-numeric value (booleans, strings, None, inf/NaN)."""
    missing = object()
    la, lb = dict(_leaves(a)), dict(_leaves(b))
    worst, where, mismatched = 0.0, None, []
    for key in sorted(set(la) | set(lb)):
        x, y = la.get(key, missing), lb.get(key, missing)
        if _is_number(x) and _is_number(y) and math.isfinite(x) and math.isfinite(y):
            d = abs(float(x) - float(y))
            if d > worst:
                worst, where = d, key
        elif x is missing or y is missing or type(x) is not type(y) and not (_is_number(x) and _is_number(y)):
            mismatched.append(key)
        elif _is_number(x) and _is_number(y):  # inf / NaN: equal only to themselves
            if not (x == y or (math.isnan(x) and math.isnan(y))):
                mismatched.append(key)
        elif x != y:
            mismatched.append(key)
    return {"max_abs_difference": worst, "at": where, "mismatched": mismatched, "leaves": len(la)}
