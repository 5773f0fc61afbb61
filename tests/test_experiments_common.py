"""Helpers shared by the experiments: the error measure, the impairment, the gain selection."""

import json

import numpy as np
import pytest

from pcaif_apps.experiments import capacity
from pcaif_apps.experiments.capacity import _ci95, competitiveness
from pcaif_apps.experiments.context import Context
from pcaif_apps.experiments.distance import mean_distance
from pcaif_apps.experiments.gains import impair
from pcaif_model.data import LetterSplit, Preprocessing
from pcaif_model.pcrnn import PCRNN
from pcaif_model.pcrnn_parameters import PCRNNConfig


def toy_split():
    t = np.linspace(0, 1, 5)[:, None]
    line = np.hstack([t, 0 * t])  # (5, 2) along x
    test = np.stack([line, line + [0, 1.0], line * 2])  # letter 0: two rows, letter 1: one row
    return LetterSplit(letters=("a", "b"), train=test.copy(), train_labels=np.array([0, 0, 1]), test=test,
                       test_labels=np.array([0, 0, 1]), preprocessing=Preprocessing(steps=5))


def test_mean_distance_is_the_mean_pointwise_distance_to_the_same_letter():
    split = toy_split()
    produced = np.stack([split.test[0], split.test[2]])  # a: on the first a; b: on the b
    d = mean_distance(produced, np.array([0, 1]), split)
    assert d["per_letter"]["a"] == pytest.approx(0.5)  # 0 to the first a, 1 to the second
    assert d["per_letter"]["b"] == pytest.approx(0.0)
    assert d["mean"] == pytest.approx(0.25)


def test_mean_distance_transforms_the_references():
    split = toy_split()
    produced = split.test[2:3] * 0.5  # the b scaled by 0.5 about the origin
    assert mean_distance(produced, np.array([1]), split, scale=0.5)["mean"] == pytest.approx(0.0)
    rotated = split.test[2:3][..., ::-1] * [1, 1]  # (x, 0) -> (0, x): a rotation by +90°
    assert mean_distance(rotated, np.array([1]), split, rotation=np.pi / 2)["mean"] == pytest.approx(0.0, abs=1e-12)
    assert mean_distance(rotated, np.array([1]), split, rotation=-np.pi / 2)["mean"] > 1.0


def test_impairment_noise_is_multiplicative_and_leaves_the_original_alone():
    model = PCRNN.random(PCRNNConfig(n_hidden=20, n_causes=2), 0)
    same = impair(model, 0.0, np.random.default_rng(0))
    for name in ("w_out", "w_p", "w_f", "w_c", "h_init"):
        np.testing.assert_array_equal(getattr(same.weights, name), getattr(model.weights, name))
    hurt = impair(model, 0.1, np.random.default_rng(0))
    ratio = hurt.weights.w_p / model.weights.w_p
    assert abs(ratio.mean() - 1) < 0.05 and abs(ratio.var() - 0.1) < 0.03
    np.testing.assert_array_equal(hurt.weights.h_init, model.weights.h_init)
    assert not np.allclose(hurt.weights.w_out, model.weights.w_out)


def test_confidence_interval_and_competitiveness_rule():
    mean, half = _ci95([1.0, 2.0, 3.0])
    assert mean == 2.0 and half == pytest.approx(2.4841, rel=1e-3)  # t(0.975, 2) · 1 / √3
    assert _ci95([1.5]) == (1.5, 0.0)
    summ = lambda v: {"letters": [1, 2], "mean": v, "ci95": [0, 0], "n": [1, 1]}  # noqa: E731
    ok = competitiveness({"ours_n50": summ([1.0, 1.2]), "mtrnn_n50": summ([1.0, 1.0]), "mtrnn_n100": summ([1, 1]),
                          "rnn_fm_n50": summ([1, 1])})
    assert ok["competitive"] and ok["mean_ratio"] == pytest.approx(1.1)
    bad = competitiveness({"ours_n50": summ([1.0, 2.5]), "mtrnn_n50": summ([1.0, 1.0]), "mtrnn_n100": summ([1, 1]),
                           "rnn_fm_n50": summ([1, 1])})
    assert not bad["competitive"]


def test_capacity_resumes_each_model_whose_own_settings_did_not_change(tmp_path, monkeypatch, data_path):
    """A second run retrains only the models whose training settings changed (here RNN+FM's),
    keeps the others' results, and trains the letter counts that are new."""
    trained: list[tuple[str, int, int]] = []

    def fake_train_one(model, split, seed, st, arm):
        trained.append((model, len(split.letters), seed))
        return {"model": model, "letters": len(split.letters), "seed": seed, "test_error": 1.0 + len(trained),
                "per_letter": {}, "train_error": 1.0, "parameters": 1, "seconds": 0.0}

    monkeypatch.setattr(capacity, "train_one", fake_train_one)
    ctx = Context(out=tmp_path, quick=True, data=str(data_path), letter_counts=(1,), log=lambda s: None)
    capacity.run(ctx)
    assert sorted(trained) == sorted((m, 1, 0) for m in capacity.MODELS)
    first = json.loads((tmp_path / "capacity.json").read_text())["numbers"]["runs"]
    trained.clear()
    capacity.run(ctx)  # nothing changed: nothing to train
    assert trained == []
    settings = capacity.settings
    monkeypatch.setattr(capacity, "settings", lambda c: {**settings(c), "rnn_fm": {**settings(c)["rnn_fm"], "iterations": 7}})
    capacity.run(Context(out=tmp_path, quick=True, data=str(data_path), letter_counts=(1, 2), log=lambda s: None))
    assert sorted(trained) == sorted([("rnn_fm_n50", 1, 0)] + [(m, 2, 0) for m in capacity.MODELS])
    runs = json.loads((tmp_path / "capacity.json").read_text())["numbers"]
    kept = [r for r in runs["runs"] if r["letters"] == 1 and r["model"] != "rnn_fm_n50"]
    assert kept == [r for r in first if r["model"] != "rnn_fm_n50"]
    assert runs["complete"] and runs["settings"]["rnn_fm"]["iterations"] == 7
