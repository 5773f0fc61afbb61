"""The PC-RNN equations, its local learning rules and its input checks."""

import numpy as np
import pytest

from pcaif_model.learning import LearningRates, LocalLearner, local_gradients
from pcaif_model.pcrnn import PCRNN, PCRNNState, project_causes
from pcaif_model.pcrnn_parameters import PCRNNConfig, PCRNNWeights


@pytest.fixture
def model():
    return PCRNN.random(PCRNNConfig(n_hidden=12, n_causes=3, n_out=2, tau=5.0), seed=3)


def step_state(model, batch=4, seed=0):
    rng = np.random.default_rng(seed)
    return PCRNNState(h=rng.normal(size=(batch, 12)), c=rng.dirichlet(np.ones(3), size=batch), t=1)


def test_prior_is_the_papers_top_down_equation(model):
    s = step_state(model)
    w, tau = model.weights, model.config.tau
    pr = model.prior(s)
    for b in range(s.batch):
        a = w.w_p.T @ np.tanh(s.h[b])
        g = w.w_c.T @ s.c[b]
        h = (1 - 1 / tau) * s.h[b] + (1 / tau) * w.w_f @ (a * g)
        np.testing.assert_allclose(pr.h[b], h, atol=1e-13)
        np.testing.assert_allclose(pr.x[b], w.w_out.T @ np.tanh(h), atol=1e-13)


def test_first_step_predicts_from_the_initial_state(model):
    s = model.reset(model.one_hot([0, 2]))
    pr = model.prior(s)
    np.testing.assert_allclose(pr.h, np.tile(model.weights.h_init, (2, 1)))
    assert pr.tanh_h_prev is None


def test_posterior_is_gradient_descent_on_the_output_error(model):
    """h*ₜ = hₜ − α_h ∂(½‖εₜ‖²)/∂hₜ: compare with finite differences."""
    s = step_state(model, batch=1)
    pr = model.prior(s)
    target = np.array([[0.3, -0.2]])
    alpha = 0.05
    post = model.posterior(pr, target, alpha_h=alpha)

    def loss(h):
        return 0.5 * np.sum((np.tanh(h) @ model.weights.w_out - target) ** 2)

    grad = np.zeros(12)
    for i in range(12):
        d = np.zeros((1, 12))
        d[0, i] = 1e-6
        grad[i] = (loss(pr.h + d) - loss(pr.h - d)) / 2e-6
    np.testing.assert_allclose(post.h[0], pr.h[0] - alpha * grad, atol=1e-9)
    np.testing.assert_allclose(post.eps_h, pr.h - post.h)
    np.testing.assert_allclose(post.eps, pr.x - target)


def test_cause_update_is_gradient_descent_on_the_hidden_error(model):
    """cₜ = cₜ₋₁ − α_c ∂(½‖hₜ(c) − h*ₜ‖²)/∂c · τ (the paper's rule omits the 1/τ of the prior)."""
    s = step_state(model, batch=1)
    pr = model.prior(s)
    post = model.posterior(pr, np.array([[1.0, -1.0]]), alpha_h=0.1, alpha_c=0.2)

    def hidden_loss(c):
        return 0.5 * np.sum((model.prior(PCRNNState(h=s.h, c=c, t=1)).h - post.h) ** 2)

    grad = np.zeros(3)
    for i in range(3):
        d = np.zeros((1, 3))
        d[0, i] = 1e-6
        grad[i] = (hidden_loss(s.c + d) - hidden_loss(s.c - d)) / 2e-6
    np.testing.assert_allclose(post.c[0], s.c[0] - 0.2 * model.config.tau * grad, atol=1e-8)


def test_local_rules_are_gradients_of_the_local_errors(model):
    """ΔW_out ∝ −∂(½‖ε‖²)/∂W_out; ΔW_p, ΔW_f, ΔW_c ∝ −τ·∂(½‖h(W) − h*‖²)/∂W with h* held fixed."""
    s = step_state(model, batch=3)
    pr = model.prior(s)
    target = np.random.default_rng(5).normal(size=(3, 2))
    post = model.posterior(pr, target, alpha_h=0.3)
    sums, n_out, n_rec = local_gradients(
        model, pr.tanh_h, post.eps, (pr.tanh_h_prev, pr.a_prev, pr.c_prev, pr.g_prev, post.eps_h)
    )
    assert (n_out, n_rec) == (3, 3)
    w = model.weights

    def fd(name, loss):
        base = getattr(w, name)
        g = np.zeros_like(base)
        for idx in np.ndindex(base.shape):
            for sign in (1, -1):
                arr = np.array(base)
                arr[idx] += sign * 1e-6
                setattr(w, name, arr)
                g[idx] += sign * loss() / 2e-6
        setattr(w, name, base)
        return g

    def out_loss():
        return 0.5 * np.sum((pr.tanh_h @ w.w_out - target) ** 2)
    np.testing.assert_allclose(sums["w_out"], fd("w_out", out_loss), atol=1e-7)
    def hid_loss():
        return 0.5 * np.sum((model.prior(s).h - post.h) ** 2)
    for name in ("w_p", "w_f", "w_c"):
        np.testing.assert_allclose(sums[name] / model.config.tau, fd(name, hid_loss), atol=1e-7, err_msg=name)


def run_episode(model, targets, schedule, rates):
    from pcaif_model.episode import PCRNNUnit

    learner = LocalLearner(model, rates, schedule)
    unit = PCRNNUnit(model, alpha_h=0.05, learner=learner)
    unit.reset(model.one_hot([0, 1]))
    for t in range(targets.shape[1]):
        unit.predict()
        unit.correct(targets[:, t])
    unit.end_episode()
    return learner


def test_episode_schedule_applies_the_mean_of_the_per_step_terms(model):
    targets = np.random.default_rng(2).normal(size=(2, 6, 2))
    rates = LearningRates.uniform(0.1, 0.5)
    before = model.weights.copy()
    # collect the same per-step terms by hand, through the same function
    from pcaif_model.episode import PCRNNUnit

    unit = PCRNNUnit(model, alpha_h=0.05)
    unit.reset(model.one_hot([0, 1]))
    total = {k: 0.0 for k in ("w_out", "w_p", "w_f", "w_c")}
    n_out = n_rec = 0
    for t in range(6):
        unit.predict()
        pr = unit.prior_
        post = unit.correct(targets[:, t])
        rec = None if pr.tanh_h_prev is None else (pr.tanh_h_prev, pr.a_prev, pr.c_prev, pr.g_prev, post.eps_h)
        sums, a, b = local_gradients(model, pr.tanh_h, post.eps, rec)
        for k, v in sums.items():
            total[k] = total[k] + v
        n_out, n_rec = n_out + a, n_rec + b
    assert (n_out, n_rec) == (12, 10)  # the first step has no recurrent pair
    learner = run_episode(model, targets, "episode", rates)
    assert learner.updates == 1
    np.testing.assert_allclose(model.weights.w_out, before.w_out - 0.1 * total["w_out"] / n_out, atol=1e-14)
    for k in ("w_p", "w_f", "w_c"):
        np.testing.assert_allclose(getattr(model.weights, k), getattr(before, k) - 0.5 * total[k] / n_rec, atol=1e-13)


def test_online_schedule_updates_at_every_step(model):
    targets = np.random.default_rng(2).normal(size=(2, 6, 2))
    before = model.weights.copy()
    learner = run_episode(model, targets, "online", LearningRates.uniform(0.1, 0.5))
    assert learner.updates == 6
    assert not np.allclose(model.weights.w_out, before.w_out)


def test_online_learning_reduces_the_error_on_a_repeated_trajectory():
    model = PCRNN.random(PCRNNConfig(n_hidden=30, n_causes=1, n_out=2), seed=0)
    t = np.linspace(0, 2 * np.pi, 40)
    target = np.stack([np.sin(t), np.cos(t) - 1], axis=-1)[None] * 0.5
    errs = []
    for _ in range(60):
        from pcaif_model.episode import PCRNNUnit

        unit = PCRNNUnit(model, alpha_h=0.01, learner=LocalLearner(model, LearningRates.uniform(0.05, 1.0), "online"))
        unit.reset(np.ones((1, 1)))
        e = 0.0
        for k in range(40):
            unit.predict()
            e += float(np.sum(unit.correct(target[:, k]).eps ** 2))
        errs.append(e / 40)
    assert errs[-1] < 0.5 * errs[0]


def test_weights_are_read_only_so_they_are_replaced_not_edited(model):
    with pytest.raises(ValueError):
        model.weights.w_f[0, 0] = 1.0


def test_matrices_derived_from_the_weights_follow_replaced_weights(model):
    """W_fᵀ/τ and W_outᵀ are cached per weight array: replacing W_f or W_out must be seen by the
    next prior and posterior, and the cached products equal those of the transposed views bit for bit."""
    s = step_state(model)
    target = np.array([[0.3, -0.2]] * s.batch)
    model.posterior(model.prior(s), target, alpha_h=0.05)  # fill the caches
    rng = np.random.default_rng(7)
    w = model.weights
    w.w_f = w.w_f + rng.normal(size=w.w_f.shape)
    w.w_out = w.w_out + rng.normal(size=w.w_out.shape)
    pr = model.prior(s)
    post = model.posterior(pr, target, alpha_h=0.05)
    h = (pr.u_prev @ w.w_f.T) / model.config.tau + (1 - 1 / model.config.tau) * s.h
    np.testing.assert_allclose(pr.h, h, rtol=1e-13, atol=1e-13)
    eps_h = ((pr.x - target) @ w.w_out.T) * (1 - pr.tanh_h * pr.tanh_h) * 0.05  # the code's order
    np.testing.assert_array_equal(post.eps_h, eps_h)


def test_project_causes_clips_and_renormalises():
    c = project_causes(np.array([[1.5, -0.2, 0.5], [-1.0, -1.0, -1.0]]))
    np.testing.assert_allclose(c, [[2 / 3, 0, 1 / 3], [1 / 3, 1 / 3, 1 / 3]])


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"tau": 0.0}, "tau"),
        ({"tau": -1.0}, "tau"),
        ({"tau": float("nan")}, "tau must be finite"),
        ({"n_factors": -2}, "n_factors"),
        ({"n_hidden": 0}, "n_hidden must be > 0"),
        ({"n_causes": 2.5}, "n_causes must be a positive integer"),
    ],
)
def test_bad_hyperparameters_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        PCRNNConfig(**kwargs)


def test_bad_targets_and_rates_are_refused(model):
    pr = model.prior(step_state(model, batch=2))
    with pytest.raises(ValueError, match="target contains 1 non-finite"):
        model.posterior(pr, np.array([[0.0, np.nan], [0.0, 0.0]]), 0.1)
    with pytest.raises(ValueError, match=r"target has shape \(2, 3\), expected \(2, 2\)"):
        model.posterior(pr, np.zeros((2, 3)), 0.1)
    with pytest.raises(ValueError, match="alpha_h must be ≥ 0"):
        model.posterior(pr, np.zeros((2, 2)), -0.1)
    with pytest.raises(ValueError, match="alpha_c must be finite"):
        model.posterior(pr, np.zeros((2, 2)), 0.1, float("inf"))
    with pytest.raises(ValueError, match="lr_out must be ≥ 0"):
        LearningRates(lr_out=-1.0)
    with pytest.raises(ValueError, match="schedule"):
        LocalLearner(model, LearningRates(), "sometimes")
    with pytest.raises(ValueError, match=r"causes has shape \(2, 4\)"):
        model.reset(np.zeros((2, 4)))


def test_a_float32_copy_computes_the_same_step_in_float32(model):
    m32 = model.astype(np.float32)
    assert m32.dtype == np.float32 and model.dtype == np.float64
    s64 = model.reset(model.one_hot([0, 1, 2]))
    s32 = m32.reset(m32.one_hot([0, 1, 2]))
    target = np.random.default_rng(1).normal(size=(3, 2))  # float64 targets are cast to the model's precision
    for _ in range(5):
        p64, p32 = model.prior(s64), m32.prior(s32)
        q64, q32 = model.posterior(p64, target, 0.1, 0.01), m32.posterior(p32, target, 0.1, 0.01)
        for a, b in ((p64.h, p32.h), (p64.x, p32.x), (q64.h, q32.h), (q64.c, q32.c), (q64.eps, q32.eps)):
            assert b.dtype == np.float32
            np.testing.assert_allclose(b, a, rtol=1e-4, atol=1e-5)
        s64, s32 = model.advance(p64, q64), m32.advance(p32, q32)
    learner = LocalLearner(m32, LearningRates(), "online")
    learner.observe(p32, q32)
    assert all(w.dtype == np.float32 for w in m32.weights.as_dict().values())
    assert model.astype(np.float64) is not model and model.astype(np.float64).weights.w_f.base is None


def test_mixed_or_unsupported_precisions_are_refused(model):
    w = model.weights.as_dict()
    w["w_f"] = w["w_f"].astype(np.float32)
    with pytest.raises(ValueError, match="mix precisions"):
        PCRNN(model.config, PCRNNWeights(**w))
    with pytest.raises(ValueError, match="float32 or float64"):
        model.astype(np.float16)


def test_numpy_scalars_in_configs_do_not_turn_a_float32_model_into_float64():
    m32 = PCRNN.random(PCRNNConfig(n_hidden=12, n_causes=3, n_out=2, tau=np.float64(5.0)), seed=3).astype(np.float32)
    s = m32.reset(m32.one_hot([0, 1]))
    pr = m32.prior(m32.advance(m32.prior(s), m32.posterior(m32.prior(s), np.zeros((2, 2)), 0.1)))
    assert pr.h.dtype == np.float32 and type(m32.config.tau) is float
    learner = LocalLearner(m32, LearningRates(lr_out=np.float64(0.1), lr_p=np.float64(3.0)), "online")
    learner.observe(pr, m32.posterior(pr, np.ones((2, 2)), 0.1))
    assert {w.dtype for w in m32.weights.as_dict().values()} == {np.dtype(np.float32)}
