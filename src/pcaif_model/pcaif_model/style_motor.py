"""The motor network in a style: one motor cause vector per training trajectory, and the causes
the visual network's inference passes to it (issue 18's motor route).

The visual network's causes fitted to each training trajectory (:mod:`pcaif_model.style_fit`)
give its per-style predictions: its free runs from them. The motor network gets one cause vector
per training trajectory: from its letter's one-hot, the causes whose writing through the arm's
forward kinematics, f(m), comes closest to the visual network's per-style prediction oᵛ of that
trajectory: the free energy of the causes with the sensory error f(m) − oᵛ and no prior,
minimised by the damped Gauss–Newton steps of :func:`pcaif_model.style_fit.minimise_free_energy`.
The supervision is in the visual space only, as in the motor training. (The weights can then
learn at these causes by the local rules through the controller:
:func:`pcaif_apps.style_motor_training.train_style_motor`.)

At test, the visual network sees the first half of a letter and its mixture posterior over the
letter's components (one per training trajectory, :mod:`pcaif_model.style_mixture`) gives
weights w (B, N); the motor network is passed, as its causes, the posterior-weighted mean
Σⱼ wⱼ cᵐⱼ of the components' motor cause vectors, or the MAP component's
(:func:`passed_causes`).
"""

from __future__ import annotations

from typing import cast

import numpy as np

from pcaif_model.arm import Arm
from pcaif_model.models import ModelFile
from pcaif_model.pcrnn import PCRNN
from pcaif_model.style import StyleCauses
from pcaif_model.style_fit import minimise_free_energy
from pcaif_model.style_mixture import free_runs
from pcaif_model.validation import check_array

__all__ = ["PASSING", "motor_writing", "fit_motor_causes", "passed_causes", "style_causes_of"]

PASSING = ("mean", "map")  # the posterior-weighted mean of the components' causes, or the MAP component's


def motor_writing(motor: PCRNN, arm: Arm, causes: np.ndarray, steps: int) -> np.ndarray:
    """What the motor network draws running free from ``causes`` (B, p): f(m) (B, steps, 2)."""
    causes = check_array("motor causes", causes, (None, motor.config.n_causes))
    m = free_runs(motor, causes, steps)
    return cast(np.ndarray, arm.forward(m.reshape(-1, m.shape[-1])).reshape(len(causes), steps, 2))


def fit_motor_causes(motor: PCRNN, arm: Arm, targets: np.ndarray, labels: np.ndarray,
                     iterations: int = 12) -> StyleCauses:
    """One motor cause vector per target (N, T, 2, the visual network's per-style predictions):
    from its letter's one-hot (``labels`` (N,)), the causes whose writing f(m) comes closest to it."""
    targets = check_array("the visual per-style predictions", targets, (None, None, 2))
    n, steps, _ = targets.shape
    labels = np.asarray(labels)
    if labels.shape != (n,):
        raise ValueError(f"motor causes: {labels.shape} labels for {n} targets: one label per target")
    start = motor.one_hot(labels).astype(float)
    causes = minimise_free_energy(lambda c: motor_writing(motor, arm, c, steps).reshape(len(c), -1),
                                  targets.reshape(n, -1), start, start, np.zeros((n, start.shape[1], start.shape[1])),
                                  1.0, iterations)
    return StyleCauses(causes=causes, labels=np.asarray(labels, dtype=int))


def passed_causes(weights: np.ndarray, style: StyleCauses, passing: str) -> np.ndarray:
    """The causes (B, p) passed to the motor network from the visual posterior's weights (B, N)
    over the components whose motor causes are ``style`` (N, p)."""
    if passing not in PASSING:
        raise ValueError(f"passing must be one of {', '.join(PASSING)}, got {passing!r}")
    n = len(style.causes)
    weights = check_array("the posterior weights", weights, (None, n))
    if (weights < 0).any() or not np.allclose(weights.sum(axis=1), 1.0):
        raise ValueError("the posterior weights must be ≥ 0 and sum to 1 in every row")
    if passing == "map":
        return cast(np.ndarray, style.causes[weights.argmax(axis=1)])
    return cast(np.ndarray, weights @ style.causes)


def style_causes_of(motor: ModelFile, components: int) -> StyleCauses:
    """The motor cause vectors of a motor model with style causes, one per component of the
    visual posterior (``components``); a clear error otherwise."""
    if motor.kind != "motor":
        raise ValueError(f"a motor model is needed to write in a style, got a {motor.kind} model")
    if motor.style is None:
        raise ValueError("this motor model has no style causes, so the visual network's inferred style cannot be "
                         "passed to it; make one with pcaif_apps.style_motor_training.train_style_motor (what "
                         "`pcaif experiment style` runs)")
    if motor.style.causes.shape != (components, motor.model.config.n_causes):
        raise ValueError(f"the motor model's style causes are {motor.style.causes.shape}, the visual posterior has "
                         f"{components} components of {motor.model.config.n_causes} causes")
    return motor.style
