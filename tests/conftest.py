"""Shared fixtures: the real data set in ../shared/data and the shipped models."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(os.environ.get("PCAIF_TEST_DATA", ROOT.parent / "shared" / "data" / "character_trajectories" / "trajectories_train.mat"))
MODELS = ROOT / "models"


@pytest.fixture(scope="session")
def data_path() -> Path:
    if not DATA.is_file():
        pytest.fail(f"the test data set is missing: {DATA} (the project's shared data folder)")
    return DATA


@pytest.fixture(scope="session")
def dataset(data_path):
    from pcaif_model.data import load_character_trajectories

    return load_character_trajectories(data_path)


@pytest.fixture(scope="session")
def split_abc(dataset):
    from pcaif_model.data import letter_split

    return letter_split(dataset, ("a", "b", "c"))


@pytest.fixture(scope="session")
def shipped_visual():
    from pcaif_model.models import load_model

    return load_model(MODELS / "visual_abc.npz", kind="visual")


@pytest.fixture(scope="session")
def shipped_motor():
    from pcaif_model.models import load_model

    return load_model(MODELS / "motor_abc.npz", kind="motor")
