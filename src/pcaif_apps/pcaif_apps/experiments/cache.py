"""The experiments' in-process cache: data sets, splits, trained models and selected gains, keyed
by what made them, so that the experiments of one process (``pcaif experiment all``, the three
passes of ``pcaif graph experiment``) load, train and tune each once."""

from __future__ import annotations

from typing import Any

__all__ = ["CACHE"]

CACHE: dict[Any, Any] = {}
