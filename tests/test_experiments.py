"""The paper's claims, checked on quick runs of the experiments (`pcaif experiment NAME --quick`).

The quick runs use small models trained in seconds (once per test run: the run's model cache), so
these tests need only the data set (the ``data_path`` fixture). Each test reads the numbers the
experiment wrote to its JSON file, so it checks what the command reports, not a separate
computation. The heavier experiments have files of their own (capacity, recognition and style,
precision, body and sensing), so that the suite's workers run them side by side."""

import json

import numpy as np
import pytest
from experiment_util import figures_exist, result

from pcaif_apps.cli import main
from pcaif_apps.experiments import REGISTRY, Context, run_experiment
from pcaif_apps.experiments.gains import ALPHA_M_GRID, control_gain_error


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
