"""Where the project is: the repository root and its shipped models. The one resolver of both,
for the nodes, the graph runner, the experiments and the data search.

The root is the folder with ``scripts/setup.sh`` and ``src/``, found upwards from this file (the
packages are installed editable from the clone) and then from the working directory. The models
are ``$PCAIF_MODELS_DIR``, else the root's ``models/``, else ``./models``."""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

__all__ = ["repo_root", "models_dir", "default_model", "SHIPPED", "SHIPPED_ALPHABET", "SHIPPED_LETTERS",
           "MODELS_ENV"]

MODELS_ENV = "PCAIF_MODELS_DIR"
SHIPPED = {"visual": "visual_abc.npz", "motor": "motor_abc.npz"}
SHIPPED_LETTERS = "abc"  # the letters of SHIPPED; every other letter needs the alphabet models
SHIPPED_ALPHABET = {"visual": "visual_all.npz", "motor": "motor_all.npz"}  # all 20 letters of the data set


def _is_root(d: Path) -> bool:
    return (d / "scripts" / "setup.sh").is_file() and (d / "src").is_dir()


def repo_root() -> Path | None:
    """The clone this package runs from, or None (an installed copy outside any clone)."""
    for start in (Path(__file__).resolve().parent, Path.cwd()):
        for d in (start, *start.parents):
            if _is_root(d):
                return d
    return None


def models_dir() -> Path:
    env = os.environ.get(MODELS_ENV)
    if env:
        return Path(env)
    root = repo_root()
    return (root if root is not None else Path.cwd()) / "models"


def default_model(kind: str, letters: Iterable[str] | None = None) -> Path:
    """The shipped model of ``kind``: the a, b, c model, or the 20-letter one when ``letters``
    are not all among a, b, c."""
    if letters is not None and not set(letters) <= set(SHIPPED_LETTERS):
        return models_dir() / SHIPPED_ALPHABET[kind]
    return models_dir() / SHIPPED[kind]
