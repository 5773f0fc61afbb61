"""Causes that capture style (pcaif_model.style, pcaif_model.continuation, pcaif_apps.style_training):
the cause rule, the model file, and the bad input a continuation refuses."""

from __future__ import annotations

import numpy as np
import pytest

from pcaif_apps.style_training import StyleTrainingConfig, train_style_visual
from pcaif_model.continuation import ContinuationSettings, continue_letters
from pcaif_model.data import LetterSplit, Preprocessing
from pcaif_model.models import ModelFile, ModelFileError, load_model, save_model
from pcaif_model.pcrnn import PCRNN
from pcaif_model.pcrnn_parameters import PCRNNConfig
from pcaif_model.style import StyleCauses, cause_gradient
from pcaif_model.training_config import VisualTrainingConfig

pytestmark = pytest.mark.unit


def _toy_split(seed: int = 0) -> LetterSplit:
    """Two 'letters' of 12 steps: circles of two radii with a little per-trajectory variation."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 2 * np.pi, 12)
    trajs, labels = [], []
    for c, r in enumerate((1.0, 2.0)):
        for _ in range(6):
            s = r * (1 + 0.1 * rng.standard_normal())
            trajs.append(np.stack([s * (np.cos(t) - 1), s * np.sin(t)], axis=1))
            labels.append(c)
    x, y = np.array(trajs), np.array(labels)
    return LetterSplit(("a", "b"), x, y, x, y, Preprocessing(steps=12))


def test_the_cause_update_is_the_paper_rule_of_the_pcrnn():
    """cause_gradient is the direction PCRNN.posterior moves the causes with α_c (one code path)."""
    model = PCRNN.random(PCRNNConfig(n_hidden=10, n_causes=3, n_out=2, n_factors=5), 1)
    state = model.reset(model.one_hot([0, 2]))
    target = np.array([[0.3, -0.2], [1.0, 0.5]])
    state = model.advance(pr := model.prior(state), model.posterior(pr, target, 0.1))
    pr = model.prior(state)
    plain = model.posterior(pr, target, 0.1)
    moved = model.posterior(pr, target, 0.1, alpha_c=0.5)
    np.testing.assert_allclose(moved.c, pr.c_prev - 0.5 * cause_gradient(model, pr, plain), rtol=1e-12)


def test_style_training_learns_one_cause_vector_per_trajectory_and_the_file_keeps_them(tmp_path):
    split = _toy_split()
    cfg = StyleTrainingConfig(VisualTrainingConfig(iterations=60, n_hidden=16, halve_every=30, precision="float64"), 10.0)
    mf, met = train_style_visual(split, cfg, progress=False)
    style = mf.style
    assert style is not None and style.causes.shape == (12, 2)
    assert np.all(style.spread() > 0), "the causes did not move from their one-hot start"
    # letters stay clusters: every trajectory is nearer its own letter's centre
    d = np.linalg.norm(style.causes[:, None] - style.centres[None], axis=-1)
    assert np.all(d.argmin(1) == split.train_labels)
    path = save_model(tmp_path / "style.npz", mf)
    back = load_model(path, kind="visual")
    assert back.style is not None
    np.testing.assert_array_equal(back.style.causes, style.causes)
    np.testing.assert_array_equal(back.style.labels, style.labels)
    assert np.isfinite(met["final_mse"])


def test_a_continuation_refuses_bad_input(tmp_path):
    split = _toy_split()
    model = PCRNN.random(PCRNNConfig(n_hidden=8, n_causes=2, n_out=2, n_factors=4), 0)
    plain = ModelFile(model=model, kind="visual", letters=("a", "b"), preprocessing=Preprocessing(steps=12))
    path = save_model(tmp_path / "plain.npz", plain)
    loaded = load_model(path)
    with pytest.raises(ModelFileError, match=r"plain\.npz has no style causes.*pcaif train-visual .*--style-alpha-c"):
        continue_letters(loaded, split.test[:, :6], 12, ContinuationSettings(), split.test_labels, path=str(path))
    styled = ModelFile(model=model, kind="visual", letters=("a", "b"), preprocessing=Preprocessing(steps=12),
                       style=StyleCauses(causes=model.one_hot(split.train_labels), labels=split.train_labels))
    for prefix, match in ((split.test[:, :0], "no steps"), (split.test[:, :12], "12 steps, the letter only 12"),
                          (np.where(np.arange(6)[None, :, None] == 3, np.nan, split.test[:, :6]), "NaN")):
        with pytest.raises(ValueError, match=match):
            continue_letters(styled, prefix, 12, ContinuationSettings(), split.test_labels)
    pred, causes, used = continue_letters(styled, split.test[:, :6], 12, ContinuationSettings(), None)
    assert pred.shape == (12, 6, 2) and causes.shape == (12, 2) and used.shape == (12,)
    with pytest.raises(ValueError, match="no style causes for letter indices"):
        StyleCauses(causes=np.eye(2)[[0, 0]], labels=np.array([0, 0]))
