"""A style cause inside each letter hypothesis (pcaif_model.letter_transform): exact online
evidence with the letter's size and slant integrated out, and the template that uses it."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from pcaif_model.data import ALPHABET, letter_split
from pcaif_model.letter_evidence import free_energy
from pcaif_model.letter_transform import (
    TransformKind,
    fit_transform,
    transformed_free_energy,
    warp_tempo,
)
from pcaif_model.template import (
    TRANSFORM_GRID,
    Template,
    cross_fitted_accuracy,
    select_transform,
)


def _turn(x: np.ndarray, scale: float, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return scale * x @ np.array([[c, s], [-s, c]])


@pytest.mark.parametrize("kind", list(TransformKind))
def test_the_online_free_energy_is_the_exact_evidence_with_the_cause_integrated_out(kind):
    """F(t) is −log p(x*₀..ₜ) − ½·n·log 2π under x* = A(θ)x + noise, θ ~ N(identity, v·I): the
    Gaussian marginal computed in closed form, at every step."""
    rng = np.random.default_rng(0)
    steps, v = 6, 0.05
    x = rng.normal(size=(1, 1, steps, 2))
    var = rng.uniform(0.1, 0.5, size=(1, steps, 2))
    y = _turn(x[0, 0], 1.2, 0.3)[None] + rng.normal(scale=0.3, size=(1, steps, 2))
    energy = transformed_free_energy(x, y, var, kind, v)[0, 0]
    # the design matrix of all coordinates, in the order they are seen
    q = kind.identity.size
    h = np.zeros((steps * 2, q))
    for t in range(steps):
        for j in range(2):
            h[2 * t + j] = {"scale": [x[0, 0, t, j]],
                            "axes": [x[0, 0, t, 0] * (j == 0), x[0, 0, t, 1] * (j == 1)],
                            "similarity": [x[0, 0, t, j], -x[0, 0, t, 1] if j == 0 else x[0, 0, t, 0]]}[kind.value]
    for t in range(steps):
        n = 2 * (t + 1)
        cov = np.diag(var[0, : t + 1].reshape(-1)) + v * h[:n] @ h[:n].T
        logp = multivariate_normal(h[:n] @ kind.identity, cov).logpdf(y[0, : t + 1].reshape(-1))
        assert energy[t] == pytest.approx(-logp - 0.5 * n * np.log(2 * np.pi), rel=1e-9)


def test_with_a_vanishing_prior_it_is_the_plain_free_energy():
    rng = np.random.default_rng(1)
    pred = rng.normal(size=(3, 4, 10, 2))
    obs = rng.normal(size=(3, 10, 2))
    var = rng.uniform(0.1, 1.0, size=(4, 10, 2))
    plain = free_energy(pred - obs[:, None], var)
    for kind in TransformKind:
        assert np.allclose(transformed_free_energy(pred, obs, var, kind, 1e-12), plain, atol=1e-8)


def test_the_fitted_transform_recovers_size_and_slant():
    rng = np.random.default_rng(2)
    x = rng.normal(size=(5, 30, 2))
    y = np.stack([_turn(xi, s, a) for xi, s, a in zip(x, rng.uniform(0.7, 1.4, 5), rng.uniform(-0.4, 0.4, 5))])
    assert np.allclose(fit_transform(x, y, TransformKind.SIMILARITY, 1e6), y, atol=1e-5)
    # a scale alone cannot turn a letter
    assert not np.allclose(fit_transform(x, y, TransformKind.SCALE, 1e6), y, atol=1e-2)


def test_a_tempo_warps_the_time_of_a_letter_with_its_ends_fixed():
    rng = np.random.default_rng(4)
    x = rng.normal(size=(3, 25, 2))
    assert np.array_equal(warp_tempo(x, 1.0), x)
    for gamma in (0.8, 1.25):
        w = warp_tempo(x, gamma)
        assert np.allclose(w[:, [0, -1]], x[:, [0, -1]])
    ramp = np.broadcast_to(np.arange(25.0)[None, :, None], (1, 25, 2))
    fast, slow = warp_tempo(ramp, 0.8)[0, :, 0], warp_tempo(ramp, 1.25)[0, :, 0]
    assert np.all(np.diff(fast) > 0) and np.all(fast[1:-1] > ramp[0, 1:-1, 0]) and np.all(slow[1:-1] < ramp[0, 1:-1, 0])
    with pytest.raises(ValueError, match="tempo"):
        warp_tempo(x, 0.0)


def test_bad_input_is_refused():
    pred, obs, var = np.zeros((2, 3, 5, 2)), np.zeros((2, 5, 2)), np.ones((3, 5, 2))
    with pytest.raises(ValueError, match="prior variance"):
        transformed_free_energy(pred, obs, var, TransformKind.SCALE, 0.0)
    with pytest.raises(ValueError, match="predictions"):
        transformed_free_energy(pred[:1], obs, var, TransformKind.SCALE, 0.1)
    with pytest.raises(ValueError, match="variance"):
        transformed_free_energy(pred, obs, var[:2], TransformKind.SCALE, 0.1)
    with pytest.raises(ValueError):
        transformed_free_energy(pred, obs, var, "shear", 0.1)


def test_a_style_cause_finds_the_letter_that_size_hides():
    """Two synthetic letters that differ by a small bump, each trajectory written at its own size
    (0.6-1.4) and slant: the plain template's variances are the size's, and it confuses them; the
    template whose hypotheses infer the size and slant tells them apart, and cross-fitting on the
    training trajectories chooses it."""
    rng = np.random.default_rng(3)
    t = np.linspace(0, 2 * np.pi, 40)
    base = np.stack([t, np.sin(t)], axis=1)
    bump = np.stack([np.zeros_like(t), 0.4 * np.exp(-((t - 4.0) ** 2) / 0.2)], axis=1)
    shapes = [base, base + bump]

    def draw(n):
        labels = np.arange(n) % 2
        traj = np.stack([_turn(shapes[c], rng.uniform(0.6, 1.4), rng.uniform(-0.3, 0.3)) for c in labels])
        return traj + rng.normal(scale=0.05, size=traj.shape), labels

    train, tl = draw(40)
    test, yl = draw(200)
    plain = Template.fit(train, tl, 2).accuracy(test, yl)["1"]
    chosen, search = select_transform(train, tl, 2)
    assert chosen.transform is TransformKind.SIMILARITY
    styled = chosen.accuracy(test, yl)["1"]
    assert plain < 0.8 and styled > 0.95, (plain, styled)
    assert max(r["mean_accuracy"] for r in search if r["transform"] is None) < max(r["mean_accuracy"] for r in search)


@pytest.mark.slow
def test_the_template_with_a_style_cause_on_the_twenty_letters(dataset):
    """The 20 letters, file order. Size and slant: the transform chosen on the training split
    (cross-fitted, no tempo) is the similarity, better than the plain template on the training
    split's cross-fitted score and 0.98 on the test split, against the plain template's 0.970.
    A tempo on top raises the training score and the accuracy after half of each letter, not the
    accuracy on the whole letter."""
    split = letter_split(dataset, tuple(ALPHABET))
    grid = [g for g in TRANSFORM_GRID if g[2] == (1.0,)]
    chosen, search = select_transform(split.train, split.train_labels, 20, grid)
    assert chosen.transform is TransformKind.SIMILARITY and chosen.prior_variance == 0.003
    plain_cf = cross_fitted_accuracy(split.train, split.train_labels, 20)
    assert search[0]["transform"] is None and search[0]["accuracy"] == plain_cf
    assert max(r["mean_accuracy"] for r in search) > search[0]["mean_accuracy"] + 0.01
    styled = chosen.accuracy(split.test, split.test_labels)
    plain = Template.fit(split.train, split.train_labels, 20).accuracy(split.test, split.test_labels)
    assert styled["1"] == pytest.approx(0.98, abs=1e-9) and plain["1"] == pytest.approx(0.97)
    tempo = (0.9, 1.0, 1.1)
    cf_tempo = cross_fitted_accuracy(split.train, split.train_labels, 20, transform=TransformKind.SIMILARITY,
                                     prior_variance=0.003, tempi=tempo)
    assert np.mean(list(cf_tempo.values())) > max(r["mean_accuracy"] for r in search) + 0.01
    with_tempo = Template.fit(split.train, split.train_labels, 20, transform=TransformKind.SIMILARITY,
                              prior_variance=0.003, tempi=tempo).accuracy(split.test, split.test_labels)
    assert with_tempo["0.5"] > styled["0.5"] + 0.02 and abs(with_tempo["1"] - styled["1"]) <= 0.005
