"""Precision weighting (pcaif_model.precision): the estimator against known noise, bad configurations
and inputs refused, and the trust it gives the two pathways inside the controller."""

from __future__ import annotations

import numpy as np
import pytest

from pcaif_model.arm import Arm
from pcaif_model.controller import ActiveInferenceController, ControllerConfig
from pcaif_model.precision import (
    PathwayPrecision,
    PrecisionConfig,
    PrecisionEstimator,
    Weighting,
)
from pcaif_model.settings import EpisodeSettings


def test_the_estimate_converges_to_the_true_inverse_variance():
    rng = np.random.default_rng(0)
    sigma = np.array([0.1, 0.5, 2.0])
    est = PrecisionEstimator(PrecisionConfig(tau=1e9, prior_variance=1.0, prior_weight=1.0))
    est.begin(4, 3)
    assert np.allclose(est.precision(), 1.0)  # the prior before any error
    for _ in range(20000):
        est.update(rng.standard_normal((4, 3)) * sigma)
    ratio = est.precision() * sigma ** 2
    assert np.all(np.abs(ratio - 1.0) < 0.05), ratio


def test_with_a_finite_memory_the_estimate_follows_a_change_of_variance():
    rng = np.random.default_rng(1)
    cfg = PrecisionConfig(tau=50.0, prior_variance=1.0, prior_weight=1.0)
    est = PrecisionEstimator(cfg)
    est.begin(2000, 1)
    for _ in range(300):
        est.update(rng.standard_normal((2000, 1)))
    before = est.precision().mean()
    for _ in range(300):
        est.update(0.2 * rng.standard_normal((2000, 1)))
    after = est.precision().mean()
    assert abs(before - 1.0) < 0.1, before
    # steady state: Σ = (ν₀Σ₀ + τσ²)/(ν₀ + τ) with σ² = 0.04
    want = (cfg.prior_weight + cfg.tau) / (cfg.prior_weight * cfg.prior_variance + cfg.tau * 0.04)
    assert abs(after / want - 1.0) < 0.1, (after, want)


@pytest.mark.parametrize("kwargs, match", [
    (dict(tau=0.5), "tau must be ≥ 1"),
    (dict(tau=float("nan")), "tau must be finite"),
    (dict(prior_variance=0.0), "prior_variance must be > 0"),
    (dict(prior_variance=float("inf")), "prior_variance must be finite"),
    (dict(prior_weight=-1.0), "prior_weight must be > 0"),
    (dict(prior_weight="x"), "prior_weight must be a number"),
])
def test_bad_configurations_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        PrecisionConfig(**kwargs)


def test_bad_errors_are_refused_and_leave_the_estimate_unchanged():
    pp = PathwayPrecision(PrecisionConfig())
    pp.begin(2)
    pp.observe(np.ones((2, 6)))
    before = pp.current(2)[0].copy()
    bad = np.ones((2, 6))
    bad[1, 4] = np.nan
    with pytest.raises(ValueError, match="controller error is not finite .* in motor_x"):
        pp.observe(bad)
    with pytest.raises(ValueError, match=r"controller error has shape \(2, 5\), expected \(2, 6\)"):
        pp.observe(np.ones((2, 5)))
    with pytest.raises(ValueError, match="must be numeric"):
        pp.observe([["a"] * 6] * 2)
    assert np.array_equal(pp.current(2)[0], before)
    with pytest.raises(RuntimeError, match="begin"):
        PrecisionEstimator(PrecisionConfig()).update(np.ones((1, 1)))


def test_weighting_is_parsed_and_checked():
    assert EpisodeSettings(weighting="precision").weighting is Weighting.PRECISION
    assert ControllerConfig().weighting is Weighting.FIXED
    with pytest.raises(ValueError, match="weighting must be one of fixed, precision"):
        EpisodeSettings(weighting="both")
    with pytest.raises(ValueError, match="precision must be a PrecisionConfig"):
        ControllerConfig(precision=0.1)  # type: ignore[arg-type]


def _run_steps(weighting: Weighting, o_v_noise: float, p_sigma: float, steps: int = 40) -> tuple:
    rng = np.random.default_rng(2)
    arm = Arm()
    ctrl = ActiveInferenceController(arm, ControllerConfig(alpha_m=0.02, weighting=weighting,
                                                           precision=PrecisionConfig(tau=10.0, prior_variance=0.01)))
    ctrl.begin(8)
    m = np.tile([0.2, 0.4, 0.1], (8, 1))
    clean_goal = arm.forward(m)
    for _ in range(steps):
        o_v = clean_goal + o_v_noise * rng.standard_normal((8, 2))
        p = p_sigma * rng.standard_normal((8, 3))
        out = ctrl.step(m, o_v, p)
    return out, m, p, o_v


def test_trust_moves_to_the_pathway_whose_source_is_reliable():
    # an unreliable visual prediction: trust the motor→visual pathway
    out, *_ = _run_steps(Weighting.PRECISION, o_v_noise=0.5, p_sigma=0.0)
    assert (out.trust[:, 1] > 0.9).all(), out.trust
    # an unreliable motor output (disturbed arm): trust the visual→motor pathway
    out, *_ = _run_steps(Weighting.PRECISION, o_v_noise=0.0, p_sigma=0.3)
    assert (out.trust[:, 0] > 0.9).all(), out.trust
    assert np.allclose(out.trust.sum(axis=1), 1.0)


def test_precision_weighting_scales_both_corrections_and_fixed_leaves_them():
    fixed, m, p, o_v = _run_steps(Weighting.FIXED, o_v_noise=0.1, p_sigma=0.1)
    weighted, *_ = _run_steps(Weighting.PRECISION, o_v_noise=0.1, p_sigma=0.1)
    m_dist = m + p
    w_v, w_m = weighted.trust[:, :1], weighted.trust[:, 1:]
    # same inputs, same precisions (the estimate does not depend on the weighting)
    assert np.array_equal(fixed.precision, weighted.precision) and np.array_equal(fixed.trust, weighted.trust)
    assert np.allclose(weighted.m_star - m_dist, w_v * (fixed.m_star - m_dist))
    assert np.allclose(weighted.visual_target - o_v, w_m * (fixed.visual_target - o_v))
    assert np.allclose(fixed.visual_target, fixed.o_m)  # fixed: the motor prediction as the target
