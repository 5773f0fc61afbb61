"""Where the experiments find the repository and its shipped models, and which commit made a result."""

from __future__ import annotations

import subprocess
from pathlib import Path
from typing import Optional

__all__ = ["REPO", "DEFAULT_VISUAL", "DEFAULT_MOTOR", "ALPHABET_VISUAL_FILE", "ALPHABET_MOTOR_FILE", "git_head"]


def _repo_root() -> Path:
    here = Path(__file__).resolve()
    for parent in here.parents:
        if (parent / "src").is_dir() and (parent / "scripts").is_dir():
            return parent
    return Path.cwd()


REPO = _repo_root()
DEFAULT_VISUAL = REPO / "models" / "visual_abc.npz"
DEFAULT_MOTOR = REPO / "models" / "motor_abc.npz"
ALPHABET_VISUAL_FILE = REPO / "models" / "visual_all.npz"  # the shipped 20-letter models
ALPHABET_MOTOR_FILE = REPO / "models" / "motor_all.npz"


def git_head() -> Optional[str]:
    try:
        out = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, timeout=5)
        return out.stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        return None
