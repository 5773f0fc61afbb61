"""The continuation from a mixture of learned styles (pcaif_model.style_mixture): its components
are the network's own runs (the paper's posterior and cause update, then the free run), the
posterior weights go to the component that explains the seen part, the similarity cause undoes a
size and slant, and bad input is refused."""

from __future__ import annotations

import numpy as np
import pytest

from pcaif_model.pcrnn import PCRNN
from pcaif_model.pcrnn_parameters import PCRNNConfig
from pcaif_model.style import StyleCauses, continue_free, observe
from pcaif_model.style_fit import fit_style_causes
from pcaif_model.style_mixture import (
    MixtureSettings,
    allowed_components,
    component_runs,
    continue_from_mixture,
    mix,
)

pytestmark = pytest.mark.unit


def _curves(n: int = 4, steps: int = 20, seed: int = 0) -> np.ndarray:
    """n distinct smooth curves (n, steps, 2)."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 1, steps)[:, None]
    f = rng.uniform(1, 4, size=(n, 1, 2))
    return np.sin(2 * np.pi * f * t[None] + rng.uniform(0, 6, size=(n, 1, 2))) * rng.uniform(0.5, 2, size=(n, 1, 2))


def test_a_component_is_the_network_seeing_the_prefix_by_the_paper_rules_then_running_free():
    model = PCRNN.random(PCRNNConfig(n_hidden=12, n_causes=3, n_out=2, n_factors=6), 2)
    causes = np.array([[1.0, 0, 0], [0.2, 0.7, 0.1]])
    prefix = _curves(2, 7)
    runs = component_runs(model, causes, prefix, 15, 0.1, 0.3)
    state, _ = observe(model, prefix, causes, 0.1, 0.3)
    np.testing.assert_allclose(runs[:, 7:], continue_free(model, state, 8), rtol=1e-12, atol=1e-14)
    free = component_runs(model, causes, np.zeros((2, 0, 2)), 15, 0.0, 0.0)
    np.testing.assert_allclose(free, continue_free(model, model.reset(causes), 15), rtol=1e-12, atol=1e-14)


def test_the_weights_go_to_the_component_that_explains_the_seen_part_and_it_is_moved_there():
    comps = _curves(4)
    truth = comps[2] + np.array([3.0, -1.0])  # component 2, moved
    runs = np.broadcast_to(comps[None], (1, 4, 20, 2))
    cont, w = mix(runs, truth[None, :10], np.ones((1, 4), bool), noise=0.05, transform_variance=0.0)
    assert w[0].argmax() == 2 and w[0, 2] > 0.999
    np.testing.assert_allclose(cont[0], truth[10:], atol=1e-6)
    # the weights follow the components' errors on the seen part: a wide σ averages them
    _, wide = mix(runs, truth[None, :10], np.ones((1, 4), bool), noise=100.0, transform_variance=0.0)
    assert wide[0].max() < 0.26
    # a component not allowed gets no weight
    _, w = mix(runs, truth[None, :10], np.array([[True, True, False, True]]), noise=0.05, transform_variance=0.0)
    assert w[0, 2] == 0.0


def test_the_similarity_cause_undoes_a_size_and_slant_of_the_letter():
    comps = _curves(3)
    a = 1.3 * np.exp(1j * 0.3)
    z = (comps[1, :, 0] + 1j * comps[1, :, 1]) - (comps[1, 9, 0] + 1j * comps[1, 9, 1])
    turned = a * z
    truth = np.stack([turned.real, turned.imag], axis=1) + np.array([0.5, 0.2])
    runs = np.broadcast_to(comps[None], (1, 3, 20, 2))
    plain, _ = mix(runs, truth[None, :10], np.ones((1, 3), bool), noise=0.05, transform_variance=0.0)
    sized, w = mix(runs, truth[None, :10], np.ones((1, 3), bool), noise=0.05, transform_variance=1e6)
    assert w[0].argmax() == 1
    np.testing.assert_allclose(sized[0], truth[10:], atol=1e-4)
    assert np.abs(plain[0] - truth[10:]).max() > 0.1


def test_the_mixture_refuses_bad_input():
    model = PCRNN.random(PCRNNConfig(n_hidden=8, n_causes=2, n_out=2, n_factors=4), 0)
    style = StyleCauses(causes=np.array([[1.0, 0], [0.9, 0.1], [0, 1.0]]), labels=np.array([0, 0, 1]))
    prefix = _curves(2, 5)
    with pytest.raises(ValueError, match="no steps"):
        continue_from_mixture(model, style, prefix[:, :0], 12, MixtureSettings())
    with pytest.raises(ValueError, match="NaN"):
        continue_from_mixture(model, style, np.full((2, 5, 2), np.nan), 12, MixtureSettings())
    with pytest.raises(ValueError, match="letter indices"):
        continue_from_mixture(model, style, prefix, 12, MixtureSettings(), labels=np.array([0, 2]))
    with pytest.raises(ValueError, match="no component left"):
        allowed_components(style, 2, np.array([1, 0]), exclude=np.array([2, -1]))
    with pytest.raises(ValueError, match="noise"):
        MixtureSettings(noise=0.0)
    res = continue_from_mixture(model, style, prefix, 12, MixtureSettings(alpha_h=0.1), labels=None)
    assert res.continuation.shape == (2, 7, 2) and np.allclose(res.weights.sum(1), 1.0)
    assert set(res.letters.tolist()) <= {0, 1}


def test_causes_fitted_to_trajectories_the_network_made_reproduce_them():
    """fit_style_causes: from the one-hot, damped Gauss–Newton steps on the free run's error find
    causes whose free run is the trajectory the network made from hidden causes."""
    model = PCRNN.random(PCRNNConfig(n_hidden=16, n_causes=3, n_out=2, n_factors=8), 4)
    labels = np.array([0, 1, 2, 1])
    hidden = model.one_hot(labels) + 0.3 * np.random.default_rng(1).standard_normal((4, 3))
    made = component_runs(model, hidden, np.zeros((4, 0, 2)), 15, 0.0, 0.0)
    start = component_runs(model, model.one_hot(labels), np.zeros((4, 0, 2)), 15, 0.0, 0.0)
    fitted = fit_style_causes(model, made, labels, iterations=30)
    back = component_runs(model, fitted.causes, np.zeros((4, 0, 2)), 15, 0.0, 0.0)
    assert np.mean((back - made) ** 2) < 1e-3 * np.mean((start - made) ** 2)
    np.testing.assert_array_equal(fitted.labels, labels)
