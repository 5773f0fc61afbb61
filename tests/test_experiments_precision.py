"""Precision weighting, a learned body and the measured pen at quick size (`pcaif experiment
precision|body|sensing --quick`, on the run's quick models): the choices each makes on the
training letters are recomputed here."""

import numpy as np
import pytest
from experiment_util import figures_exist, result

from pcaif_apps.experiments.precision import (
    fixed_settings,
    precision_settings,
    tuning_error,
)
from pcaif_apps.experiments.sensing import source_gain_error
from pcaif_model.precision import PrecisionConfig


@pytest.mark.slow
def test_precision_weighting_shifts_trust_to_the_reliable_pathway(ctx):
    """Both pathways on, weighted by learned precisions: an impaired visual model moves the trust to
    the motor→visual pathway, a perturbed arm to the visual→motor one. The claim is stated against
    the strongest fixed alternative, fixed gains tuned for each condition on the training letters
    on a fine grid (precision keeps one setting for all): within 10 % of it in every condition,
    better than it when the visual model is impaired, and ≥ 25 % below the worst of the paper's
    fixed settings where they differ. The choices are recomputed here on the training cases."""
    res = result(ctx, "precision")
    figures_exist(ctx, res)
    n = res["numbers"]
    assert n["trust"]["impaired"]["motor_to_visual_after_t20"] > 0.7, n["trust"]
    assert n["trust"]["perturbed"]["visual_to_motor_after_t20"] > 0.8, n["trust"]
    errors, claim = n["mean_errors"], n["claim"]
    for c in ("impaired", "perturbed", "clean"):
        vs = errors[c]["precision"] / errors[c]["fixed_tuned"] - 1.0
        assert claim[c]["precision_vs_fixed_tuned"] == pytest.approx(vs) and vs <= 0.10, (c, errors[c])
    assert errors["impaired"]["precision"] < errors["impaired"]["fixed_tuned"], errors["impaired"]
    for c in ("impaired", "perturbed"):
        assert errors[c]["precision"] <= 0.75 * max(errors[c][f] for f in ("neither", "visual_to_motor", "motor_to_visual",
                                                                          "both_fixed")), (c, errors[c])
        assert errors[c]["precision"] < errors[c]["both_fixed"], (c, errors[c])  # better than both at full gain
    # the tuned fixed gains: each condition's argmin (inside the grid where the claim is made),
    # its error recomputed on the training cases
    for c, ft in n["fixed_tuned"].items():
        assert ft["train_error"] == min(g["train_error"] for g in ft["grid"]), c
    assert not n["fixed_tuned"]["impaired"]["on_grid_edge"] and not n["fixed_tuned"]["perturbed"]["on_grid_edge"]
    ft = n["fixed_tuned"]["impaired"]
    again = tuning_error(ctx, "impaired", lambda pert: fixed_settings(ft["gains"], pert))
    assert again == pytest.approx(ft["train_error"], rel=1e-12)
    # τ and Σ₀: the grid's argmin, and the chosen point's training errors recomputed
    chosen = n["precision_config"]
    point = min(n["precision_config_grid"], key=lambda g: g["ratio_to_best_fixed"])
    assert (point["tau"], point["prior_factor"]) == (chosen["tau"], chosen["prior_factor"])
    pc = PrecisionConfig(tau=chosen["tau"], prior_variance=chosen["prior_variance"], prior_weight=chosen["prior_weight"])
    for c in ("impaired", "clean"):
        err = tuning_error(ctx, c, lambda pert: precision_settings(n["gains"], "precision", pert, pc))
        assert err == pytest.approx(point["train_error"][c], rel=1e-12), c


def test_body_learned_forward_model_and_change_of_body(ctx):
    """Issue 11 §2 on the quick run: babbling lowers the error of f̂; writing with f̂ is within
    15 % of writing with f; after the links change (6, 4, 2) → (7, 3, 2) the adapting f̂ recovers
    to within 20 % of the oracle (the new body's f) while the old body's f stays ≥ 50 % worse."""
    res = result(ctx, "body")
    figures_exist(ctx, res)
    n = res["numbers"]
    curve = n["babbling"]["curve"]["error"]
    assert curve[-1] < 0.1 * curve[0] and curve[-1] < 0.15, curve
    for s2, w in n["writing"]["errors"].items():
        assert w["learned_adapting"] <= 1.15 * w["analytic"], (s2, w)
        assert w["learned_frozen"] <= 1.15 * w["analytic"], (s2, w)
    bc = n["body_change"]
    last, before = bc["last_blocks_mean"], bc["blocks_before"]
    oracle = last["analytic_new_body"]
    assert last["learned_adapting"] <= 1.2 * oracle, last
    assert last["analytic_old_body"] >= 1.5 * oracle, last
    # the change hurt the adapting controller first, and adaptation is what recovered it
    errs = bc["errors"]["learned_adapting"]
    assert errs[before] > errs[-1] and errs[before] > 1.05 * bc["errors"]["analytic_new_body"][before], errs
    claims = n["claims"]
    assert all(claims[k]["holds"] for k in ("writing_within_15pct", "adaptation_within_20pct_of_oracle",
                                            "old_body_at_least_50pct_worse")), claims
    # the adaptation rate: chosen on another body change than the one evaluated, the grid's argmin
    ad = n["forward_model"]["adaptation"]
    assert ad["tuning_links"] != bc["new_links"] and ad["tuning_links"] != bc["old_links"]
    assert ad["lr"] == min(ad["grid"], key=lambda g: g["train_error"])["lr"]


def test_sensing_control_through_the_measured_pen(ctx):
    """Control through the measured pen on the quick run (delays 0, 1, 2, 5, 10; sensor σ 0 and 0.3),
    each sensory source with its own gains chosen on the training letters (the choice recomputed
    here): forward-model control ignores the sensor; on the changed body the compensated pen beats
    the forward model at every delay and the raw pen at every delay, degrading as the delay grows;
    on the nominal body the compensated pen without noise is within 1 % of the forward model."""

    res = result(ctx, "sensing")
    figures_exist(ctx, res)
    n = res["numbers"]
    assert n["delays"] == [0, 1, 2, 5, 10]
    e = n["errors"]
    fm_nom = e["nominal"]["forward_model"]["0.0"]
    assert len(set(fm_nom)) == 1
    assert all(abs(c / f - 1.0) < 0.01 for c, f in zip(e["nominal"]["compensated"]["0.0"], fm_nom))
    comp, fm, raw = (e["changed"][s]["0.0"] for s in ("compensated", "forward_model", "measured"))
    assert all(c < f and c < r for c, f, r in zip(comp, fm, raw)), (comp, fm, raw)
    assert comp[-1] > comp[0]
    ratios = n["compensated_over_forward_model"]["changed"]["0.0"]
    assert ratios == pytest.approx([c / f for c, f in zip(comp, fm)])
    for source in ("forward_model", "measured", "compensated"):
        grid = n["gain_grids"][source]
        assert n["gains"][source]["train_error"] == min(g["train_error"] for g in grid), source
    visual, motor, _ = ctx.models()
    g = n["gains"]["compensated"]
    labels = np.repeat(np.arange(len(visual.letters)), 2)  # the quick tuning's episodes per letter
    again = source_gain_error(visual.model, motor.model, ctx.arm(motor), labels, ctx.split(visual.letters), "compensated",
                              g["alpha_m"], g["alpha_h_m"])
    assert again["train_error"] == pytest.approx(g["train_error"], rel=1e-12)
