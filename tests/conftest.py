"""Shared fixtures (the real data set, the shipped models) and the suite's tiers.

The data set is $PCAIF_TEST_DATA, else where ``pcaif`` looks for it (--data aside: $PCAIF_DATA,
../shared/data beside the clone, the user cache ``pcaif data fetch`` fills). Without it, every test
that needs it is skipped with the reason and the command that fixes it (``scripts/test.sh`` tries
``pcaif data fetch`` first); the others run. Where the data is (CI: ../shared/data), none is skipped.

Tiers (markers): ``graph`` is applied by each file whose tests start ROS 2 processes or an rclpy
context; ``data`` is applied here to every test that requests the data set (the ``data_path``
fixture, directly or through another fixture); ``unit`` to every other test: it needs neither ROS
nor the data set (``scripts/test.sh -m unit``), and starting an rclpy context or looking for the
data set in one fails it. ``slow`` marks tests of more than about 20 s."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from experiment_util import quick_context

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
def quick_model_cache(tmp_path_factory) -> Path:
    """One folder for the whole run, shared by the pytest-xdist workers: the quick models of the
    experiment tests are trained once (by the first worker to need them) and read back by the others
    (``Context(model_cache=...)``, pcaif_apps.experiments.model_cache). A worker's base folder is
    one of the run's (``.../popen-gwN``); without workers (-n 0, -p no:xdist) it is the run's."""
    base = tmp_path_factory.getbasetemp()
    return (base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base) / "quick_models"


@pytest.fixture(scope="module")
def ctx(tmp_path_factory, data_path, quick_model_cache):
    """The quick experiments' run context of a test file (tests/experiment_util.py): its own output
    folder, the run's model cache; skipped, naming `pcaif data fetch`, without the data set."""
    return quick_context(tmp_path_factory, data_path, quick_model_cache)


@pytest.fixture(scope="session")
def shipped_visual():
    from pcaif_model.models import load_model

    return load_model(MODELS / "visual_abc.npz", kind="visual")


@pytest.fixture(scope="session")
def shipped_motor():
    from pcaif_model.models import load_model

    return load_model(MODELS / "motor_abc.npz", kind="motor")


DATA_FIXTURE = "data_path"


@pytest.hookimpl(tryfirst=True)  # the tiers' markers, before -m selects by them
def pytest_collection_modifyitems(config, items):
    for item in items:
        graph = item.get_closest_marker("graph") is not None
        data = DATA_FIXTURE in getattr(item, "fixturenames", ())
        if data:
            item.add_marker(pytest.mark.data)
        if not graph and not data:
            item.add_marker(pytest.mark.unit)


UNIT_DATA = "/nonexistent/unit-tests-have-no-data-set.mat"


@pytest.fixture(autouse=True)
def _unit_tests_start_no_ros(request, monkeypatch):
    """A test of the ``unit`` tier runs as on a machine without the data set ($PCAIF_DATA names a
    missing file, so a hidden use of the data set fails naming it) and fails if it starts an rclpy
    context. A test marked ``graph`` in a unit file (its own rclpy context) is not refused."""
    node = request.node
    if node.get_closest_marker("unit") is not None and node.get_closest_marker("graph") is None:
        import rclpy

        monkeypatch.setenv("PCAIF_DATA", UNIT_DATA)

        def refuse(*args, **kwargs):
            raise RuntimeError(f"{request.node.nodeid} is a unit test (no ROS, no data set) but starts rclpy; "
                               "mark its file pytest.mark.graph")

        monkeypatch.setattr(rclpy, "init", refuse)
    yield
