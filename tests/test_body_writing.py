"""`pcaif write-body`: the MuJoCo arm writes letters with nothing beside the clone (shipped models,
no data set): files written, the correction closer to the kinematic writing than open loop, and
bad letters refused."""

import json

import pytest

from pcaif_apps.cli import main

pytestmark = pytest.mark.slow  # babbles on the MuJoCo arm first (10–30 s)


def test_write_body_writes_the_figure_and_the_numbers(tmp_path, capsys):
    assert main(["write-body", "--letters", "a,o", "--out", str(tmp_path)]) == 0
    res = json.loads((tmp_path / "write_body.json").read_text())
    assert (tmp_path / "write_body.png").stat().st_size > 10_000
    w = res["writing"]
    assert w["kinematic"]["distance_to_kinematic"] == 0.0
    assert w["corrected"]["distance_to_kinematic"] < 0.5 * w["open_loop"]["distance_to_kinematic"]
    assert w["corrected"]["recognised"] == ["a", "o"]
    assert "corrected" in capsys.readouterr().out


def test_write_body_refuses_letters_the_models_do_not_know(tmp_path, capsys):
    assert main(["write-body", "--letters", "a,x", "--out", str(tmp_path)]) == 2
    assert "['x'] are not among the models'" in capsys.readouterr().err
    assert not (tmp_path / "write_body.json").exists()
    assert main(["write-body", "--kp", "-1", "--out", str(tmp_path)]) == 2
    assert "kp must be > 0" in capsys.readouterr().err
