"""Training a motor network on the visual network's per-style predictions (issue 18's motor
route): the motor model of a letter set gets one cause vector per training trajectory, fitted to
the visual network's free run from that trajectory's fitted causes (:mod:`pcaif_model.style_motor`),
then its weights learn at those causes by the motor training's local rules through the controller
(:func:`pcaif_apps.training.train_motor`'s loop: the visual prediction is the only supervision,
no gradient through time), at the recipe's last rates: the motor model's training continued on the
per-style predictions."""

from __future__ import annotations

import copy
import time
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from pcaif_model.arm import Arm, ArmConfig
from pcaif_model.controller import ActiveInferenceController, ControllerConfig
from pcaif_model.episode import EpisodeRunner, PCRNNUnit, ReplayUnit
from pcaif_model.learning import LearningRates, LocalLearner
from pcaif_model.models import ModelFile
from pcaif_model.parameters import parameter
from pcaif_model.style import StyleCauses
from pcaif_model.style_mixture import free_runs
from pcaif_model.style_motor import fit_motor_causes, motor_writing
from pcaif_model.training_config import MotorTrainingConfig
from pcaif_model.validation import check_positive_int

__all__ = ["StyleMotorConfig", "train_style_motor", "last_rates"]


@dataclass(frozen=True)
class StyleMotorConfig:
    """The motor recipe the model was trained with (its rates, α_hᵐ, α_m), the Gauss–Newton steps
    of the causes' fit, and the local-rule iterations that follow at the fitted causes (0: none)."""

    recipe: MotorTrainingConfig
    fit_iterations: int = parameter(12, "Gauss–Newton steps of each motor cause vector's fit", lo=1, hi=1000)
    iterations: int = parameter(0, "local-rule iterations at the fitted causes (0: the fit only)", lo=0, hi=1_000_000)

    def __post_init__(self) -> None:
        if not isinstance(self.recipe, MotorTrainingConfig):
            raise ValueError(f"recipe must be a MotorTrainingConfig, got {self.recipe!r}")
        check_positive_int("fit_iterations", self.fit_iterations)
        if int(self.iterations) != self.iterations or self.iterations < 0:
            raise ValueError(f"iterations must be an integer ≥ 0, got {self.iterations}")


def last_rates(recipe: MotorTrainingConfig) -> LearningRates:
    """The rates the recipe's training ended at (its halvings applied)."""
    factor = 0.5 ** ((recipe.iterations - 1) // recipe.halve_every) if recipe.halve_every else 1.0
    return LearningRates.uniform(recipe.lr_out, recipe.lr_rec).scaled(out_factor=factor, rec_factor=factor)


def _tracking(motor: ModelFile, arm: Arm, causes: np.ndarray, targets: np.ndarray) -> float:
    """Mean distance per step of the motor network's free writing from ``causes`` to ``targets``."""
    return float(np.linalg.norm(motor_writing(motor.model, arm, causes, targets.shape[1]) - targets, axis=-1).mean())


def train_style_motor(visual: ModelFile, visual_style: StyleCauses, motor: ModelFile,
                      cfg: StyleMotorConfig) -> tuple[ModelFile, dict[str, Any]]:
    """The motor model of ``visual``'s letters with one cause vector per training trajectory of
    ``visual_style`` (the visual network's fitted causes), trained on the visual network's free runs
    from them; returns the new model file (``style``: the motor causes) and metrics."""
    if tuple(visual.letters) != tuple(motor.letters):
        raise ValueError(f"the visual model's letters {''.join(visual.letters)} differ from the motor model's "
                         f"{''.join(motor.letters)}")
    if visual_style.causes.shape[1] != visual.model.config.n_causes:
        raise ValueError(f"the visual style causes have {visual_style.causes.shape[1]} entries, the visual model "
                         f"{visual.model.config.n_causes} causes")
    steps = visual.preprocessing.steps
    arm = Arm(motor.arm or ArmConfig())
    t0 = time.perf_counter()
    targets = free_runs(visual.model, visual_style.causes, steps)
    labels = visual_style.labels
    onehot = motor.model.one_hot(labels)
    fitted = fit_motor_causes(motor.model, arm, targets, labels, cfg.fit_iterations)
    metrics: dict[str, Any] = {"config": {**asdict(cfg), "recipe": asdict(cfg.recipe)},
                               "tracking_one_hot": _tracking(motor, arm, onehot, targets),
                               "tracking_fitted": _tracking(motor, arm, fitted.causes, targets),
                               "cause_spread": float(fitted.spread().mean())}
    model = copy.deepcopy(motor.model)
    if cfg.iterations:
        learner = LocalLearner(model, last_rates(cfg.recipe), cfg.recipe.schedule)  # type: ignore[arg-type]
        runner = EpisodeRunner(ReplayUnit(targets), PCRNNUnit(model, alpha_h=cfg.recipe.alpha_h, learner=learner),
                               ActiveInferenceController(arm, ControllerConfig(alpha_m=cfg.recipe.alpha_m,
                                                                               threshold=cfg.recipe.threshold)))
        for _ in range(cfg.iterations):
            runner.run(fitted.causes, fitted.causes, steps, record=False)
    out = ModelFile(model=model, kind="motor", letters=motor.letters, preprocessing=motor.preprocessing, arm=motor.arm,
                    info={**motor.info, "style_motor": {k: v for k, v in metrics.items() if k != "config"}}, style=fitted)
    metrics["tracking_trained"] = _tracking(out, arm, fitted.causes, targets)
    if not np.isfinite(metrics["tracking_trained"]):
        raise FloatingPointError("the style motor network's training diverged")
    metrics["seconds"] = time.perf_counter() - t0
    return out, metrics
