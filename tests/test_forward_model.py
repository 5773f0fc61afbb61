"""The learned forward model f̂: its Jacobian, online learning, motor babbling, model files, and
the controller and episode runner using it."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pcaif_apps.cli import main
from pcaif_model.arm import Arm, ArmConfig
from pcaif_model.babbling import (
    BabblingConfig,
    babble,
    babbling_commands,
    forward_error,
)
from pcaif_model.controller import ActiveInferenceController, ControllerConfig
from pcaif_model.episode import ArmSimulator, EpisodeRunner, PCRNNUnit
from pcaif_model.forward_model import (
    ForwardModelConfig,
    ForwardModelFile,
    ForwardModelFileError,
    ForwardModelKind,
    LearnedForwardModel,
    load_forward_model,
    save_forward_model,
)
from pcaif_model.models import ModelFile, save_model
from pcaif_model.paths import models_dir
from pcaif_model.pcrnn import PCRNN
from pcaif_model.pcrnn_parameters import PCRNNConfig, PCRNNWeights

SHIPPED = models_dir() / "forward_arm.npz"


def test_jacobian_matches_finite_differences():
    fm = LearnedForwardModel(ForwardModelConfig(n_hidden=16, seed=3))
    m = np.random.default_rng(0).standard_normal((5, 3))
    _, jac = fm.forward_and_jacobian(m)
    eps = 1e-6
    for j in range(3):
        d = np.zeros(3)
        d[j] = eps
        num = (fm.forward(m + d) - fm.forward(m - d)) / (2 * eps)
        assert np.allclose(jac[:, :, j], num, atol=1e-7)


def test_babbling_learns_the_arm_and_its_error_falls():
    arm = Arm()
    fm = LearnedForwardModel()
    res = babble(fm, arm, BabblingConfig(steps=3000, batch=16, eval_every=1000, seed=1))
    err = res["curve"]["error"]
    assert err[0] > 2.0 and err[-1] < 0.25 * err[0] and err[-1] < 0.4
    assert res["curve"]["steps"] == [0, 1000, 2000, 3000]
    # smooth commands: a step moves the command far less than its spread
    cmds = babbling_commands(BabblingConfig(steps=500, batch=4), 3)
    assert np.abs(np.diff(cmds, axis=0)).mean() < 0.1 * cmds.std()
    assert 0.6 < cmds.std() < 1.4
    # seeded: the same commands twice, others with another seed
    again = babbling_commands(BabblingConfig(steps=500, batch=4), 3)
    assert np.array_equal(cmds, again)
    assert not np.allclose(cmds, babbling_commands(BabblingConfig(steps=500, batch=4, seed=5), 3))


def test_learning_rate_zero_is_frozen_and_divergence_is_refused():
    fm = LearnedForwardModel(ForwardModelConfig(lr=0.0))
    w = {k: v.copy() for k, v in fm.w.items()}
    fm.learn(np.zeros((2, 3)), np.ones((2, 2)))
    assert all(np.array_equal(w[k], fm.w[k]) for k in w)
    wild = LearnedForwardModel(ForwardModelConfig(lr=50.0))
    with pytest.raises(ValueError, match="diverged"):
        for _ in range(50):
            wild.learn(np.random.default_rng(0).standard_normal((8, 3)) * 3, np.full((8, 2), 100.0))


@pytest.mark.parametrize("bad, match", [
    (dict(n_hidden=0), "n_hidden"), (dict(lr=-1.0), "lr"), (dict(lr=float("nan")), "lr"),
    (dict(init_scale=0.0), "init_scale"), (dict(seed=-1), "seed"), (dict(n_joints=1.5), "n_joints"),
])
def test_config_is_validated(bad, match):
    with pytest.raises(ValueError, match=match):
        ForwardModelConfig(**bad)


def test_bad_inputs_are_refused():
    fm = LearnedForwardModel()
    with pytest.raises(ValueError, match="shape"):
        fm.forward_and_jacobian(np.zeros((2, 4)))
    with pytest.raises(ValueError, match="non-finite"):
        fm.learn(np.zeros((1, 3)), np.array([[np.nan, 0.0]]))
    with pytest.raises(ValueError, match="observed pen"):
        fm.learn(np.zeros((2, 3)), np.zeros((3, 2)))
    with pytest.raises(ValueError, match="forward_model must be one of analytic, learned"):
        ForwardModelKind.parse("neural")
    assert ForwardModelKind.parse("learned") is ForwardModelKind.LEARNED


def test_model_file_round_trip_and_validation(tmp_path):
    fm = LearnedForwardModel(ForwardModelConfig(n_hidden=8))
    path = save_forward_model(tmp_path / "f.npz", ForwardModelFile(fm, ArmConfig(), {"note": "x"}))
    back = load_forward_model(path)
    m = np.random.default_rng(1).standard_normal((4, 3))
    assert np.array_equal(back.model.forward(m), fm.forward(m))
    assert back.arm == ArmConfig() and back.info == {"note": "x"}
    with pytest.raises(ForwardModelFileError, match="not found"):
        load_forward_model(tmp_path / "missing.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ForwardModelFileError, match="not a readable"):
        load_forward_model(tmp_path / "junk.npz")
    # a PC-RNN model file is not a forward model
    pcfg = PCRNNConfig(n_hidden=6, n_causes=1, n_out=3, n_factors=3)
    pc = PCRNN(pcfg, PCRNNWeights.initialise(pcfg, np.random.default_rng(0)))
    save_model(tmp_path / "motor.npz", ModelFile(pc, "motor", ("a",), arm=ArmConfig()))
    with pytest.raises(ForwardModelFileError, match="not a pcaif forward model"):
        load_forward_model(tmp_path / "motor.npz")
    # wrong shapes, NaN weights, another version, a missing array
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads(str(arrays["meta"]))
    for name, change, match in (
        ("shape", {"w1": np.zeros((8, 4))}, "shape"),
        ("nan", {"b2": np.array([np.nan, 0.0])}, "non-finite"),
        ("version", {"meta": np.array(json.dumps({**meta, "format_version": 99}))}, "version 99"),
        ("joints", {"meta": np.array(json.dumps({**meta, "arm": {**meta["arm"], "link_lengths": [1.0, 2.0],
                                                                  "joint_offsets": [0.0, 0.0]}}))}, "3 joints"),
    ):
        bad = tmp_path / f"{name}.npz"
        np.savez(bad, **{**arrays, **change})
        with pytest.raises(ForwardModelFileError, match=match):
            load_forward_model(bad)
    bad = tmp_path / "lacks.npz"
    np.savez(bad, **{k: v for k, v in arrays.items() if k != "w2"})
    with pytest.raises(ForwardModelFileError, match="lack"):
        load_forward_model(bad)


def test_shipped_model_is_accurate_on_its_arm():
    """The shipped f̂ is as accurate as the docs say (held-out error 0.038 canvas units after
    40,000 babbling steps), measured here on commands it never babbled, and far better than
    the same recipe babbled a tenth as long."""
    ff = load_forward_model(SHIPPED)
    arm = Arm(ff.arm)
    held = babbling_commands(BabblingConfig(batch=32, seed=123), 3, steps=300)[::10].reshape(-1, 3)
    shipped = forward_error(ff.model, arm, held)
    assert shipped < 0.05, shipped
    short = LearnedForwardModel(ForwardModelConfig(n_hidden=ff.model.config.n_hidden, lr=ff.model.config.lr, seed=0))
    babble(short, arm, BabblingConfig(steps=4000, batch=32, eval_every=4000, seed=0))
    assert shipped < 0.5 * forward_error(short, arm, held)


def test_controller_and_runner_with_a_learned_model():
    """The controller takes f̂ in place of f; the runner adapts f̂ from the pen it observes."""
    arm = Arm()
    mcfg = PCRNNConfig(n_hidden=10, n_causes=2, n_out=3, n_factors=5)
    vcfg = PCRNNConfig(n_hidden=10, n_causes=2, n_out=2, n_factors=5)
    pc = PCRNN(mcfg, PCRNNWeights.initialise(mcfg, np.random.default_rng(2)))
    vis = PCRNN(vcfg, PCRNNWeights.initialise(vcfg, np.random.default_rng(3)))
    fm = LearnedForwardModel(ForwardModelConfig(lr=0.01))
    ctrl = ActiveInferenceController(fm, ControllerConfig(alpha_m=0.02))
    out = ctrl.step(np.zeros((2, 3)), np.ones((2, 2)))
    assert np.allclose(out.o_m, fm.forward(np.zeros((2, 3))))
    with pytest.raises(ValueError, match="needs the plant"):
        EpisodeRunner(PCRNNUnit(vis), PCRNNUnit(pc), ctrl)
    runner = EpisodeRunner(PCRNNUnit(vis), PCRNNUnit(pc), ctrl, ArmSimulator(arm), forward_learner=fm)
    before = fm.w["w2"].copy()
    tr = runner.run(vis.one_hot([0, 1]), pc.one_hot([0, 1]), steps=5)
    assert fm.updates == 5 and not np.array_equal(before, fm.w["w2"])
    assert np.allclose(tr["pen"], arm.forward(tr["m_star"].reshape(-1, 3)).reshape(2, 5, 2))


def test_cli_babble_writes_a_model_that_loads(tmp_path):
    out = tmp_path / "f.npz"
    assert main(["babble", "--out", str(out), "--steps", "300", "--link-lengths", "7", "3", "2", "--quiet",
                 "--metrics", str(tmp_path / "m.json")]) == 0
    ff = load_forward_model(out)
    assert ff.arm.link_lengths == (7.0, 3.0, 2.0)
    assert json.loads((tmp_path / "m.json").read_text())["curve"]["steps"][-1] == 300
    assert main(["babble", "--out", str(out), "--steps", "0"]) == 2
