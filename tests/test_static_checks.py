"""Static checks as tests, so that ``scripts/test.sh`` runs them: ``ruff check`` (rules in
ruff.toml) on src/, tests/ and scripts/, and ``mypy`` (settings in mypy.ini: strict on pcaif_model, pcaif_apps,
pcaif_ros, pcaif_bag, pcaif_graph, pcaif_ros2cli and pcaif_viz, the default checks on the node packages). Both run
from the venv as subprocesses; a failure prints their findings."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
PACKAGES = ["pcaif_model", "pcaif_apps", "pcaif_ros", "pcaif_bag", "pcaif_graph", "pcaif_viz", "pcaif_ros2cli",
            "visual_pcrnn_node", "motor_pcrnn_node", "arm_sim_node", "aif_controller_node"]


def _run(argv: list[str]) -> subprocess.CompletedProcess[str]:
    exe = BIN / argv[0]
    if not exe.is_file():
        pytest.fail(f"{argv[0]} is not installed in {BIN} (scripts/setup.sh installs it from requirements.txt)")
    t0 = time.monotonic()
    proc = subprocess.run([str(exe), *argv[1:]], cwd=ROOT, capture_output=True, text=True, timeout=600,
                          env={**os.environ, "PYTHONDONTWRITEBYTECODE": "1"})
    print(f"{argv[0]}: {time.monotonic() - t0:.1f} s")
    return proc


def test_ruff() -> None:
    proc = _run(["ruff", "check", "--no-cache", "--output-format", "concise", "src", "tests", "scripts"])
    assert proc.returncode == 0, f"ruff check found problems:\n{proc.stdout}{proc.stderr}"


def test_mypy() -> None:
    # the cache (mypy.ini: cache_dir) lives in .venv/, so a fresh clone starts with none
    argv = ["mypy", "--config-file", "mypy.ini"]
    for pkg in PACKAGES:
        argv += ["-p", pkg]
    proc = _run(argv)
    assert proc.returncode == 0, f"mypy found problems:\n{proc.stdout}{proc.stderr}"
