"""The paper's claims, checked on quick runs of the experiments (`pcaif experiment NAME --quick`).

The quick runs train their own small models (seconds), so these tests need only the data set (the
``data_path`` fixture).
Each test reads the numbers the experiment wrote to its JSON file, so it checks what the
command reports, not a separate computation."""

import json

import numpy as np
import pytest

from pcaif_apps.cli import main
from pcaif_apps.experiments import REGISTRY, Context, run_experiment
from pcaif_apps.experiments.gains import ALPHA_M_GRID, control_gain_error
from pcaif_apps.experiments.precision import (
    fixed_settings,
    precision_settings,
    tuning_error,
)
from pcaif_model.precision import PrecisionConfig


@pytest.fixture(scope="module")
def ctx(tmp_path_factory, data_path):  # data_path: skipped, naming `pcaif data fetch`, without the data set
    return Context(out=tmp_path_factory.mktemp("experiments"), quick=True, data=str(data_path), log=lambda s: None)


_DONE: dict = {}


def result(ctx, name):
    """Run the experiment once per module; return its JSON as written."""
    if name not in _DONE:
        run_experiment(name, ctx)
        _DONE[name] = json.loads((ctx.out / f"{name}.json").read_text())
    return _DONE[name]


def figures_exist(ctx, res):
    assert res["figures"], "no figure written"
    for f in res["figures"]:
        assert (ctx.out / f).stat().st_size > 1000, f


@pytest.mark.slow
def test_heatmaps_predictions_resemble_the_letters(ctx):
    res = result(ctx, "heatmaps")
    figures_exist(ctx, res)
    n = res["numbers"]
    assert res["quick"] is True and res["wall_seconds"] > 0
    # the visual prediction is closer to its own letter's test samples than a point at the origin is
    assert n["test_distance"]["mean"] < 0.8


@pytest.mark.slow
def test_inference_converges_to_the_right_letter(ctx):
    res = result(ctx, "inference")
    figures_exist(ctx, res)
    by_size = {len(r["letters"]): r for r in res["numbers"]["results"]}
    three = by_size[3]
    assert three["test_trajectories"] == 60
    assert three["accuracy"] >= 0.9, three["accuracy_per_presentation"]
    assert three["accuracy_per_presentation"][-1] >= three["accuracy_per_presentation"][0]
    # 4 letters: recorded, and at least well above chance (1/4); the paper's claim is checked on 3
    assert by_size[4]["accuracy"] > 0.4, by_size[4]["accuracy"]


@pytest.mark.slow
def test_recognition_of_more_letters_by_the_letter_hypotheses(ctx):
    """Quick run (3 and 8 letters, small models trained here): the hypotheses recognise 8 letters
    where the paper's gradient descent on the causes does not, better as more of each letter is
    seen, at the level of the template with no network (recomputed here; the network is not above
    it) on the file-order split and two shuffles; training accuracies are cross-fitted only; α_h's
    sensitivity covers its grid."""
    from pcaif_model.recognition import ALPHA_H_GRID
    from pcaif_model.template import Template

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


@pytest.mark.slow
def test_recognition_with_a_style_cause_inside_each_hypothesis(ctx):
    """`recognition-transform --quick` (8 letters; the recognition test's small model, α_h 0 and 0.01): the template
    rows are recomputed here on every split, the size-and-slant cause chosen on the training split
    keeps the template's level, and the network's hypotheses with and without it recognise the 8
    letters."""
    from pcaif_model.data import letter_split
    from pcaif_model.template import TRANSFORM_GRID, Template, select_transform

    n = run_experiment("recognition-transform", ctx)
    assert json.loads((ctx.out / "recognition_transform.json").read_text())["numbers"]["letters"] == n["letters"]
    assert [s["split_seed"] for s in n["splits"]] == [None, 1, 2]
    for s in n["splits"]:
        seed = s["split_seed"]
        split = ctx.split(tuple(n["letters"])) if seed is None else letter_split(ctx.dataset(), tuple(n["letters"]), seed=seed)
        plain = Template.fit(split.train, split.train_labels, 8).accuracy(split.test, split.test_labels)
        assert s["template"]["test"] == plain
        for key, grid in (("template + transform", [g for g in TRANSFORM_GRID if g[2] == (1.0,)]),
                          ("template + transform + tempo", TRANSFORM_GRID)):
            chosen, _ = select_transform(split.train, split.train_labels, 8, grid)
            assert s[key]["test"] == chosen.accuracy(split.test, split.test_labels)
            assert s[key]["test"]["1"] >= plain["1"] - 0.02, (key, s[key]["test"], plain)
    net = n["network_file_order"]
    assert net["hypotheses"]["test"]["1"] >= 0.9 and net["hypotheses + transform"]["test"]["1"] >= 0.9


def test_sandbox_control_learning_and_perturbation(ctx):
    n = result(ctx, "sandbox")["numbers"]
    ctrl = n["controlled_final_distance"]
    assert max(float(a) for a in ctrl) > 0 and ctrl["3.0"] < 0.5 * ctrl["0.0"]
    nat = n["natural_final_distance"]
    assert nat[str(n["learning_iterations"])] < 0.2 * nat["0"]
    pert = n["perturbation"]
    assert pert["final_distance_with_control"] < pert["final_distance_without_control"]


def test_motor_drawing_follows_the_visual_prediction(ctx):
    n = result(ctx, "motor")["numbers"]
    assert n["tracking_distance"] < 0.4
    assert np.isfinite(n["test_distance"])


@pytest.mark.slow
def test_control_reduces_error_under_perturbation(ctx):
    n = result(ctx, "perturbation")["numbers"]
    ctrl = n["curves"]["controlled"]["mean"]
    free = n["curves"]["uncontrolled"]["mean"]
    for s2, c, f in zip(n["sigma2"], ctrl, free):
        if s2 >= 0.2:
            assert c < f, (s2, c, f)
    # the error grows with the perturbation in both cases
    assert free[-1] > free[0] and ctrl[-1] > ctrl[0]
    # the other reading of the paper (one offset held for t > 10): control helps there too
    off = n["offset_curves"]
    for s2, c, f in zip(n["sigma2"], off["controlled"]["mean"], off["uncontrolled"]["mean"]):
        if s2 >= 0.2:
            assert c < f, ("offset", s2, c, f)
    # the gains are the grid's argmin, and that grid point's error, recomputed here, is on the
    # training letters (the test letters would give another number)
    g = n["gains"]
    best = min(n["gain_grid"], key=lambda r: r["train_error"])
    assert (best["alpha_m"], best["alpha_h_m"]) == (g["alpha_m"], g["alpha_h_m"])
    visual, motor, _ = ctx.models()
    split, arm = ctx.split(visual.letters), ctx.arm(motor)
    labels = np.repeat(np.arange(len(visual.letters)), 4)  # the quick selection's episodes per letter
    again = control_gain_error(visual.model, motor.model, arm, labels, split, g["alpha_m"], g["alpha_h_m"])
    assert again["train_error"] == pytest.approx(g["train_error"], rel=1e-12)
    interior = [r for r in n["gain_grid"] if r["alpha_m"] not in (min(ALPHA_M_GRID), max(ALPHA_M_GRID))]
    assert best in interior, "the chosen α_m is on an edge of its grid"


def test_control_reduces_error_for_down_scaling(ctx):
    n = result(ctx, "scaling")["numbers"]
    for s, c, f in zip(n["scale"], n["curves"]["controlled"], n["curves"]["uncontrolled"]):
        if s < 1.0:
            assert c < f, (s, c, f)


def test_control_reduces_error_for_small_rotations(ctx):
    n = result(ctx, "rotation")["numbers"]
    for th, c, f in zip(n["rotation"], n["curves"]["controlled"], n["curves"]["uncontrolled"]):
        if 0 < abs(th) <= np.pi / 12 + 1e-9:
            assert c < f, (th, c, f)


def test_control_fires_less_as_the_threshold_rises(ctx):
    n = result(ctx, "intermittent")["numbers"]
    rows = [r for r in n["rows"] if r["threshold"] > 0]
    fr = [r["fraction_controlled"] for r in rows]
    assert all(a >= b for a, b in zip(fr, fr[1:])), fr
    assert fr[0] > fr[-1] + 0.3, fr
    assert n["rows"][0]["threshold"] == 0 and n["rows"][0]["fraction_controlled"] == 1.0


def test_motor_to_visual_correction_reduces_the_impaired_visual_error(ctx):
    n = result(ctx, "impairment")["numbers"]
    for s2, c, u in zip(n["sigma_i2"], n["curves"]["corrected"], n["curves"]["uncorrected"]):
        if s2 >= 0.04:
            assert c < u, (s2, c, u)
    assert n["curves"]["uncorrected"][-1] > n["curves"]["uncorrected"][0]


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
    from pcaif_apps.experiments.sensing import source_gain_error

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


@pytest.mark.slow
def test_capacity_ours_competitive_with_the_bptt_baseline(ctx):
    """Ours (local rules, visual supervision only) against RNN+FM (BPTT through the same forward
    model): within 2× its test error at every letter count. The paper's claim: ours is competitive
    with MTRNN (n = 50), by the definition written into the result (mean ratio ≤ 1.25, ≤ 2× at every
    letter count). The MTRNN baselines do learn to draw: below 1.8 at every letter count (the pen
    left at the start is 2.2 from the letters a, b, c; the former MTRNN implementation was at 3.8–8)."""
    res = result(ctx, "capacity")
    figures_exist(ctx, res)
    n = res["numbers"]
    assert n["complete"]
    for model in ("ours_n50", "mtrnn_n50", "mtrnn_n100", "rnn_fm_n50"):
        assert all(np.isfinite(n["summary"][model]["mean"])), model
    ours = np.asarray(n["summary"]["ours_n50"]["mean"])
    fm = np.asarray(n["summary"]["rnn_fm_n50"]["mean"])
    assert np.all(ours <= 2.0 * fm), (ours, fm)
    assert np.all(ours < 1.5), ours  # ours writes the letters (the test letters' own spread is ≈ 0.43)
    for model in ("mtrnn_n50", "mtrnn_n100"):
        mt = np.asarray(n["summary"][model]["mean"])
        assert np.all(mt < 1.8), (model, mt)
    comp = n["competitiveness"]
    assert comp["competitive"], comp
    assert comp["mean_ratio"] <= 1.25 and comp["max_ratio"] <= 2.0, comp


@pytest.mark.slow
def test_appendix_grids_are_written(ctx, tmp_path):
    # the module's data set, so that the quick models trained for the module are reused (they are cached by it)
    out = run_experiment("appendix", Context(out=tmp_path, quick=True, data=ctx.data, log=lambda s: None))
    assert set(out) == {"perturbation", "scaling", "rotation", "impairment"}
    for fig in ("fig13_perturbation_examples.png", "fig14_scaling_examples.png", "fig15_rotation_examples.png",
                "fig16_impairment_examples.png"):
        assert (tmp_path / fig).stat().st_size > 1000
    for name in ("perturbation", "scaling", "rotation", "impairment"):
        result(ctx, name)
    for fig in ("fig13_perturbation_examples.png", "fig14_scaling_examples.png", "fig15_rotation_examples.png",
                "fig16_impairment_examples.png"):
        assert (ctx.out / fig).stat().st_size > 1000


def test_cli_experiment_command(tmp_path, capsys, data_path):
    assert main(["experiment", "sandbox", "--quick", "--out", str(tmp_path), "--data", str(data_path)]) == 0
    assert json.loads((tmp_path / "sandbox.json").read_text())["experiment"] == "sandbox"
    assert main(["experiment", "nonsense", "--quick", "--out", str(tmp_path)]) == 2
    assert "unknown experiment" in capsys.readouterr().err
    assert main(["experiment", "motor", "--out", str(tmp_path), "--visual", str(tmp_path / "missing.npz"),
                 "--motor", str(tmp_path / "missing.npz")]) == 2
    assert set(REGISTRY) >= {"heatmaps", "inference", "sandbox", "motor", "capacity", "intermittent", "perturbation",
                             "scaling", "rotation", "impairment", "appendix", "body", "sensing"}


def test_style_continuation_and_recognition(ctx):
    """`pcaif experiment style --quick` (a, b, c; small networks trained here): the references are
    recomputed here; the networks told the letter continue its second half closer than the
    letter's prototype (they use the half they saw), the settings are the training split's choice
    (the chosen point's training distance recomputed), and the style network still recognises the
    letters as the template does."""
    from pcaif_apps.experiments.style import SEEN, references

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
