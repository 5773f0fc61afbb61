"""Where the shipped models are: $PCAIF_MODELS_DIR, else the ``models/`` folder of the project
(found upwards from the working directory and from this file)."""

from __future__ import annotations

import os
from pathlib import Path

from typing import Iterable, Optional

__all__ = ["models_dir", "default_model", "SHIPPED", "SHIPPED_ALPHABET", "SHIPPED_LETTERS"]

SHIPPED = {"visual": "visual_abc.npz", "motor": "motor_abc.npz"}
SHIPPED_LETTERS = "abc"  # the letters of SHIPPED; every other letter needs the alphabet models
SHIPPED_ALPHABET = {"visual": "visual_all.npz", "motor": "motor_all.npz"}  # all 20 letters of the data set


def models_dir() -> Path:
    env = os.environ.get("PCAIF_MODELS_DIR")
    if env:
        return Path(env)
    for start in (Path.cwd(), Path(__file__).resolve().parent):
        for d in (start, *start.parents):
            if (d / "models").is_dir() and (d / "src" / "pcaif_core").is_dir():
                return d / "models"
    return Path.cwd() / "models"


def default_model(kind: str, letters: Optional[Iterable[str]] = None) -> Path:
    """The shipped model of ``kind``: the a, b, c model, or the 20-letter one when ``letters``
    are not all among a, b, c."""
    if letters is not None and not set(letters) <= set(SHIPPED_LETTERS):
        return models_dir() / SHIPPED_ALPHABET[kind]
    return models_dir() / SHIPPED[kind]
