"""Learning through the graph: from an untrained motor model, online learning in the motor node
lowers the tracking error episode after episode, exactly as the in-process core does."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from graph_util import reference, running_graph

pytestmark = pytest.mark.graph
ROOT = Path(__file__).resolve().parents[1]


def test_online_motor_learning_in_the_graph_lowers_the_tracking_error(tmp_path):
    from pcaif_model.arm import ArmConfig
    from pcaif_model.models import ModelFile, save_model
    from pcaif_model.pcrnn import PCRNN
    from pcaif_model.pcrnn_parameters import PCRNNConfig

    visual = ROOT / "models" / "visual_abc.npz"
    if not visual.is_file():
        pytest.fail(f"shipped visual model missing: {visual}")
    motor = tmp_path / "untrained_motor.npz"
    save_model(motor, ModelFile(model=PCRNN.random(PCRNNConfig(n_hidden=100, n_causes=3, n_out=3), 1), kind="motor",
                                letters=("a", "b", "c"), arm=ArmConfig()))
    params = {"visual_pcrnn": {"model": str(visual)},
              "motor_pcrnn": {"model": str(motor), "mode": "learn", "schedule": "online", "alpha_h": 1e-4,
                              "lr_out": 0.01, "lr_rec": 1.0, "save_model": str(tmp_path / "learned.npz")},
              "aif_controller": {"timeout": 8.0}, "arm_sim": {"steps": 60, "timeout": 10.0}}
    letters = list("abc" * 4)
    with running_graph(params, tmp_path, listen=("error_sq",)) as (procs, client):
        results = [client.run_episode(letter, i, procs) for i, letter in enumerate(letters)]
    assert all(r.ok for r in results), [r.reason for r in results if not r.ok]
    curve = np.array([r.tracking_error() for r in results])
    rounds = curve.reshape(4, 3).mean(axis=1)  # one round = a, b, c
    print("tracking error per episode:", np.round(curve, 4).tolist(), "per round:", np.round(rounds, 4).tolist())
    assert np.all(np.diff(rounds) < 0), rounds
    assert rounds[-1] < 0.85 * rounds[0], rounds
    # the same curve as the in-process core, and the learned model was saved on shutdown
    ref = reference(params, letters, 60)
    want = np.array([np.mean(np.sqrt(r["error_sq"])) for r in ref])
    np.testing.assert_allclose(curve, want, rtol=0, atol=1e-9)
    assert (tmp_path / "learned.npz").is_file()
    assert all(code == 0 for code in procs.exit_codes.values()), procs.exit_codes
