"""EpisodeSettings: one frozen, validated value for a batch of episodes; the in-process runner
that takes it; the node parameters the graph derives from it."""

from dataclasses import FrozenInstanceError, replace

import numpy as np
import pytest

from pcaif_apps.experiments.runner import InProcessRunner, run_architecture
from pcaif_model.arm import Arm, ArmConfig
from pcaif_model.episode import PerturbationConfig
from pcaif_model.pcrnn import PCRNN
from pcaif_model.pcrnn_parameters import PCRNNConfig
from pcaif_model.settings import EpisodeBatchRunner, EpisodeSettings


def test_settings_are_frozen_and_normalised():
    s = EpisodeSettings(np.float64(0.5), 1, steps=np.int64(7))
    assert type(s.alpha_m) is float and type(s.alpha_h_m) is float and type(s.steps) is int
    with pytest.raises(FrozenInstanceError):
        s.alpha_m = 1.0  # type: ignore[misc]
    assert s.controller_config().alpha_m == 0.5


@pytest.mark.parametrize("kwargs, message", [
    ({"alpha_m": -1.0}, "alpha_m must be ≥ 0"),
    ({"alpha_h_v": float("nan")}, "alpha_h_v must be finite"),
    ({"threshold": "x"}, "threshold must be a number"),
    ({"scale": 0.0}, "scale must be > 0"),
    ({"rotation": float("inf")}, "rotation must be finite"),
    ({"steps": 0}, "steps must be > 0"),
    ({"steps": 2.5}, "steps must be a positive integer"),
    ({"perturbation": {"sigma2": 0.1}}, "perturbation must be a PerturbationConfig"),
])
def test_bad_settings_are_refused_naming_the_field(kwargs, message):
    with pytest.raises(ValueError, match=message):
        EpisodeSettings(**kwargs)


def test_the_in_process_runner_is_run_architecture():
    rng = np.random.default_rng(0)
    visual = PCRNN.random(PCRNNConfig(n_hidden=8, n_out=2, n_causes=2), rng)
    motor = PCRNN.random(PCRNNConfig(n_hidden=8, n_out=3, n_causes=2), rng)
    arm = Arm(ArmConfig())
    settings = EpisodeSettings(0.02, 0.01, 0.1, perturbation=PerturbationConfig(sigma2=0.3, t0=2), steps=6)
    runner: EpisodeBatchRunner = InProcessRunner()
    a = runner.run(visual, motor, arm, np.array([0, 1]), settings, episodes=[3, 4])
    b = run_architecture(visual, motor, arm, np.array([0, 1]), settings, [3, 4])
    assert a["pen"].shape == (2, 6, 2)
    assert all(np.array_equal(a[k], b[k]) for k in a.signals)
    offset = run_architecture(visual, motor, arm, np.array([0, 1]),
                              replace(settings, perturbation=replace(settings.perturbation, kind="offset")), [3, 4])
    assert np.all(offset["p"][:, 4] == offset["p"][:, 5]) and not np.array_equal(offset["p"], a["p"])
