"""Where the shipped models are: $PCAIF_MODELS_DIR, else the ``models/`` folder of the project
(found upwards from the working directory and from this file)."""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["models_dir", "default_model", "SHIPPED"]

SHIPPED = {"visual": "visual_abc.npz", "motor": "motor_abc.npz"}


def models_dir() -> Path:
    env = os.environ.get("PCAIF_MODELS_DIR")
    if env:
        return Path(env)
    for start in (Path.cwd(), Path(__file__).resolve().parent):
        for d in (start, *start.parents):
            if (d / "models").is_dir() and (d / "src" / "pcaif_core").is_dir():
                return d / "models"
    return Path.cwd() / "models"


def default_model(kind: str) -> Path:
    return models_dir() / SHIPPED[kind]
