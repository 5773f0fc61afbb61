"""Recognition by Bayesian model selection over the letter hypotheses (pcaif_model.recognition)."""

from __future__ import annotations

import json
import subprocess
import sys
import zipfile

import numpy as np
import pytest

from pcaif_apps.infer import arm_writing, run_inference
from pcaif_apps.training import free_run_motor, motor_distances, predict_visual
from pcaif_model.arm import Arm
from pcaif_model.controller import ActiveInferenceController, ControllerConfig
from pcaif_model.data import ALPHABET, letter_split, load_character_trajectories
from pcaif_model.episode import EpisodeRunner, PCRNNUnit
from pcaif_model.models import ModelFileError, load_model, save_model
from pcaif_model.reach import reach_distance
from pcaif_model.recognition import (
    HypothesisUnit,
    InferMethod,
    RecognitionCalibration,
    calibrate,
    first_right_step,
    recognize,
)

from conftest import MODELS, ROOT


def test_shipped_model_carries_its_calibration(shipped_visual, split_abc):
    """The calibration in the shipped file is the one the cross-fitted search on the training split
    gives again (α_h, β, σ²), and the α_h it chose is inside its grid, not on an edge."""
    cal = shipped_visual.recognition
    assert cal is not None and cal.variance.shape == (3, 60, 2)
    again = calibrate(shipped_visual.model, split_abc.train, split_abc.train_labels)
    assert (cal.alpha_h, cal.temperature) == (again.alpha_h, again.temperature)
    np.testing.assert_allclose(cal.variance, again.variance, rtol=1e-10)
    assert again.info["selected"]["accuracy"]["1"] >= 0.95
    grid = sorted({r["alpha_h"] for r in again.info["search"]})
    assert grid[0] < again.alpha_h < grid[-1], (again.alpha_h, grid)


def test_free_energy_is_the_precision_weighted_error_of_each_hypothesis(shipped_visual, split_abc):
    """Fₖ(t) recomputed from each clamped copy run on its own equals what the unit accumulates,
    and the belief is the tempered softmax of −F."""
    model, cal = shipped_visual.model, shipped_visual.recognition
    traj = split_abc.test[[0, 25]]
    unit = HypothesisUnit(model, cal)
    unit.reset(model.uniform_causes(2))
    for t in range(traj.shape[1]):
        unit.predict()
        post = unit.correct(traj[:, t])
    expected = np.zeros((2, 3))
    for k in range(3):
        copy = PCRNNUnit(model, alpha_h=cal.alpha_h)
        copy.reset(model.one_hot([k, k]))
        for t in range(traj.shape[1]):
            copy.predict()
            eps = copy.correct(traj[:, t]).eps
            var = cal.variance[k, t]
            expected[:, k] += 0.5 * np.sum(eps ** 2 / var + np.log(var), axis=1)
    np.testing.assert_allclose(unit.free_energy, expected, rtol=1e-12)
    logits = -expected / cal.temperature
    belief = np.exp(logits - logits.max(1, keepdims=True))
    np.testing.assert_allclose(post.c, belief / belief.sum(1, keepdims=True), rtol=1e-10)
    assert post.c.argmax(1).tolist() == [split_abc.test_labels[0], split_abc.test_labels[25]]


def test_hypotheses_recognise_the_three_test_letters_early(shipped_visual, split_abc):
    beliefs, res = run_inference(shipped_visual, split_abc.test, split_abc.test_labels, InferMethod.HYPOTHESES)
    assert beliefs.shape == (60, 60, 3)
    np.testing.assert_allclose(beliefs.sum(-1), 1.0)
    assert res["accuracy"] == 1.0 and res["accuracy_at"]["0.5"] == 1.0
    assert res["mean_true_belief"] > 0.9
    assert all(0 <= s <= 59 for s in res["first_right_step"])


def test_the_visual_network_recognises_what_the_arm_writes(shipped_visual, shipped_motor):
    """No data set: the motor network writes a, b, c through the arm, the visual network tells which."""
    drawn, labels = arm_writing(shipped_visual, shipped_motor)
    _, res = run_inference(shipped_visual, drawn, labels, InferMethod.HYPOTHESES)
    assert res["recognized"] == ["a", "b", "c"] and min(res["recognized_prob"]) > 0.9


def test_hypothesis_unit_runs_in_the_step_protocol(shipped_visual, shipped_motor, split_abc):
    """In an EpisodeRunner with a teacher, the unit gives the same beliefs as recognize()."""
    visual, motor = shipped_visual.model, shipped_motor.model
    teacher = split_abc.test[[3, 30, 45]]
    runner = EpisodeRunner(HypothesisUnit(visual, shipped_visual.recognition), PCRNNUnit(motor),
                           ActiveInferenceController(Arm(shipped_motor.arm), ControllerConfig(alpha_m=0.0)))
    trace = runner.run(visual.uniform_causes(3), motor.one_hot([0, 1, 2]), steps=60, teacher=teacher)
    np.testing.assert_allclose(trace["c_v"], recognize(visual, teacher, shipped_visual.recognition), rtol=0, atol=1e-12)
    # the prediction is the belief-weighted mixture: once sure, it is the recognised letter's prior
    assert trace["o_v"].shape == (3, 60, 2) and np.isfinite(trace["o_v"]).all()


def test_calibration_round_trips_through_the_model_file(shipped_visual, tmp_path):
    path = save_model(tmp_path / "v.npz", shipped_visual)
    back = load_model(path, kind="visual")
    np.testing.assert_array_equal(back.recognition.variance, shipped_visual.recognition.variance)
    assert (back.recognition.alpha_h, back.recognition.temperature) == (
        shipped_visual.recognition.alpha_h, shipped_visual.recognition.temperature)


def test_calibration_search_is_recorded_and_choices_come_from_it(shipped_visual, split_abc):
    cal = calibrate(shipped_visual.model, split_abc.train, split_abc.train_labels, alpha_h=(0.0, 0.01), shrinkage=(0.5,))
    assert [r["alpha_h"] for r in cal.info["search"]] == [0.0, 0.01]
    best = max(cal.info["search"], key=lambda r: (r["mean_accuracy"], -r["nll"]))
    assert (cal.alpha_h, cal.temperature) == (best["alpha_h"], best["temperature"])


def test_first_right_step():
    beliefs = np.zeros((3, 4, 2))
    beliefs[0, :, 0] = 1  # right from the start
    beliefs[1, :, 1] = 1
    beliefs[1, 2:, :] = [1, 0]  # right from step 2
    beliefs[2, :, 1] = 1  # never right
    assert first_right_step(beliefs, np.array([0, 0, 0])).tolist() == [0, 2, -1]


def test_bad_input_is_refused(shipped_visual, tmp_path):
    model, cal = shipped_visual.model, shipped_visual.recognition
    with pytest.raises(ValueError, match="non-finite"):
        recognize(model, np.full((1, 60, 2), np.nan), cal)
    with pytest.raises(ValueError, match="shape"):
        recognize(model, np.zeros((1, 60, 3)), cal)
    with pytest.raises(ValueError, match="no steps"):
        recognize(model, np.zeros((1, 0, 2)), cal)
    unit = HypothesisUnit(model, cal)
    with pytest.raises(ValueError, match="sum to 1"):
        unit.reset(np.full((1, 3), 0.5))
    with pytest.raises(ValueError, match="variance"):
        RecognitionCalibration(alpha_h=0.0, variance=np.zeros((3, 60, 2)))
    with pytest.raises(ValueError, match="causes"):
        HypothesisUnit(model, RecognitionCalibration.unit(n_causes=4))
    # a model file whose calibration lost its variances is refused with the reason
    path = save_model(tmp_path / "v.npz", shipped_visual)
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files if k != "recognition_variance"}
    np.savez(tmp_path / "broken.npz", **arrays)
    assert json.loads(str(arrays["meta"]))["recognition"] is not None
    with pytest.raises(ModelFileError, match="recognition_variance"):
        load_model(tmp_path / "broken.npz")
    assert zipfile.is_zipfile(tmp_path / "broken.npz")


def test_the_shipped_alphabet_model_recognises_the_20_test_letters(dataset):
    """All 20 letters of the data set, 400 test trajectories, one presentation, online: at the
    level of the template with no network, recomputed here (0.9625 against 0.970: within 0.01,
    not above it), and the recognition improves as more of each letter is seen."""
    from pcaif_model.template import Template

    mf = load_model(MODELS / "visual_all.npz", kind="visual")
    split = letter_split(dataset, mf.letters)
    assert "".join(mf.letters) == ALPHABET and mf.recognition is not None
    _, res = run_inference(mf, split.test, split.test_labels, InferMethod.HYPOTHESES)
    acc = res["accuracy_at"]
    template = Template.fit(split.train, split.train_labels, len(mf.letters)).accuracy(split.test, split.test_labels)
    assert abs(res["accuracy"] - template["1"]) <= 0.01, (res["accuracy"], template)
    assert acc["0.25"] < acc["0.5"] < acc["0.75"] <= acc["1"]
    assert acc["0.5"] >= 0.8
    # the paper's gradient descent on the causes from uniform is near chance at 20 letters
    _, paper = run_inference(mf, split.test, split.test_labels, InferMethod.GRADIENT)
    assert paper["accuracy"] < 0.3


def test_the_shipped_alphabet_motor_model_writes_the_20_letters_near_the_arms_reach():
    """No data set: the 20-letter motor network, free-running, draws through the arm within 0.12 of
    the visual prediction on average (the goal), no letter below the arm's reach floor, its metrics
    file says what the model does, and the visual network recognises every letter it writes."""
    visual = load_model(MODELS / "visual_all.npz", kind="visual")
    motor = load_model(MODELS / "motor_all.npz", kind="motor")
    assert motor.letters == visual.letters and "".join(motor.letters) == ALPHABET
    drawn, labels = arm_writing(visual, motor)
    o_v = predict_visual(visual.model, labels, visual.preprocessing.steps)
    tracking = np.linalg.norm(drawn - o_v, axis=-1).mean(axis=1)
    floor = reach_distance(Arm(motor.arm), o_v.reshape(-1, 2)).reshape(o_v.shape[:2]).mean(axis=1)
    assert tracking.mean() <= 0.12, tracking.mean()
    assert np.all(tracking >= floor - 1e-9)
    metrics = json.loads((MODELS / "motor_all.json").read_text())
    assert metrics["tracking_distance"] == pytest.approx(tracking.mean(), abs=1e-9)
    assert metrics["tracking_floor"] == pytest.approx(floor.mean(), abs=1e-6)
    _, res = run_inference(visual, drawn, labels, InferMethod.HYPOTHESES)
    assert res["recognized"] == list(ALPHABET) and min(res["recognized_prob"]) > 0.9


def test_no_single_trajectory_per_letter_comes_within_0_55_of_the_test_letters(tmp_path, data_path):
    """The issue's goal of 0.55 for the visual prediction is below the optimum of its measure over
    all single trajectories per letter, even one computed from the test letters themselves
    (scripts/prototype_floor.py); the shipped models are above that oracle, as they must be."""
    out = tmp_path / "floor.json"
    subprocess.run([sys.executable, str(ROOT / "scripts" / "prototype_floor.py"), "--data", str(data_path), "--json",
                    str(out)], check=True, capture_output=True, timeout=120)
    floor = json.loads(out.read_text())["distance_to_the_test_letters"]
    assert floor["test_geometric_median"] > 0.55
    assert floor["test_geometric_median"] <= floor["test_mean"] <= floor["train_mean"]
    # the shipped 20-letter models, their distances recomputed here
    visual, motor = load_model(MODELS / "visual_all.npz", kind="visual"), load_model(MODELS / "motor_all.npz", kind="motor")
    split = letter_split(load_character_trajectories(data_path), visual.letters)
    p = len(visual.letters)
    o_v = predict_visual(visual.model, np.arange(p), split.preprocessing.steps)
    _, drawn = free_run_motor(motor.model, np.arange(p), split.preprocessing.steps, Arm(motor.arm))
    d = motor_distances(drawn, o_v, split)
    assert floor["test_geometric_median"] <= floor["train_mean"] <= d["visual_test_distance"] < 0.66, d["visual_test_distance"]
    assert floor["test_geometric_median"] <= d["test_distance"] < 0.68, d["test_distance"]


def test_the_template_with_no_network_on_the_twenty_letters(dataset):
    """The strongest simple alternative the docs state the network against: per-letter training
    means with the network's precision recipe, 0.970 on the file-order split, 0.9725 on split
    seed 1; its cross-fitted training accuracy is below its test accuracy there (no in-sample
    optimism). Early fractions: the same online free energy the network's hypotheses use."""
    from pcaif_model.template import Template, cross_fitted_accuracy

    for seed, expected in ((None, 0.970), (1, 0.9725)):
        split = letter_split(dataset, tuple(ALPHABET), seed=seed)
        tpl = Template.fit(split.train, split.train_labels, 20)
        acc = tpl.accuracy(split.test, split.test_labels)
        assert acc["1"] == pytest.approx(expected, abs=1e-9), (seed, acc)
        assert acc["0.25"] < acc["0.5"] < acc["0.75"] < acc["1"]
        assert np.mean(tpl.recognized(split.test) == split.test_labels) == acc["1"]
        cross = cross_fitted_accuracy(split.train, split.train_labels, 20)
        assert 0.9 < cross["1"] < acc["1"], cross
