"""Recognition with one hypothesis per style (pcaif_model.style_recognition), on synthetic letters:
each letter's evidence is the soft minimum over its styles (β large: the best style's free energy;
β small: their mean), a letter written in any of its styles, resized and slanted, is recognised,
and bad input is refused with the problem named."""

from __future__ import annotations

import numpy as np
import pytest

from pcaif_model.letter_transform import apply_transform
from pcaif_model.style_recognition import (
    KIND,
    StyleHypotheses,
    mixture_mean_template,
    nearest_other_style,
)

pytestmark = pytest.mark.unit

T = 30


def _letters(rng: np.random.Generator, per_letter: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """Two letters (a circle and a line), each in ``per_letter`` styles that differ in shape."""
    t = np.linspace(0.0, 1.0, T)
    out, labels = [], []
    for j in range(per_letter):
        bend = 0.3 * (j - per_letter / 2)
        out.append(np.stack([np.sin(2 * np.pi * t) * (1 + bend * t), np.cos(2 * np.pi * t) - 1], -1))
        out.append(np.stack([t * 2, bend * np.sin(np.pi * t)], -1))
        labels += [0, 1]
    return np.array(out) + rng.normal(0, 0.01, (2 * per_letter, T, 2)), np.array(labels)


def test_a_letter_written_in_one_of_its_styles_resized_and_slanted_is_recognised():
    rng = np.random.default_rng(0)
    styles, labels = _letters(rng)
    hyp = StyleHypotheses.fit(styles, styles + rng.normal(0, 0.02, styles.shape), labels, 2, beta=0.3,
                              prior_variance=0.01, shrinkage=0.5)
    theta = np.array([[1.1, 0.05]] * len(styles))  # a little larger, a little slanted
    seen = apply_transform(styles, theta, KIND) + rng.normal(0, 0.02, styles.shape)
    acc = hyp.accuracy(seen, labels)
    assert acc["1"] == 1.0 and acc["0.5"] == 1.0, acc
    mean = mixture_mean_template(styles, styles, labels, 2, 0.01, 0.5)
    assert mean.accuracy(seen, labels)["1"] == 1.0


def test_the_soft_minimum_goes_from_the_best_style_to_the_mean_of_the_styles():
    rng = np.random.default_rng(1)
    styles, labels = _letters(rng)
    observed = styles[:1] + 0.05
    sharp = StyleHypotheses.fit(styles, styles, labels, 2, beta=1e6, prior_variance=0.01, shrinkage=0.5)
    soft = StyleHypotheses.fit(styles, styles, labels, 2, beta=1e-6, prior_variance=0.01, shrinkage=0.5)
    # each style's own free energy, through a hypothesis set of that style alone (twice, so that it
    # has a nearest other style)
    own = []
    for j in np.flatnonzero(labels == 0):
        one = StyleHypotheses(runs=styles[[j, j, 1, 3]], labels=np.array([0, 0, 1, 1]), variance=sharp.variance,
                              beta=1.0, prior_variance=0.01)
        own.append(one.energy(observed)[0, 0])
    own = np.array(own)  # (styles of letter 0, T)
    np.testing.assert_allclose(sharp.energy(observed)[0, 0], own.min(axis=0), rtol=1e-6, atol=1e-5)
    np.testing.assert_allclose(soft.energy(observed)[0, 0], own.mean(axis=0), rtol=1e-3, atol=1e-3)


def test_each_trajectory_is_compared_with_its_nearest_other_style_of_its_letter():
    rng = np.random.default_rng(2)
    styles, labels = _letters(rng, per_letter=3)
    # letter 0: styles 0, 2, 4; style 2 repeated as style 0: each is the other's nearest, the third
    # (style 4) is never its own nearest
    styles[0] = styles[2]
    near = nearest_other_style(styles, styles, labels, 0.01)
    np.testing.assert_allclose(near[0], styles[2], atol=1e-3)
    np.testing.assert_allclose(near[2], styles[0], atol=1e-3)
    assert np.sum((near[4] - styles[4]) ** 2) > 1e-3
    for i in range(len(styles)):  # always a style of the same letter
        dist_same = min(np.sum((styles[j] - near[i]) ** 2) for j in np.flatnonzero(labels == labels[i]) if j != i)
        dist_other = min(np.sum((styles[j] - near[i]) ** 2) for j in np.flatnonzero(labels != labels[i]))
        assert dist_same < dist_other


@pytest.mark.parametrize("change, message", [
    (dict(beta=0.0), "beta must be a positive number"),
    (dict(beta=float("nan")), "beta must be a positive number"),
    (dict(prior_variance=-1.0), "prior_variance must be a positive number"),
    (dict(labels=np.array([0, 0, 0, 0, 0, 0, 0, 1])), "a letter with a single style"),
    (dict(labels=np.zeros(8, dtype=int)), r"letters \[1\] have no style"),
    (dict(runs=np.zeros((3, T, 2))), "do not pair up"),
    (dict(labels=np.array([0, 1, 0, 1, 2, 2, 0, 1])), r"labels outside \[0, 2\): \[2\]"),
    (dict(variance=np.ones((2, T - 1, 2))), r"variance \(2, 29, 2\) is not \(p, 30, 2\)"),
])
def test_bad_hypotheses_are_refused_naming_the_problem(change, message):
    styles, labels = _letters(np.random.default_rng(3))
    args = dict(runs=styles, labels=labels, variance=np.ones((2, T, 2)), beta=1.0, prior_variance=0.01)
    args.update(change)
    with pytest.raises(ValueError, match=message):
        StyleHypotheses(**args)


@pytest.mark.parametrize("observed, message", [
    (np.zeros((2, T + 1, 2)), r"are not \(B, 30, 2\)"),
    (np.full((2, T, 2), np.nan), "NaN or inf"),
])
def test_bad_observations_are_refused_naming_the_problem(observed, message):
    styles, labels = _letters(np.random.default_rng(4))
    hyp = StyleHypotheses(runs=styles, labels=labels, variance=np.ones((2, T, 2)), beta=1.0, prior_variance=0.01)
    with pytest.raises(ValueError, match=message):
        hyp.energy(observed)
