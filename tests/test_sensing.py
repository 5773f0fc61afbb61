"""Control through the measured pen: the sensor's noise and delay, the three sensory errors, and
their agreement where they must agree."""

from __future__ import annotations

import numpy as np
import pytest

from pcaif_model.arm import Arm
from pcaif_model.controller import ActiveInferenceController, ControllerConfig
from pcaif_model.episode import (
    ArmSimulator,
    EpisodeRunner,
    PCRNNUnit,
    PerturbationConfig,
)
from pcaif_model.pcrnn import PCRNN
from pcaif_model.pcrnn_parameters import PCRNNConfig, PCRNNWeights
from pcaif_model.sensing import (
    MeasuredError,
    PenSensor,
    SensingConfig,
    SensorConfig,
    SensoryChannel,
    SensorySource,
    sensor_noise,
)


def _models():
    mcfg = PCRNNConfig(n_hidden=12, n_causes=2, n_out=3, n_factors=6)
    vcfg = PCRNNConfig(n_hidden=12, n_causes=2, n_out=2, n_factors=6)
    return (PCRNN(vcfg, PCRNNWeights.initialise(vcfg, np.random.default_rng(1))),
            PCRNN(mcfg, PCRNNWeights.initialise(mcfg, np.random.default_rng(2))))


def _run(sensing=None, sensor=None, body=None, steps=20, sigma2=0.3):
    visual, motor = _models()
    arm = Arm()
    plant = ArmSimulator(body or arm, PerturbationConfig(sigma2=sigma2, t0=3, seed=1))
    channel = SensoryChannel(arm, sensing, sensor) if sensing is not None else None
    model = channel.forward_model if channel else arm
    runner = EpisodeRunner(PCRNNUnit(visual), PCRNNUnit(motor, 0.01),
                           ActiveInferenceController(model, ControllerConfig(alpha_m=0.03)), plant, sensing=channel)
    return runner.run(visual.one_hot([0, 1]), motor.one_hot([0, 1]), steps, episodes=[4, 5])


def test_noise_is_seeded_per_episode():
    cfg = SensorConfig(sigma=0.5, delay=2, seed=3)
    a, b = sensor_noise(cfg, 4, 50), sensor_noise(cfg, 4, 50)
    assert np.array_equal(a, b) and not np.allclose(a, sensor_noise(cfg, 5, 50))
    assert 0.35 < a.std() < 0.65
    assert not sensor_noise(SensorConfig(), 0, 5).any()
    sensor = PenSensor(cfg)
    sensor.begin([4], 50)
    assert np.array_equal(sensor.measure(7, np.zeros((1, 2))), a[None, 7])


@pytest.mark.parametrize("bad, match", [
    (dict(sigma=-0.1), "sigma"), (dict(sigma=float("nan")), "sigma"), (dict(delay=-1), "delay"),
    (dict(delay=1.5), "delay"), (dict(seed=-2), "seed"),
])
def test_sensor_config_is_validated(bad, match):
    with pytest.raises(ValueError, match=match):
        SensorConfig(**bad)


def test_sensing_config_is_validated():
    with pytest.raises(ValueError, match="sensory_source must be one of forward_model, measured"):
        SensingConfig(source="camera")
    with pytest.raises(ValueError, match="needs sensory_source = measured"):
        SensingConfig(compensate=True)
    with pytest.raises(ValueError, match="differs"):
        SensoryChannel(Arm(), SensingConfig(SensorySource.MEASURED, delay=2), SensorConfig(delay=1))
    assert SensingConfig("measured").source is SensorySource.MEASURED


def test_compensation_without_noise_equals_forward_model_control_at_any_delay():
    """With the right f and a noiseless sensor, yₛ − f(uₛ) = 0: compensated measured control is
    forward-model control, whatever the delay."""
    ref = _run()
    for k in (0, 3):
        tr = _run(SensingConfig(SensorySource.MEASURED, True, k), SensorConfig(0.0, k))
        np.testing.assert_allclose(tr["m_star"], ref["m_star"], atol=1e-12)


def test_measured_error_is_the_delayed_noisy_pen():
    k, sigma = 2, 0.1
    tr = _run(SensingConfig(SensorySource.MEASURED, False, k), SensorConfig(sigma, k, seed=0))
    noise = np.stack([sensor_noise(SensorConfig(sigma, k, 0), e, 20) for e in (4, 5)])
    readings = tr["pen"] + noise
    # step t's oᵐ is the reading of step t − 1 − k; before any reading, the forward model's f(m̃)
    np.testing.assert_allclose(tr["o_m"][:, k + 1:], readings[:, : 20 - k - 1], atol=1e-12)
    np.testing.assert_allclose(tr["o_m"][:, : k + 1],
                               Arm().forward((tr["m"] + tr["p"])[:, : k + 1].reshape(-1, 3)).reshape(2, k + 1, 2))


def test_measurement_sees_a_changed_body_the_forward_model_does_not():
    from dataclasses import replace

    from pcaif_model.arm import ArmConfig
    body = Arm(replace(ArmConfig(), link_lengths=(7.0, 3.0, 2.0)))
    fm = _run(body=body, sigma2=0.0)
    comp = _run(SensingConfig(SensorySource.MEASURED, True, 0), SensorConfig(), body=body, sigma2=0.0)
    # the forward model believes its prediction; the measured error carries the body's offset
    assert np.abs(fm["error"][:, 1:]).mean() < np.abs(comp["error"][:, 1:]).mean()


def test_a_missing_reading_is_an_error():
    err = MeasuredError(Arm(), SensingConfig(SensorySource.MEASURED, False, 0))
    err.begin()
    with pytest.raises(ValueError, match="no pen reading of step 0"):
        err.before_step(1, np.zeros((1, 3)))
