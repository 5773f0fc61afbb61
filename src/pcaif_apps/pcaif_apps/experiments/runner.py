"""The architecture in this process: a batch of episodes through :class:`EpisodeRunner` (the
step protocol the nodes share), as a function and as the in-process
:class:`~pcaif_model.settings.EpisodeBatchRunner`; and one PC-RNN running free from given causes."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from pcaif_model.arm import Arm
from pcaif_model.controller import ActiveInferenceController
from pcaif_model.episode import ArmSimulator, EpisodeRunner, PCRNNUnit, Trace
from pcaif_model.pcrnn import PCRNN
from pcaif_model.settings import EpisodeSettings

__all__ = ["run_architecture", "InProcessRunner", "free_causes_run"]


def run_architecture(visual: PCRNN, motor: PCRNN, arm: Arm, labels: np.ndarray, settings: EpisodeSettings,
                     episodes: Sequence[int] | None = None) -> Trace:
    """One batch of episodes through :class:`EpisodeRunner` (the step protocol of the nodes).

    alpha_m = alpha_h_m = 0 is the uncontrolled motor RNN (free run, disturbance still added to
    its output); alpha_h_v = 0 is the free-running visual RNN."""
    labels = np.asarray(labels, dtype=int)
    runner = EpisodeRunner(
        visual=PCRNNUnit(visual, alpha_h=settings.alpha_h_v),
        motor=PCRNNUnit(motor, alpha_h=settings.alpha_h_m),
        controller=ActiveInferenceController(arm, settings.controller_config()),
        plant=ArmSimulator(arm, settings.perturbation),
    )
    return runner.run(visual.one_hot(labels), motor.one_hot(labels), settings.steps,
                      episodes=list(episodes) if episodes is not None else None)


class InProcessRunner:
    """The :class:`~pcaif_model.settings.EpisodeBatchRunner` of this process: :func:`run_architecture`."""

    def run(self, visual: PCRNN, motor: PCRNN, arm: Arm, labels: np.ndarray, settings: EpisodeSettings,
            episodes: Sequence[int] | None = None) -> Trace:
        return run_architecture(visual, motor, arm, labels, settings, episodes)


def free_causes_run(model: PCRNN, causes: np.ndarray, steps: int) -> np.ndarray:
    """Free-running prediction (B, T, k) of a PC-RNN from given causes (B, p)."""
    unit = PCRNNUnit(model)
    unit.reset(causes)
    out = []
    for _ in range(steps):
        out.append(unit.predict())
        unit.correct(None)
    return np.stack(out, axis=1)
