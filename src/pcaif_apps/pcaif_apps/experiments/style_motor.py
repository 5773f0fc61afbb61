"""Issue 18's motor route in the style experiment: the style the visual network inferred from the
first half of a letter passed to the motor network as its causes.

The motor model gets one cause vector per training trajectory, trained on the visual network's
per-style predictions (:func:`pcaif_apps.style_motor_training.train_style_motor`). A test letter's
first half is seen by the visual network; its mixture posterior over the letter's components
(:mod:`pcaif_model.style_mixture`, the default's settings) weights the components, and the motor
network is passed the posterior-weighted mean of their motor cause vectors or the MAP component's
(:func:`pcaif_model.style_motor.passed_causes`). It then writes the letter through the arm:

- **corrected**: the controller's goal the seen half then the visual network's continuation (the
  default's), as in :mod:`pcaif_apps.experiments.style_writing`;
- **uncorrected** (α_m = 0): the motor network's own writing from the passed causes.

Both against the true second halves; beside them the same network from its letter's one-hot
causes and from its letter's centre (the mean of its motor cause vectors), and the visual
network's own free run from the same passing of its fitted causes (what the causes alone carry).

Chosen on the training split, each training trajectory's own component left out of its posterior
(cross-fitted): the passing and its σ (:data:`PASSING_NOISE`) by the uncorrected writing's second
half against the training trajectories', then α_m and the gradient steps by
:func:`pcaif_apps.experiments.style_writing.choose_controller` with the passed causes.
"""

from __future__ import annotations

import itertools
from dataclasses import replace
from typing import Any

import numpy as np

from pcaif_apps.experiments.context import QUICK_MOTOR, Context
from pcaif_apps.experiments.style_mixture import MIXTURE_GRID
from pcaif_apps.experiments.style_writing import choose_controller, motor_labels, write
from pcaif_apps.style_motor_training import StyleMotorConfig, train_style_motor
from pcaif_model.arm import Arm
from pcaif_model.controller import ControllerConfig
from pcaif_model.data import LetterSplit
from pcaif_model.models import ModelFile
from pcaif_model.style import StyleCauses, continuation_distance
from pcaif_model.style_mixture import (
    MixtureSettings,
    continue_from_mixture,
    free_runs,
)
from pcaif_model.style_motor import (
    PASSING,
    motor_writing,
    passed_causes,
    style_causes_of,
)
from pcaif_model.training_config import ALPHABET_MOTOR

__all__ = ["STYLE_MOTOR", "PASSING_NOISE", "style_motor_model", "choose_passing", "style_motor_rows"]

# the motor recipe each size's motor model was trained with, and the local-rule iterations tried
# after the fit (quick; 20 letters), kept only where they lower the tracking error (style_motor_rows)
STYLE_MOTOR = (StyleMotorConfig(QUICK_MOTOR, iterations=100), StyleMotorConfig(ALPHABET_MOTOR, iterations=100))
PASSING_NOISE = MIXTURE_GRID["noise"]  # σ of the posterior whose weights are passed (the MAP does not depend on it)


def _passed(visual: ModelFile, fitted: StyleCauses, motor: StyleCauses, observed: np.ndarray, labels: np.ndarray,
            seen: int, settings: MixtureSettings, passing: str, exclude: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(the motor causes passed (B, p), the same passing of the visual fitted causes (B, p))."""
    res = continue_from_mixture(visual.model, fitted, observed[:, :seen], observed.shape[1], settings, labels, exclude)
    return passed_causes(res.weights, motor, passing), passed_causes(res.weights, fitted, passing)


def choose_passing(visual: ModelFile, fitted: StyleCauses, motor: ModelFile, split: LetterSplit, seen: int,
                   settings: MixtureSettings, arm: Arm) -> dict[str, Any]:
    """The passing and σ whose uncorrected writing of the training trajectories' second halves,
    each one's own component left out, comes closest to them."""
    style = style_causes_of(motor, len(fitted.causes))
    own = np.arange(len(split.train))
    grid: list[dict[str, Any]] = []
    for passing, noise in itertools.chain([("map", settings.noise)], itertools.product(["mean"], PASSING_NOISE)):
        causes, _ = _passed(visual, fitted, style, split.train, split.train_labels, seen, replace(settings, noise=noise),
                            passing, own)
        pen = motor_writing(motor.model, arm, causes, split.train.shape[1])
        grid.append({"passing": passing, "noise": noise,
                     "train_distance": float(continuation_distance(pen[:, seen:], split.train[:, seen:]).mean())})
    best = min(grid, key=lambda g: g["train_distance"])
    return {"passing": best["passing"], "noise": best["noise"], "train_distance": best["train_distance"], "grid": grid,
            "criterion": "mean distance per step of the motor network's uncorrected second half, from the causes "
                         "passed by the posterior of the training trajectory's first half (its own component left "
                         "out), to the training trajectory's second half"}


def style_motor_model(visual: ModelFile, fitted: StyleCauses, motor: ModelFile,
                      cfg: StyleMotorConfig) -> tuple[ModelFile, dict[str, Any]]:
    """The style motor model (:func:`train_style_motor`) and its metrics; the local rules'
    iterations are kept only if they bring the writing nearer the per-style predictions than the
    fit alone (the training criterion, on the training split)."""
    styled, training = train_style_motor(visual, fitted, motor, cfg)
    training["kept"] = "trained" if training["tracking_trained"] < training["tracking_fitted"] else "fit only"
    return (styled if training["kept"] == "trained" else replace(styled, model=motor.model)), training


def style_motor_rows(ctx: Context, split: LetterSplit, seen: int, visual: ModelFile, fitted: StyleCauses,
                     settings: MixtureSettings, motor: ModelFile, continuation: np.ndarray) -> dict[str, Any]:
    """The motor route's rows (``numbers.writing``): the style motor model trained, the passing and
    the controller chosen on the training split, the test letters written through the arm."""
    ctx.log("style: training the motor network on the visual network's per-style predictions")
    styled, training = style_motor_model(visual, fitted, motor, ctx.size(*STYLE_MOTOR))
    arm = ctx.arm(styled)
    ctx.log("style: choosing how the inferred style is passed to the motor network")
    choice = choose_passing(visual, fitted, styled, split, seen, settings, arm)
    chosen = replace(settings, noise=choice["noise"])
    style = style_causes_of(styled, len(fitted.causes))
    train_causes, _ = _passed(visual, fitted, style, split.train, split.train_labels, seen, chosen, choice["passing"],
                              np.arange(len(split.train)))
    controller = choose_controller(styled, arm, split, seen, train_causes)
    config = ControllerConfig(alpha_m=controller["alpha_m"], iterations=controller["iterations"])
    causes, visual_causes = _passed(visual, fitted, style, split.test, split.test_labels, seen, chosen, choice["passing"])
    steps, rest = split.test.shape[1], split.test[:, seen:]
    goals = np.concatenate([split.test[:, :seen], continuation], axis=1)
    onehot = styled.model.one_hot(motor_labels(styled, split, split.test_labels))
    centre = style.centres[split.test_labels]

    def row(pen: np.ndarray) -> dict[str, float]:
        return {"distance_to_the_true_second_half": float(continuation_distance(pen[:, seen:], rest).mean()),
                "distance_to_the_visual_continuation": float(continuation_distance(pen[:, seen:], continuation).mean())}

    free = free_runs(visual.model, visual_causes, steps)
    spread = StyleCauses(causes=causes, labels=split.test_labels).spread()
    return {
        "motor_training": training, "choice": {**choice, "controller": controller},
        "passed_causes_spread_within_a_letter": float(np.mean(spread)),
        "corrected, from the passed causes": row(write(styled, arm, goals, causes, config)),
        "corrected, from the letter's one-hot causes": row(write(styled, arm, goals, onehot, config)),
        "uncorrected, from the passed causes": row(motor_writing(styled.model, arm, causes, steps)),
        "uncorrected, from the letter's one-hot causes": row(motor_writing(styled.model, arm, onehot, steps)),
        "uncorrected, from the letter's centre": row(motor_writing(styled.model, arm, centre, steps)),
        "the visual network's free run from the same passing of its fitted causes (no arm)": row(free),
        "passings": list(PASSING),
    }
