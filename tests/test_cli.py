"""The pcaif command as a user runs it."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from conftest import MODELS

PCAIF = [sys.executable, "-m", "pcaif_apps.cli"]


def run(*args, env=None):
    return subprocess.run(PCAIF + [str(a) for a in args], capture_output=True, text=True, env=env, timeout=300)


def test_train_infer_plot_round_trip(tmp_path, data_path):
    r = run("train-visual", "--letters", "a,b", "--iterations", "30", "--hidden", "20", "--out", tmp_path / "v.npz",
            "--metrics", tmp_path / "v.json", "--data", data_path, "--quiet")
    assert r.returncode == 0, r.stderr
    mv = json.loads((tmp_path / "v.json").read_text())
    assert {"final_mse", "iterations", "seconds", "iterations_per_second"} <= set(mv)
    assert mv["iterations"] == 30 and mv["letters"] == ["a", "b"]
    r = run("train-motor", "--visual", tmp_path / "v.npz", "--iterations", "40", "--hidden", "20", "--eval-every", "20",
            "--out", tmp_path / "m.npz", "--metrics", tmp_path / "m.json", "--data", data_path, "--quiet")
    assert r.returncode == 0, r.stderr
    mm = json.loads((tmp_path / "m.json").read_text())
    assert {"final_mse", "iterations", "seconds", "iterations_per_second", "tracking_distance", "test_distance"} <= set(mm)
    assert mm["curve"]["iteration"] == [0, 20, 40]
    r = run("infer", "--visual", MODELS / "visual_abc.npz", "--metrics", tmp_path / "i.json", "--data", data_path)
    assert r.returncode == 0, r.stderr
    mi = json.loads((tmp_path / "i.json").read_text())
    assert mi["accuracy"] >= 0.95 and np.array(mi["confusion"]).shape == (3, 3)
    assert mi["method"] == "hypotheses" and mi["settings"]["precision"] == "learned"
    r = run("infer", "--visual", MODELS / "visual_abc.npz", "--method", "gradient", "--select-rates",
            "--metrics", tmp_path / "s.json", "--data", data_path)
    assert r.returncode == 0, r.stderr
    ms = json.loads((tmp_path / "s.json").read_text())
    sel = ms["rate_selection"]
    assert len(sel["grid"]) == 12
    assert (ms["settings"]["alpha_h"], ms["settings"]["alpha_c"]) == (sel["alpha_h"], sel["alpha_c"])
    assert ms["accuracy"] >= 0.9
    # the training runs' metrics beside one of another kind (a glob such as models/*.json names both)
    r = run("plot", "--visual", tmp_path / "v.npz", "--motor", tmp_path / "m.npz", "--metrics", tmp_path / "v.json",
            tmp_path / "m.json", tmp_path / "i.json", "--data", data_path, "--out", tmp_path / "fig")
    assert r.returncode == 0, r.stderr
    assert "No artists" not in r.stderr  # no empty panel for i.json
    for name in ("visual_prediction.png", "motor_writing.png", "training_curves.png"):
        assert (tmp_path / "fig" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    r = run("plot", "--visual", tmp_path / "v.npz", "--metrics", tmp_path / "i.json", "--out", tmp_path / "fig2")
    assert r.returncode == 2 and "is the metrics JSON of a training run" in r.stderr, r.stderr


def test_missing_data_tells_how_to_fetch_it(tmp_path):
    env = dict(os.environ, PCAIF_DATA=str(tmp_path / "none.mat"))
    r = run("train-visual", "--out", tmp_path / "v.npz", env=env)
    assert r.returncode == 2
    assert "archive.ics.uci.edu" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "v.npz").exists()


def test_bad_model_and_parameters_are_clear_errors(tmp_path, data_path):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"garbage")
    r = run("infer", "--visual", bad, "--data", data_path)
    assert r.returncode == 2 and "bad.npz is not a readable model file" in r.stderr and "Traceback" not in r.stderr
    assert "not an .npz archive" in r.stderr and "pickle" not in r.stderr  # not numpy's advice to unpickle it
    r = run("train-visual", "--out", tmp_path / "v.npz", "--tau", "0", "--data", data_path)
    assert r.returncode == 2 and "tau" in r.stderr
    r = run("train-visual", "--out", tmp_path / "v.npz", "--tau", "nan", "--data", data_path)
    assert r.returncode == 2 and "finite" in r.stderr
    r = run("train-motor", "--visual", MODELS / "motor_abc.npz", "--out", tmp_path / "m.npz", "--data", data_path)
    assert r.returncode == 2 and "expected a visual model" in r.stderr


def test_the_pcaif_command_is_installed_in_the_venv():
    """The README's commands call .venv/bin/pcaif: it must be where pip puts console scripts."""
    exe = Path(sys.executable).parent / "pcaif"
    assert exe.is_file(), f"{exe} is missing: pcaif_apps's console script went elsewhere"
    r = subprocess.run([str(exe), "--help"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "train-visual" in r.stdout and "graph" in r.stdout and "bag" in r.stdout
