"""BPTT of the baselines: analytic gradients against central finite differences, and training
that actually reduces the loss."""

import numpy as np
import pytest

from pcaif_apps.baselines import (
    MTRNN,
    RNNFM,
    Adam,
    LeakyRNN,
    MTRNNConfig,
    RNNFMConfig,
    mtrnn_loss,
    rnn_fm_loss,
    train_mtrnn,
    train_rnn_fm,
)
from pcaif_model.arm import Arm


def numeric_grad(f, x, eps=1e-6):
    g = np.zeros_like(x)
    for i in np.ndindex(x.shape):
        old = x[i]
        x[i] = old + eps
        a = f()
        x[i] = old - eps
        b = f()
        x[i] = old
        g[i] = (a - b) / (2 * eps)
    return g


def assert_close(analytic, numeric, what):
    scale = max(np.abs(numeric).max(), 1e-8)
    err = np.abs(analytic - numeric).max() / scale
    assert err < 1e-5, f"{what}: relative gradient error {err:.2e}"


def test_leaky_rnn_gradients_two_timescales_with_input():
    rng = np.random.default_rng(3)
    tau = np.array([1.0, 2.0, 5.0, 5.0, 10.0, 10.0])
    net = LeakyRNN(tau, n_read=3, n_out=2, n_in=2, rng=rng, w_scale=1.5)
    net.params["b"] = rng.standard_normal(6) * 0.3
    u0 = rng.standard_normal((3, 6))
    c = np.eye(2)[[0, 1, 1]]
    target = rng.standard_normal((3, 9, 2))

    def loss():
        return 0.5 * np.sum((net.forward(u0, 9, c).y - target) ** 2)

    cache = net.forward(u0, 9, c)
    grads, du0 = net.backward(cache, cache.y - target)
    for name in LeakyRNN.NAMES:
        assert_close(grads[name], numeric_grad(loss, net.params[name]), name)
    assert_close(du0, numeric_grad(loss, u0), "u0")


@pytest.mark.parametrize("with_motor", [True, False])
def test_mtrnn_loss_gradients(with_motor):
    rng = np.random.default_rng(5)
    model = MTRNN(MTRNNConfig(n_hidden=8), 3, rng)
    u0 = rng.standard_normal((2, 8))
    m_t = rng.standard_normal((2, 7, 3)) if with_motor else None
    o_t = rng.standard_normal((2, 7, 2))
    _, grads, du0 = mtrnn_loss(model, u0, m_t, o_t, motor_weight=0.7)
    f = lambda: mtrnn_loss(model, u0, m_t, o_t, motor_weight=0.7)[0]  # noqa: E731
    for name in ("W", "b", "W_o", "b_o"):
        assert_close(grads[name], numeric_grad(f, model.rnn.params[name]), name)
    assert_close(du0, numeric_grad(f, u0), "u0")


def test_rnn_fm_gradients_through_the_forward_model():
    rng = np.random.default_rng(7)
    model = RNNFM(RNNFMConfig(n_hidden=6), n_classes=3)
    arm = Arm()
    labels = np.array([0, 2, 1])
    targets = rng.standard_normal((3, 8, 2))
    _, grads, _ = rnn_fm_loss(model, labels, targets, arm)
    f = lambda: rnn_fm_loss(model, labels, targets, arm)[0]  # noqa: E731
    for name in ("W", "U", "b", "W_o", "b_o", "u0"):
        assert_close(grads[name], numeric_grad(f, model.rnn.params[name]), name)


def test_a_wrong_gradient_is_detected():
    """The check itself can fail: a perturbed analytic gradient does not pass."""
    rng = np.random.default_rng(1)
    net = LeakyRNN(np.full(4, 3.0), n_read=4, n_out=2, rng=rng)
    u0 = rng.standard_normal((1, 4))
    target = rng.standard_normal((1, 5, 2))
    cache = net.forward(u0, 5)
    grads, _ = net.backward(cache, cache.y - target)
    num = numeric_grad(lambda: 0.5 * np.sum((net.forward(u0, 5).y - target) ** 2), net.params["W"])
    with pytest.raises(AssertionError):
        assert_close(grads["W"] * 1.01, num, "W")


def test_adam_minimises_a_quadratic():
    x = {"x": np.array([3.0, -2.0])}
    opt = Adam(x, lr=0.1)
    for _ in range(500):
        opt.step({"x": 2 * x["x"]})
    assert np.abs(x["x"]).max() < 1e-2


def test_rnn_fm_training_reduces_the_visual_error():
    t = np.linspace(0, 1, 60)
    targets = np.stack([np.stack([-2 * np.sin(2 * np.pi * t), 2 * (np.cos(2 * np.pi * t) - 1)], -1),
                        np.stack([-3 * t, -1.5 * t], -1)])
    before = np.linalg.norm(rnn_fm_loss(RNNFM(RNNFMConfig(seed=0), 2), np.arange(2), targets, Arm())[2] - targets,
                            axis=-1).mean()
    res = train_rnn_fm(targets, RNNFMConfig(iterations=300, seed=0))
    after = np.linalg.norm(res["drawn"] - targets, axis=-1).mean()
    assert after < 0.5 * before, (before, after)


def test_mtrnn_babbling_learns_the_visual_consequence_of_its_motor_output():
    arm = Arm()
    cfg = MTRNNConfig(n_hidden=20, babbling_iterations=400, imitation_iterations=1, inference_steps=1, seed=0)
    u0 = np.random.default_rng(99).standard_normal((64, 20)) * cfg.babbling_init_std

    def explained(model):
        """Fraction of the variance of f(m) that the MTRNN's visual output predicts."""
        _, m, o_hat = model.generate(u0, 30)
        f = arm.forward(m.reshape(-1, 3)).reshape(64, 30, 2)
        return 1.0 - np.sum((o_hat - f) ** 2) / np.sum((f - f.mean(axis=(0, 1))) ** 2)

    before = explained(MTRNN(cfg, 3, np.random.default_rng(cfg.seed)))
    res = train_mtrnn(np.zeros((1, 30, 2)), cfg, arm)
    after = explained(res["model"])
    assert before < 0.2 and after > 0.6, (before, after)
    assert np.isfinite(res["drawn"]).all() and res["drawn"].shape == (1, 30, 2)


def _two_strokes():
    """Two letter-like targets starting at (0, 0), where the pen is at m = 0: a loop and a stroke."""
    t = np.linspace(0, 1, 60)
    return np.stack([np.stack([-2 * np.sin(2 * np.pi * t), 2 * (np.cos(2 * np.pi * t) - 1)], -1),
                     np.stack([-3 * t, -1.5 * t], -1)])


@pytest.mark.slow
def test_mtrnn_learns_to_draw_its_targets():
    """Babbling, then imitation with inference of u₀, draws the targets: far better than the best
    babbled drawing (babbling only, no inference) and than the pen left at the start (2.09 here).
    Measured: 1.48 babbled, 0.59 drawn. The former implementation (its own outputs as babbling
    targets, exploration noise, unbounded inference) failed it: 3.77 babbled, 5.79 drawn."""
    targets = _two_strokes()
    kw = dict(babbling_iterations=300, imitation_iterations=200, inference_steps=5, seed=1)
    dist = lambda res: float(np.linalg.norm(res["drawn"] - targets, axis=-1).mean())  # noqa: E731
    babbled = dist(train_mtrnn(targets, MTRNNConfig(**{**kw, "imitation_iterations": 0, "inference_steps": 0})))
    res = train_mtrnn(targets, MTRNNConfig(**kw))
    drawn = dist(res)
    assert drawn < 0.6 * babbled and drawn < 1.0, (babbled, drawn)
    # the visual prediction agrees with what the arm draws (the model stays coherent)
    assert float(np.linalg.norm(res["o_hat"] - res["drawn"], axis=-1).mean()) < 0.5
    assert res["imitation_curve"][-1][2] < res["imitation_curve"][0][2]


def test_mtrnn_babbling_keeps_its_repertoire():
    """Literal babbling (the MTRNN generating its own motor targets) collapses every initial state
    onto one trajectory; the frozen-generator babbling keeps the trajectories apart (measured:
    end-point spread 4.2 against 0.96)."""
    u0 = np.random.default_rng(4).standard_normal((64, 20)) * 2.0
    spread = {}
    for gen in ("initial", "current"):
        cfg = MTRNNConfig(n_hidden=20, babbling_iterations=300, imitation_iterations=0, inference_steps=0,
                          babbling_generator=gen, seed=0)
        _, m, _ = train_mtrnn(np.zeros((1, 30, 2)), cfg)["model"].generate(u0, 30)
        spread[gen] = float(Arm().forward(m[:, -1]).std(axis=0).sum())  # spread of the end points
    assert spread["initial"] > 3 * spread["current"], spread
