"""The motor network in a style (pcaif_model.style_motor, pcaif_apps.style_motor_training): motor
causes fitted to writings reproduce them through the arm, the causes passed are the visual
posterior's mean or MAP component's, and bad input is refused (a motor model without style causes,
wrong dimensions)."""

from __future__ import annotations

import numpy as np
import pytest

from pcaif_apps.style_motor_training import StyleMotorConfig, train_style_motor
from pcaif_model.arm import Arm, ArmConfig
from pcaif_model.models import ModelFile
from pcaif_model.pcrnn import PCRNN
from pcaif_model.pcrnn_parameters import PCRNNConfig
from pcaif_model.preprocessing import Preprocessing
from pcaif_model.style import StyleCauses
from pcaif_model.style_motor import (
    fit_motor_causes,
    motor_writing,
    passed_causes,
    style_causes_of,
)
from pcaif_model.training_config import MotorTrainingConfig

pytestmark = pytest.mark.unit

ARM = Arm(ArmConfig())


def _motor(seed: int = 1) -> PCRNN:
    return PCRNN.random(PCRNNConfig(n_hidden=16, n_causes=2, n_out=ARM.n_joints, n_factors=8), seed)


def test_motor_causes_fitted_to_writings_the_motor_network_made_reproduce_them_through_the_arm():
    motor = _motor()
    labels = np.array([0, 0, 1, 1])
    truth = motor.one_hot(labels) + np.random.default_rng(0).normal(0, 0.3, (4, 2))
    targets = motor_writing(motor, ARM, truth, 20)
    fitted = fit_motor_causes(motor, ARM, targets, labels)
    before = np.linalg.norm(motor_writing(motor, ARM, motor.one_hot(labels), 20) - targets, axis=-1).mean()
    after = np.linalg.norm(motor_writing(motor, ARM, fitted.causes, 20) - targets, axis=-1).mean()
    assert after < 0.05 * before, (before, after)
    np.testing.assert_array_equal(fitted.labels, labels)


def test_the_causes_passed_are_the_posteriors_mean_or_its_map_component():
    style = StyleCauses(causes=np.array([[1.0, 0.0], [0.8, 0.3], [0.0, 1.0]]), labels=np.array([0, 0, 1]))
    w = np.array([[0.2, 0.8, 0.0], [0.0, 0.1, 0.9]])
    np.testing.assert_allclose(passed_causes(w, style, "mean"), [[0.84, 0.24], [0.08, 0.93]])
    np.testing.assert_array_equal(passed_causes(w, style, "map"), style.causes[[1, 2]])
    with pytest.raises(ValueError, match="passing must be one of mean, map"):
        passed_causes(w, style, "median")
    with pytest.raises(ValueError, match=r"posterior weights has shape \(2, 2\), expected \(any, 3\)"):
        passed_causes(w[:, :2], style, "mean")
    with pytest.raises(ValueError, match="sum to 1"):
        passed_causes(2 * w, style, "mean")


def _files(style: StyleCauses | None = None) -> tuple[ModelFile, ModelFile]:
    pre = Preprocessing(steps=12)
    visual = ModelFile(model=PCRNN.random(PCRNNConfig(n_hidden=10, n_causes=2, n_out=2), 0), kind="visual",
                       letters=("a", "b"), preprocessing=pre)
    return visual, ModelFile(model=_motor(), kind="motor", letters=("a", "b"), preprocessing=pre, arm=ArmConfig(),
                             style=style)


def test_a_motor_model_without_style_causes_or_of_other_dimensions_is_refused():
    visual, motor = _files()
    with pytest.raises(ValueError, match="this motor model has no style causes.*train_style_motor"):
        style_causes_of(motor, 4)
    with pytest.raises(ValueError, match="a motor model is needed to write in a style, got a visual model"):
        style_causes_of(visual, 4)
    fitted = StyleCauses(causes=np.eye(2)[[0, 0, 1]], labels=np.array([0, 0, 1]))
    _, styled = _files(fitted)
    assert style_causes_of(styled, 3) is styled.style
    with pytest.raises(ValueError, match=r"style causes are \(3, 2\), the visual posterior has 4 components of 2"):
        style_causes_of(styled, 4)
    with pytest.raises(ValueError, match=r"motor causes has shape \(3, 3\), expected \(any, 2\)"):
        motor_writing(motor.model, ARM, np.eye(3), 5)
    with pytest.raises(ValueError, match=r"\(2,\) labels for 3 targets: one label per target"):
        fit_motor_causes(motor.model, ARM, np.zeros((3, 5, 2)), np.array([0, 1]))
    cfg = StyleMotorConfig(MotorTrainingConfig(iterations=10), iterations=1)
    with pytest.raises(ValueError, match="visual style causes have 3 entries, the visual model 2 causes"):
        train_style_motor(visual, StyleCauses(causes=np.eye(3), labels=np.arange(3)), motor, cfg)
    other = ModelFile(model=motor.model, kind="motor", letters=("a", "c"), preprocessing=motor.preprocessing)
    with pytest.raises(ValueError, match="letters ab differ from the motor model's ac"):
        train_style_motor(visual, fitted, other, cfg)
    with pytest.raises(ValueError, match="iterations must be an integer ≥ 0"):
        StyleMotorConfig(MotorTrainingConfig(), iterations=-1)


def test_the_style_motor_model_carries_its_causes_and_learns_by_the_local_rules():
    visual, motor = _files()
    fitted = StyleCauses(causes=np.eye(2)[[0, 0, 1]] + 0.1, labels=np.array([0, 0, 1]))
    styled, metrics = train_style_motor(visual, fitted, motor, StyleMotorConfig(MotorTrainingConfig(iterations=10), iterations=2))
    assert styled.style is not None and styled.style.causes.shape == (3, 2) and styled.kind == "motor"
    assert metrics["tracking_fitted"] < metrics["tracking_one_hot"]
    assert not np.allclose(styled.model.weights.w_out, motor.model.weights.w_out)  # the local rules changed it
    np.testing.assert_array_equal(motor.model.weights.w_out, _motor().weights.w_out)  # the given model is untouched
