"""Training and inference reproduce the notebook's numbers (README, Results)."""


import numpy as np
import pytest

from pcaif_apps.training import (
    MotorTrainingConfig,
    VisualTrainingConfig,
    train_motor,
    train_visual,
)
from pcaif_model.cause_inference import classify, infer_causes


@pytest.fixture(scope="module")
def visual_run(split_abc):
    """The notebook's visual training: n = 100, 2,000 iterations, batch 60."""
    return train_visual(split_abc, VisualTrainingConfig(), progress=False)


@pytest.mark.slow
def test_visual_training_reaches_the_notebooks_error(visual_run):
    mf, metrics = visual_run
    assert metrics["batch"] == 60 and metrics["iterations"] == 2000
    assert metrics["final_mse"] <= 0.16  # the notebook: 0.144–0.156 depending on the seed
    curve = metrics["curve"]["mse"]
    assert curve[-1] < 0.1 * curve[0]


def test_visual_training_saves_float64_and_float32_tracks_float64(visual_run, split_abc):
    """The default (the notebook's float32) and float64 learn the same: same initial weights,
    MSE curves within 1 % over 150 iterations; the model comes out in float64 either way."""
    mf, _ = visual_run
    assert mf.model.dtype == np.float64
    _, m32 = train_visual(split_abc, VisualTrainingConfig(iterations=150, seed=1), progress=False)
    _, m64 = train_visual(split_abc, VisualTrainingConfig(iterations=150, seed=1, precision="float64"),
                          progress=False)
    assert m32["config"]["precision"] == "float32" and m64["config"]["precision"] == "float64"
    np.testing.assert_allclose(m32["curve"]["mse"], m64["curve"]["mse"], rtol=1e-2)
    assert m32["curve"]["mse"] != m64["curve"]["mse"]  # really two precisions
    with pytest.raises(ValueError, match="precision"):
        VisualTrainingConfig(precision="float16")


def test_visual_training_is_reproducible(split_abc):
    a, ma = train_visual(split_abc, VisualTrainingConfig(iterations=20, seed=3), progress=False)
    b, mb = train_visual(split_abc, VisualTrainingConfig(iterations=20, seed=3), progress=False)
    c, _ = train_visual(split_abc, VisualTrainingConfig(iterations=20, seed=4), progress=False)
    np.testing.assert_array_equal(a.model.weights.w_f, b.model.weights.w_f)
    assert ma["curve"]["mse"] == mb["curve"]["mse"]
    assert not np.array_equal(a.model.weights.w_f, c.model.weights.w_f)


@pytest.mark.slow
def test_motor_training_learns_to_write_through_the_arm(visual_run, split_abc):
    """The notebook's motor training, supervised only by the visual model, to its first checkpoint
    (2,000 of its 10,000 iterations; the notebook there: tracking 0.388, test 0.653; its visual
    prediction is 0.440 from the test letters). The full 10,000 (notebook 0.135 / 0.482) is
    `pcaif train-motor`'s default run, whose numbers docs/training.md gives."""
    visual, _ = visual_run
    mf, m = train_motor(visual, split_abc, MotorTrainingConfig(iterations=2000, eval_every=500), progress=False)
    curve = dict(zip(m["curve"]["iteration"], zip(m["curve"]["tracking_distance"], m["curve"]["test_distance"])))
    assert sorted(curve) == [0, 500, 1000, 1500, 2000]
    assert curve[0][0] > 2.0  # an untrained motor model does not write the letters
    assert curve[2000][0] <= 0.5 and curve[2000][1] <= 0.75  # notebook at 2,000: 0.388 / 0.653
    assert m["tracking_distance"] == curve[2000][0] and m["test_distance"] == curve[2000][1]
    assert m["visual_test_distance"] == pytest.approx(0.44, abs=0.02)
    tracking = [curve[i][0] for i in sorted(curve)]
    assert tracking[-1] < tracking[1] < tracking[0]  # it keeps learning over the run


def test_hidden_cause_inference_classifies_held_out_letters(shipped_visual, split_abc):
    hist = infer_causes(shipped_visual.model, split_abc.test, alpha_h=0.01, alpha_c=0.1, presentations=5)
    res = classify(hist, split_abc.test_labels, 3)
    assert res["accuracy"] >= 0.95  # the notebook: 1.00 at these rates
    assert np.array(res["confusion"]).sum() == 60
    np.testing.assert_allclose(hist.sum(-1), 1.0)  # causes stay a categorical belief
    # far too large a cause rate spoils it, as the notebook found
    bad = classify(infer_causes(shipped_visual.model, split_abc.test, 0.01, 100.0, 5), split_abc.test_labels, 3)
    assert bad["accuracy"] < res["accuracy"]


def test_bad_training_settings_are_refused():
    with pytest.raises(ValueError, match="iterations must be > 0"):
        VisualTrainingConfig(iterations=0)
    with pytest.raises(ValueError, match="lr_rec|lr_p"):
        VisualTrainingConfig(lr_rec=-1.0)
    with pytest.raises(ValueError, match="tau"):
        MotorTrainingConfig(tau=0.0)
    with pytest.raises(ValueError, match="alpha_m"):
        MotorTrainingConfig(alpha_m=-0.1)


def test_train_visual_takes_the_alphabet_recipe_for_the_whole_alphabet():
    """`pcaif train-visual --letters all` trains with the shipped 20-letter model's recipe unless an
    option says otherwise; fewer letters keep the notebook's."""
    from dataclasses import replace

    from pcaif_apps.cli import build_parser, visual_recipe
    from pcaif_model.training_config import ALPHABET_VISUAL, VisualTrainingConfig

    parser = build_parser()
    assert visual_recipe(parser.parse_args(["train-visual", "--letters", "all", "--out", "x.npz"])) == ALPHABET_VISUAL
    assert visual_recipe(parser.parse_args(["train-visual", "--out", "x.npz"])) == VisualTrainingConfig()
    given = parser.parse_args(["train-visual", "--letters", "all", "--hidden", "50", "--out", "x.npz"])
    assert visual_recipe(given) == replace(ALPHABET_VISUAL, n_hidden=50)
