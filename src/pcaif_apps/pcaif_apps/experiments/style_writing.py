"""The motor side of continuing a letter (both pathways): the motor network, told the letter,
writes through the arm what the visual network sees and then continues. The controller's goal
is the seen first half, then the visual network's continuation (the style it inferred from that
half); the active-inference correction moves the motor commands towards it step by step. The
writing is measured on the second half, against the true second half.

References through the same arm and controller: the goal the letter's prototype shifted to the
last seen point (what the strongest reference with no network would have the arm write), and the
motor network's own writing, uncorrected (α_m = 0). The controller's gain α_m is chosen on the
training split with its number of gradient steps a step: the setting whose writing comes closest
to the training trajectories given as goals."""

from __future__ import annotations

from typing import Any

import numpy as np

from pcaif_model.arm import Arm
from pcaif_model.controller import ActiveInferenceController, ControllerConfig
from pcaif_model.data import LetterSplit
from pcaif_model.episode import EpisodeRunner, PCRNNUnit, ReplayUnit
from pcaif_model.models import ModelFile
from pcaif_model.style import continuation_distance

__all__ = ["ALPHA_M_GRID", "ITERATIONS_GRID", "MOTOR_ALPHA_H", "choose_controller", "write_continuations", "write",
           "motor_labels"]

# α_m per trajectory and gradient steps a step: with one step the correction cannot build up (the
# motor network's state barely follows m*), and above α_m ≈ 0.02 ten steps diverge
ALPHA_M_GRID = (0.003, 0.005, 0.01, 0.015)
ITERATIONS_GRID = (1, 10, 30)
MOTOR_ALPHA_H = 1e-4  # the motor network's posterior gain towards m*, as in training and the graph


def write(motor: ModelFile, arm: Arm, goals: np.ndarray, causes: np.ndarray, config: ControllerConfig) -> np.ndarray:
    """The pen (B, T, 2) of the motor network from ``causes`` (B, p) writing through ``arm`` with
    the controller's goal ``goals`` (B, T, 2)."""
    runner = EpisodeRunner(ReplayUnit(goals), PCRNNUnit(motor.model, alpha_h=MOTOR_ALPHA_H),
                           ActiveInferenceController(arm, config))
    trace = runner.run(np.zeros((len(goals), 1)), causes, steps=goals.shape[1])
    return np.asarray(trace["pen"])


def motor_labels(motor: ModelFile, split: LetterSplit, labels: np.ndarray) -> np.ndarray:
    """The motor model's cause index of each split label."""
    names = list(motor.letters)
    missing = [c for c in split.letters if c not in names]
    if missing:
        raise ValueError(f"the motor model writes {''.join(names)}, not {''.join(missing)}")
    return np.array([names.index(split.letters[k]) for k in labels])


def choose_controller(motor: ModelFile, arm: Arm, split: LetterSplit, seen: int,
                      causes: np.ndarray | None = None) -> dict[str, Any]:
    """α_m and the gradient steps a step (:data:`ALPHA_M_GRID` × :data:`ITERATIONS_GRID`) whose
    writing of the training trajectories (each its own goal) comes closest to them on the second
    half; the motor network's causes ``causes`` (one row per training trajectory), else its
    letters' one-hot."""
    if causes is None:
        causes = motor.model.one_hot(motor_labels(motor, split, split.train_labels))
    grid = []
    for a in ALPHA_M_GRID:
        for it in ITERATIONS_GRID:
            pen = write(motor, arm, split.train, causes, ControllerConfig(alpha_m=a, iterations=it))
            grid.append({"alpha_m": a, "iterations": it,
                         "train_distance": float(continuation_distance(pen[:, seen:], split.train[:, seen:]).mean())})
    best = min(grid, key=lambda g: g["train_distance"])
    return {"alpha_m": best["alpha_m"], "iterations": best["iterations"], "train_distance": best["train_distance"],
            "grid": grid, "criterion": "mean distance per step of the second half written through the arm to the "
                                       "training trajectory given as the controller's goal"}


def write_continuations(motor: ModelFile, arm: Arm, split: LetterSplit, seen: int,
                        continuation: np.ndarray) -> dict[str, Any]:
    """The second half the arm writes with the controller's goal the seen half then
    ``continuation`` (B, T − seen, 2, the visual network's), against the true second halves; the
    same with the shifted prototype as the continuation, and uncorrected."""
    choice = choose_controller(motor, arm, split, seen)
    chosen = ControllerConfig(alpha_m=choice["alpha_m"], iterations=choice["iterations"])
    letters = motor_labels(motor, split, split.test_labels)
    prefix, rest = split.test[:, :seen], split.test[:, seen:]
    p = len(split.letters)
    protos = np.stack([split.train[split.train_labels == c].mean(axis=0) for c in range(p)])[split.test_labels]
    shifted = protos[:, seen:] - protos[:, seen - 1:seen] + prefix[:, -1:]
    out: dict[str, Any] = {"choice": choice}
    for name, cont, config in (("the visual network's continuation", continuation, chosen),
                               ("the prototype shifted to the last seen point", shifted, chosen),
                               ("uncorrected (the motor network's own writing)", continuation, ControllerConfig(alpha_m=0.0))):
        pen = write(motor, arm, np.concatenate([prefix, cont], axis=1), motor.model.one_hot(letters), config)[:, seen:]
        out[name] = {"distance_to_the_true_second_half": float(continuation_distance(pen, rest).mean()),
                     "distance_to_its_goal": float(continuation_distance(pen, cont).mean())}
    return out
