"""The shipped models the experiments default to (found by :mod:`pcaif_model.paths`), and which
commit made a result."""

from __future__ import annotations

import subprocess
from pathlib import Path

from pcaif_model.paths import SHIPPED, SHIPPED_ALPHABET, models_dir, repo_root

__all__ = ["DEFAULT_VISUAL", "DEFAULT_MOTOR", "ALPHABET_VISUAL_FILE", "ALPHABET_MOTOR_FILE", "git_head"]

DEFAULT_VISUAL = models_dir() / SHIPPED["visual"]
DEFAULT_MOTOR = models_dir() / SHIPPED["motor"]
ALPHABET_VISUAL_FILE = models_dir() / SHIPPED_ALPHABET["visual"]  # the shipped 20-letter models
ALPHABET_MOTOR_FILE = models_dir() / SHIPPED_ALPHABET["motor"]


def git_head() -> str | None:
    root = repo_root()
    try:
        out = subprocess.run(["git", "-C", str(root if root is not None else Path.cwd()), "rev-parse", "--short", "HEAD"],
                             capture_output=True, text=True, timeout=5)
        return out.stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        return None
