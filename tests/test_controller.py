"""Active-inference controller and the step protocol."""

import numpy as np
import pytest

from pcaif_model.arm import Arm
from pcaif_model.controller import (
    ActiveInferenceController,
    ControllerConfig,
    inverse_visual_transform,
    visual_transform,
)
from pcaif_model.episode import (
    ArmSimulator,
    EpisodeRunner,
    PCRNNUnit,
    PerturbationConfig,
    ReplayUnit,
    perturbation_noise,
)
from pcaif_model.pcrnn import PCRNN
from pcaif_model.pcrnn_parameters import PCRNNConfig


def test_correction_is_a_gradient_step_on_the_squared_sensory_error():
    ctrl = ActiveInferenceController(Arm(), ControllerConfig(alpha_m=0.003))
    rng = np.random.default_rng(0)
    m = rng.normal(scale=0.5, size=(4, 3))
    goal = rng.normal(size=(4, 2))
    out = ctrl.step(m, goal)
    arm = Arm()
    for b in range(4):
        grad = np.zeros(3)
        for j in range(3):
            d = np.zeros(3)
            d[j] = 1e-6
            def e(mm, b=b):
                return np.sum((arm.forward(mm[None])[0] - goal[b]) ** 2)
            grad[j] = (e(m[b] + d) - e(m[b] - d)) / 2e-6
        np.testing.assert_allclose(out.m_star[b], m[b] - 0.003 * grad, atol=1e-8)
    np.testing.assert_allclose(out.o_m, arm.forward(m))
    np.testing.assert_allclose(out.error_sq, np.sum((out.o_m - goal) ** 2, axis=1))
    # a small step lowers every trajectory's error: the gain is per trajectory, not per batch
    after = np.sum((arm.forward(out.m_star) - goal) ** 2, axis=1)
    assert np.all(after < out.error_sq)
    single = ctrl.step(m[:1], goal[:1])
    np.testing.assert_allclose(single.m_star, out.m_star[:1], atol=1e-15)


def test_intermittent_control_fires_only_above_the_threshold():
    ctrl = ActiveInferenceController(Arm(), ControllerConfig(threshold=0.01))
    m = np.zeros((3, 3))
    goal = np.array([[0.0, 0.0], [0.1, 0.0], [0.2, 0.0]])  # ‖e‖²/2 = 0, 0.005, 0.02
    out = ctrl.step(m, goal)
    assert out.active.tolist() == [False, False, True]
    np.testing.assert_array_equal(out.m_star[:2], m[:2])
    assert not np.allclose(out.m_star[2], m[2])


def test_scaling_and_rotation_of_the_visual_prediction():
    o = np.array([[1.0, 0.0], [0.0, 2.0]])
    np.testing.assert_allclose(visual_transform(o, 2.0, np.pi / 2), [[0.0, 2.0], [-4.0, 0.0]], atol=1e-12)
    np.testing.assert_allclose(inverse_visual_transform(visual_transform(o, 0.6, 0.3), 0.6, 0.3), o, atol=1e-12)
    ctrl = ActiveInferenceController(Arm(), ControllerConfig(scale=0.5, rotation=np.pi / 6))
    out = ctrl.step(np.zeros((2, 3)), o)
    np.testing.assert_allclose(out.goal, visual_transform(o, 0.5, np.pi / 6))
    np.testing.assert_allclose(visual_transform(out.visual_target, 0.5, np.pi / 6), out.o_m, atol=1e-12)


@pytest.mark.parametrize(
    "kwargs, message",
    [({"alpha_m": -1.0}, "alpha_m"), ({"threshold": float("nan")}, "threshold"), ({"scale": 0.0}, "scale"), ({"iterations": 0}, "iterations")],
)
def test_bad_controller_parameters(kwargs, message):
    with pytest.raises(ValueError, match=message):
        ControllerConfig(**kwargs)


def test_controller_refuses_bad_inputs():
    ctrl = ActiveInferenceController()
    with pytest.raises(ValueError, match="visual prediction o_v"):
        ctrl.step(np.zeros((2, 3)), np.zeros((3, 2)))
    with pytest.raises(ValueError, match="motor prediction m contains"):
        ctrl.step(np.array([[np.nan, 0, 0]]), np.zeros((1, 2)))


def test_perturbation_is_zero_up_to_t0_and_reproducible():
    cfg = PerturbationConfig(sigma2=0.4, t0=10, seed=7)
    a = perturbation_noise(cfg, episode=3, steps=60, n_joints=3)
    assert np.all(a[:11] == 0) and np.all(a[11:] != 0)
    np.testing.assert_array_equal(a, perturbation_noise(cfg, 3, 60, 3))
    assert not np.allclose(a, perturbation_noise(cfg, 4, 60, 3))
    assert abs(np.var(perturbation_noise(PerturbationConfig(0.4, -1, 1), 0, 20000, 3)) - 0.4) < 0.02
    with pytest.raises(ValueError, match="sigma2"):
        PerturbationConfig(sigma2=-0.1)
    held = perturbation_noise(PerturbationConfig(sigma2=0.4, t0=10, seed=7, kind="offset"), 3, 60, 3)
    assert np.all(held[:11] == 0)
    np.testing.assert_array_equal(held[11:], np.broadcast_to(a[11], (49, 3)))  # the draw of t₀ + 1, held
    with pytest.raises(ValueError, match="kind"):
        PerturbationConfig(kind="pink")


def small_models():
    v = PCRNN.random(PCRNNConfig(n_hidden=20, n_causes=2, n_out=2), seed=1)
    m = PCRNN.random(PCRNNConfig(n_hidden=20, n_causes=2, n_out=3), seed=2)
    return v, m


def test_episode_rows_are_independent_and_the_protocol_is_consistent():
    v, m = small_models()
    ctrl = ActiveInferenceController(Arm(), ControllerConfig(alpha_m=0.01))
    plant = ArmSimulator(Arm(), PerturbationConfig(sigma2=0.2, t0=5, seed=1))
    def run(rows, eps):
        return EpisodeRunner(PCRNNUnit(v, 0.01, 0.01, project=True), PCRNNUnit(m, 0.1), ctrl, plant).run(
            v.one_hot(rows), m.one_hot(rows), steps=30, episodes=eps)
    both = run([0, 1], [0, 1])
    second = run([1], [1])
    for name, arr in both.signals.items():
        np.testing.assert_allclose(arr[1:], second[name], atol=1e-12, err_msg=name)
    tr = both
    np.testing.assert_allclose(tr["o_m"], Arm().forward((tr["m"] + tr["p"]).reshape(-1, 3)).reshape(2, 30, 2))
    np.testing.assert_allclose(tr["pen"], Arm().forward(tr["m_star"].reshape(-1, 3)).reshape(2, 30, 2))
    np.testing.assert_allclose(tr["eps_m"], tr["m"] - tr["m_star"])
    np.testing.assert_allclose(tr["error"], tr["o_m"] - tr["o_v"])
    np.testing.assert_allclose(tr["c_v"].sum(-1), 1.0)


def test_a_replayed_free_run_stands_in_for_the_visual_model():
    v, m = small_models()
    ctrl = ActiveInferenceController(Arm(), ControllerConfig(alpha_m=0.01))
    live = EpisodeRunner(PCRNNUnit(v), PCRNNUnit(m, 0.1), ctrl).run(v.one_hot([0, 1]), m.one_hot([0, 1]), 25)
    replay = EpisodeRunner(ReplayUnit(live["o_v"]), PCRNNUnit(m, 0.1), ctrl).run(v.one_hot([0, 1]), m.one_hot([0, 1]), 25)
    for name in ("m", "m_star", "o_m", "pen", "eps_v"):
        np.testing.assert_array_equal(live[name], replay[name], err_msg=name)
