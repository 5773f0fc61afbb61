"""Recognition and style at quick size (`pcaif experiment recognition --quick`, `recognition-transform
--quick`, `recognition-styles --quick`, `pcaif experiment style --quick`): each trains its own small
visual networks (the transform and styles experiments reuse the recognition experiment's); the
references (the template with no network, the prototypes) are recomputed here."""

import json

import numpy as np
import pytest
from experiment_util import figures_exist, result

from pcaif_apps.experiments import run_experiment
from pcaif_apps.experiments.recognition import _visual
from pcaif_apps.experiments.recognition_styles import style_runs
from pcaif_apps.experiments.style import SEEN, references
from pcaif_apps.experiments.style_mixture import (
    DEFAULT_VARIANT,
    EXEMPLAR_VARIANT,
    VARIANTS,
    choose_exemplars,
    exemplar_continuation,
)
from pcaif_apps.experiments.style_motor import STYLE_MOTOR, style_motor_model
from pcaif_apps.training import free_run_motor
from pcaif_model.recognition import ALPHA_H_GRID
from pcaif_model.style_fit import fit_style_causes
from pcaif_model.style_mixture import MixtureSettings, continue_from_mixture
from pcaif_model.style_motor import motor_writing, passed_causes, style_causes_of
from pcaif_model.style_recognition import StyleHypotheses, mixture_mean_template
from pcaif_model.template import TRANSFORM_GRID, Template, select_transform


@pytest.mark.slow
def test_recognition_of_more_letters_by_the_letter_hypotheses(ctx):
    """Quick run (3 and 8 letters, small models trained here): the hypotheses recognise 8 letters
    where the paper's gradient descent on the causes does not, better as more of each letter is
    seen, at the level of the template with no network (recomputed here; the network is not above
    it) on the file-order split and two shuffles; training accuracies are cross-fitted only; α_h's
    sensitivity covers its grid."""

    res = result(ctx, "recognition")
    figures_exist(ctx, res)
    n = res["numbers"]
    rows = {len(r["letters"]): r for r in n["rows"]}
    assert set(rows) == {3, 8}
    eight = rows[8]["variants"]
    default = eight["hypotheses, learned precision"]
    assert rows[3]["variants"]["hypotheses, learned precision"]["accuracy"] >= 0.95
    assert default["accuracy"] >= 0.95
    assert default["accuracy"] > eight["gradient, 5 presentations"]["accuracy"] + 0.3
    at = default["accuracy_at"]
    assert at["0.25"] <= at["0.5"] <= at["1"]
    split = ctx.split(tuple(rows[8]["letters"]))
    template = Template.fit(split.train, split.train_labels, 8).accuracy(split.test, split.test_labels)
    assert rows[8]["references"]["template"] == template
    assert default["accuracy"] >= template["1"] - 0.03, (default["accuracy"], template)
    # training accuracies: cross-fitted where something was fitted, none otherwise
    assert eight["hypotheses, unit precision"]["train_accuracy_cross_fitted"] is None
    assert 0.9 <= default["train_accuracy_cross_fitted"] <= 1.0
    # the file-order split and two shuffles, each with the default, the template and DTW
    splits = n["splits"]
    assert [s["split_seed"] for s in splits] == [None, 1, 2]
    for s in splits:
        assert s["default"]["1"] >= s["template"]["1"] - 0.03, s
    assert n["robustness"]["max_difference_from_file_order"] <= 0.05
    sens = n["alpha_h_sensitivity"]
    assert [r["alpha_h"] for r in sens] == list(ALPHA_H_GRID) and sum(r["chosen"] for r in sens) == 1


def test_style_continuation_and_recognition(ctx):
    """`pcaif experiment style --quick` (a, b, c; the run's quick visual network and a small style
    network trained here): the references are recomputed here; the networks told the letter
    continue its second half closer than the letter's prototype (they use the half they saw), the
    settings are the training split's choice (the chosen point's training distance recomputed),
    and the style network still recognises the letters as the template does. The default, the
    mixture of causes fitted to each training trajectory, is below the shifted prototype and within
    0.03 of the conditional with no network (its choice and distance recomputed here), and inferring
    the letter from the half seen costs it nothing."""

    res = result(ctx, "style")
    figures_exist(ctx, res)
    n = res["numbers"]
    split = ctx.split(tuple(n["letters"]))
    refs = {k: float(v.mean()) for k, v in references(split).items()}
    assert refs == pytest.approx(n["references"], rel=1e-12)
    protos = np.stack([split.train[split.train_labels == c].mean(0) for c in range(3)])[split.test_labels]
    shifted = protos[:, SEEN:] - protos[:, SEEN - 1:SEEN] + split.test[:, SEEN - 1:SEEN]
    assert n["references"]["prototype, shifted to the last seen point"] == pytest.approx(
        float(np.linalg.norm(shifted - split.test[:, SEEN:], axis=-1).mean()), rel=1e-12)
    v = n["variants"]
    for name in ("one-hot network, told the letter", "style network, told the letter, from the centre"):
        assert v[name]["distance"] < n["references"]["prototype"], (name, v[name]["distance"])
        grid = v[name]["choice"]["grid"]
        assert v[name]["choice"]["train_distance"] == min(g["train_distance"] for g in grid)
    assert v["style network, infers the letter"]["letter_accuracy_from_the_prefix"] >= 0.9
    assert n["recognition"]["style network"]["1"] >= n["recognition"]["template"]["1"] - 0.02
    # the default: the mixture of the causes fitted to each training trajectory, below the shifted
    # prototype, at the level of the conditional with no network (recomputed here)
    shifted = n["references"]["prototype, shifted to the last seen point"]
    default = v[DEFAULT_VARIANT]
    assert n["default"] == DEFAULT_VARIANT and default["distance"] < shifted, (default["distance"], shifted)
    assert default["choice"]["cross_fitted"] and default["fitted_causes_mse"] < 0.5 * default["one_hot_causes_mse"]
    assert default["choice"]["train_distance"] == min(g["train_distance"] for g in default["choice"]["grid"])
    bound = choose_exemplars(split, SEEN)
    assert bound["settings"] == v[EXEMPLAR_VARIANT]["choice"]["settings"]
    cont = exemplar_continuation(split, split.test, split.test_labels, SEEN, MixtureSettings(**bound["settings"]))
    assert v[EXEMPLAR_VARIANT]["distance"] == pytest.approx(float(np.linalg.norm(cont - split.test[:, SEEN:], axis=-1).mean()), rel=1e-12)
    assert v[EXEMPLAR_VARIANT]["distance"] < shifted and default["distance"] <= v[EXEMPLAR_VARIANT]["distance"] + 0.03
    assert v[VARIANTS[2]]["letter_accuracy_from_the_prefix"] >= 0.9
    assert v[VARIANTS[2]]["distance"] <= default["distance"] + 0.01


def test_the_motor_network_writes_the_inferred_continuation_through_the_arm(ctx):
    """The motor side of `pcaif experiment style --quick`: the motor network, told the letter,
    writes through the arm with the seen half then the default's continuation as the controller's
    goal. Its second half is nearer the true one than the same arm and controller writing the
    shifted prototype, and than the motor network uncorrected (recomputed here as its free run
    through the arm's forward kinematics); α_m and its gradient steps are the training split's
    choice."""
    n = result(ctx, "style")["numbers"]
    w = n["writing"]
    choice = w["choice"]
    assert choice["train_distance"] == min(g["train_distance"] for g in choice["grid"])
    assert (choice["alpha_m"], choice["iterations"]) in {(g["alpha_m"], g["iterations"]) for g in choice["grid"]}
    ours, shifted = w["the visual network's continuation"], w["the prototype shifted to the last seen point"]
    free = w["uncorrected (the motor network's own writing)"]
    split = ctx.split(tuple(n["letters"]))
    motor = ctx.quick_models(split.letters)[1]
    _, drawn = free_run_motor(motor.model, split.test_labels, split.test.shape[1], ctx.arm(motor))
    assert free["distance_to_the_true_second_half"] == pytest.approx(
        float(np.linalg.norm(drawn[:, SEEN:] - split.test[:, SEEN:], axis=-1).mean()), abs=1e-9)
    assert ours["distance_to_the_true_second_half"] < free["distance_to_the_true_second_half"], w
    assert ours["distance_to_the_true_second_half"] < shifted["distance_to_the_true_second_half"], w
    assert ours["distance_to_its_goal"] < free["distance_to_its_goal"], w  # the correction follows the goal


def test_the_inferred_style_passed_to_the_motor_network_as_its_causes(ctx):
    """Issue 18's motor route in `pcaif experiment style --quick`: the motor network with one cause
    vector per training trajectory (fitted to the visual network's per-style predictions) is passed
    the causes of the visual posterior after the first half of each test letter. Recomputed here
    (the motor model trained again, the visual network's causes fitted again): its own writing from the
    passed causes (uncorrected) is nearer the true second halves than the same network's from the
    letter's one-hot causes or its centre, the causes passed differ from one test letter to the
    next, and the passing, its σ and the controller are the training split's choice."""
    n = result(ctx, "style")["numbers"]
    w = n["writing"]["style causes passed to the motor network"]
    choice = w["choice"]
    assert choice["train_distance"] == min(g["train_distance"] for g in choice["grid"])
    assert choice["controller"]["train_distance"] == min(g["train_distance"] for g in choice["controller"]["grid"])
    split = ctx.split(tuple(n["letters"]))
    visual, quick_motor, _ = ctx.quick_models(split.letters)
    fitted = fit_style_causes(visual.model, split.train, split.train_labels)
    motor, training = style_motor_model(visual, fitted, quick_motor, STYLE_MOTOR[0])
    assert training["tracking_fitted"] < training["tracking_one_hot"]  # the fitted causes follow the styles
    for key in ("tracking_one_hot", "tracking_fitted", "tracking_trained", "cause_spread"):
        assert training[key] == pytest.approx(w["motor_training"][key], rel=1e-9), key
    assert training["kept"] == w["motor_training"]["kept"]
    settings = MixtureSettings(**{**n["variants"][DEFAULT_VARIANT]["choice"]["settings"], "noise": choice["noise"]})
    steps, rest = split.test.shape[1], split.test[:, SEEN:]
    weights = continue_from_mixture(visual.model, fitted, split.test[:, :SEEN], steps, settings, split.test_labels).weights
    causes = passed_causes(weights, style_causes_of(motor, len(fitted.causes)), choice["passing"])
    arm = ctx.arm(motor)

    def distance(c):
        return float(np.linalg.norm(motor_writing(motor.model, arm, c, steps)[:, SEEN:] - rest, axis=-1).mean())

    ours = distance(causes)
    assert ours == pytest.approx(w["uncorrected, from the passed causes"]["distance_to_the_true_second_half"], abs=1e-9)
    onehot = distance(motor.model.one_hot(split.test_labels))
    centre = distance(motor.style.centres[split.test_labels])
    assert ours < onehot and ours < centre, (ours, onehot, centre)
    assert len(np.unique(causes.round(9), axis=0)) == len(causes)  # one style per test letter
    # the correction towards the visual continuation brings the writing nearer the truth
    assert w["corrected, from the passed causes"]["distance_to_the_true_second_half"] < ours


@pytest.mark.slow
def test_recognition_with_a_style_cause_inside_each_hypothesis(ctx):
    """`recognition-transform --quick` (8 letters; the recognition test's small model, α_h 0 and 0.01): the template
    rows are recomputed here on every split, the size-and-slant cause chosen on the training split
    keeps the template's level, and the network's hypotheses with and without it recognise the 8
    letters."""
    n = run_experiment("recognition-transform", ctx)
    assert json.loads((ctx.out / "recognition_transform.json").read_text())["numbers"]["letters"] == n["letters"]
    assert [s["split_seed"] for s in n["splits"]] == [None, 1, 2]
    for s in n["splits"]:
        seed = s["split_seed"]
        split = ctx.split(tuple(n["letters"]), seed)
        plain = Template.fit(split.train, split.train_labels, 8).accuracy(split.test, split.test_labels)
        assert s["template"]["test"] == plain
        for key, grid in (("template + transform", [g for g in TRANSFORM_GRID if g[2] == (1.0,)]),
                          ("template + transform + tempo", TRANSFORM_GRID)):
            chosen, _ = select_transform(split.train, split.train_labels, 8, grid)
            assert s[key]["test"] == chosen.accuracy(split.test, split.test_labels)
            assert s[key]["test"]["1"] >= plain["1"] - 0.02, (key, s[key]["test"], plain)
    net = n["network_file_order"]
    assert net["hypotheses"]["test"]["1"] >= 0.9 and net["hypotheses + transform"]["test"]["1"] >= 0.9


def test_recognition_by_one_hypothesis_per_style(ctx):
    """`recognition-styles --quick` (8 letters, the recognition test's small networks): on the
    file-order split and two shuffles, the chosen setting's test accuracy and the template's are
    recomputed here (the styles fitted again on each split's network), the choice is the
    criterion's on the training scores alone, and the 8 letters are recognised on every split,
    within 0.02 of the file order and of the template."""
    n = run_experiment("recognition-styles", ctx)
    assert json.loads((ctx.out / "recognition_styles.json").read_text())["numbers"]["letters"] == n["letters"]
    assert [s["split_seed"] for s in n["splits"]] == [None, 1, 2]
    p = len(n["letters"])
    for s in n["splits"]:
        split = ctx.split(tuple(n["letters"]), s["split_seed"])
        model = _visual(ctx, n["letters"], s["split_seed"])[0].model
        runs = style_runs(model, split)
        row = s["rows"][s["chosen"]]
        scores = [(r["train_cross_fitted"]["1"], np.mean(list(r["train_cross_fitted"].values()))) for r in s["rows"]]
        assert scores[s["chosen"]] == max(scores)
        if row["hypotheses"] == "one per style":
            chosen = StyleHypotheses.fit(runs, split.train, split.train_labels, p, row["beta"], row["prior_variance"],
                                         row["shrinkage"])
        else:
            chosen = mixture_mean_template(runs, split.train, split.train_labels, p, row["prior_variance"],
                                           row["shrinkage"])
        assert chosen.accuracy(split.test, split.test_labels) == s["styles"] == row["test"]
        template = Template.fit(split.train, split.train_labels, p).accuracy(split.test, split.test_labels)
        assert s["template"] == template
        assert s["styles"]["1"] >= 0.98 and s["styles"]["1"] >= template["1"] - 0.02, s
    whole = [s["styles"]["1"] for s in n["splits"]]
    assert max(abs(w - whole[0]) for w in whole) <= 0.02
    assert n["robustness"]["max_difference_from_file_order"] == max(abs(w - whole[0]) for w in whole)
