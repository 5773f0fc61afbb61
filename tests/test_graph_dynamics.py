"""The controller node's active-inference correction through the body's dynamics
(``forward_model:=dynamics``, a file of ``pcaif babble-body``, the body's state from
``joint_states``): in lockstep the graph computes what the in-process EpisodeRunner does with the
same DynamicsForwardModel, told the plant's state at rest and after every step, signal for
signal; the correction brings the MuJoCo arm's pen closer to its goal than open loop; a file that is no dynamics file, or of another arm, is refused at start naming it."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from pcaif_model.arm import Arm, ArmConfig
from pcaif_model.babbling import BabblingConfig
from pcaif_model.body_dynamics import DynamicsConfig
from pcaif_model.dynamics_file import learn_body_dynamics, save_dynamics
from pcaif_model.mujoco_body import MujocoBodyConfig

from graph_util import (
    assert_graph_equals_core,
    domain_id,
    make_models,
    reference,
    running_graph,
)

pytestmark = pytest.mark.graph
PY = sys.executable
QUICK = DynamicsConfig(babbling=BabblingConfig(steps=600, batch=4, seed=0))


def _dynamics(tmp_path, arm: Arm, body: MujocoBodyConfig, step_period: float) -> str:
    return str(save_dynamics(tmp_path / "dynamics.npz", learn_body_dynamics(arm, body, step_period, config=QUICK)))


def test_graph_matches_the_core_with_the_correction_through_the_dynamics(tmp_path):
    vp, mp = make_models(tmp_path, n_hidden=30, seed=5)
    arm_params = {"steps": 30, "body": "mujoco", "step_period": 0.01, "kp": 100.0, "sigma2": 0.3, "t0": 5, "seed": 2,
                  "timeout": 10.0}
    dyn = _dynamics(tmp_path, Arm(), MujocoBodyConfig(kp=100.0), 0.01)
    slack = {"timeout": 10.0}
    params = {"visual_pcrnn": {"model": str(vp), "mode": "predict", **slack},
              "motor_pcrnn": {"model": str(mp), "alpha_h": 1e-3, **slack},
              "aif_controller": {"alpha_m": 1.0, "iterations": 5, "forward_model": "dynamics",
                                 "forward_model_file": dyn, "timeout": 8.0},
              "arm_sim": arm_params}
    letters, steps = ["a", "b", "c"], arm_params["steps"]
    with running_graph(params, tmp_path) as (procs, client):
        results = [client.run_episode(letter, i, procs, timeout=60) for i, letter in enumerate(letters)]
    ref = reference(params, letters, steps)
    open_loop = reference({**params, "aif_controller": {"alpha_m": 0.0}}, letters, steps)
    worst = assert_graph_equals_core(results, ref, steps)
    # the correction works: the MuJoCo arm's pen nearer the goal T(oᵛ) than open loop (random models: the
    # motor network's own writing is not the visual network's)
    def gap(tr) -> float:
        return float(np.mean([np.linalg.norm(t["pen"] - t["goal"], axis=-1).mean() for t in tr]))
    corrected, free = gap(ref), gap(open_loop)
    assert corrected < 0.5 * free, (corrected, free)
    print(f"max |graph − core| = {worst:.3e}; pen to the goal {corrected:.3f} (open loop {free:.3f})")


def _refused(args) -> str:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id()), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    p = subprocess.run([PY, "-m", "aif_controller_node.aif_controller_node", "--ros-args", *args], env=env,
                       capture_output=True, text=True, timeout=60)
    text = p.stdout + p.stderr
    assert p.returncode == 2, text
    assert "refusing to start" in text and "Traceback" not in text, text
    return text


def test_a_bad_dynamics_file_is_refused_at_start_naming_it(tmp_path):
    vp, _ = make_models(tmp_path, n_hidden=10)
    out = _refused(["-p", "forward_model:=dynamics", "-p", f"forward_model_file:={vp}"])
    assert f"{vp} is not a pcaif body dynamics file" in out, out
    out = _refused(["-p", "forward_model:=dynamics"])
    assert "needs a body dynamics file (pcaif babble-body)" in out, out
    other = _dynamics(tmp_path, Arm(ArmConfig(link_lengths=(5.0, 4.0, 2.0))), MujocoBodyConfig(), 0.01)
    out = _refused(["-p", "forward_model:=dynamics", "-p", f"forward_model_file:={other}"])
    assert "dynamics babbled on the arm" in out and "5.0" in out, out


def test_latency_compensation_without_what_it_needs_is_refused_at_start_naming_it(tmp_path):
    """It needs the dynamics forward model, clock realtime and a file with the model for every latency."""
    out = _refused(["-p", "latency_compensation:=true"])
    assert "latency_compensation needs forward_model = dynamics" in out, out
    plain = _dynamics(tmp_path, Arm(), MujocoBodyConfig(kp=100.0), 0.01)
    on = ["-p", "forward_model:=dynamics", "-p", f"forward_model_file:={plain}", "-p", "latency_compensation:=true"]
    out = _refused(on)
    assert "latency_compensation is for clock realtime" in out, out
    out = _refused([*on, "-p", "clock:=realtime"])
    assert "has no model for every latency" in out and "--latency-aware" in out, out
