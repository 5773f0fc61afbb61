"""Shared fixtures: the real data set and the shipped models.

The data set is $PCAIF_TEST_DATA, else where ``pcaif`` looks for it (--data aside: $PCAIF_DATA,
../shared/data beside the clone, the user cache ``pcaif data fetch`` fills). Without it, every test
that needs it is skipped with the reason and the command that fixes it (``scripts/test.sh`` tries
``pcaif data fetch`` first); the others run. Where the data is (CI: ../shared/data), none is skipped."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "models"
NO_DATA = ("the Character Trajectories data set is not here ({why}); `.venv/bin/pcaif data fetch` downloads it "
           "(or set PCAIF_DATA=FILE)")


def find_data() -> tuple[Path | None, str]:
    """(the data file, "") or (None, why it was not found)."""
    from pcaif_model.data import DataError, resolve_data_path

    given = os.environ.get("PCAIF_TEST_DATA")
    if given:
        return (Path(given), "") if Path(given).is_file() else (None, f"$PCAIF_TEST_DATA names {given}, which does "
                                                                      "not exist")
    try:
        return resolve_data_path(), ""
    except DataError as exc:
        first = str(exc).splitlines()[0]
        if first.endswith("looked in:"):  # the default places, listed on the next lines
            return None, "not in $PCAIF_DATA, the project's data/, ../shared/data beside the clone or the user cache"
        return None, first.split(". To download")[0]


@pytest.fixture(scope="session")
def data_path() -> Path:
    path, why = find_data()
    if path is None:
        pytest.skip(NO_DATA.format(why=why))
    return path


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
