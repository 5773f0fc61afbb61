"""The learned body dynamics, the forward model through them, and episodes in lockstep with a body."""

import numpy as np
import pytest

from pcaif_model.arm import Arm
from pcaif_model.babbling import BabblingConfig
from pcaif_model.body import KinematicBody
from pcaif_model.body_dynamics import (
    BodyDynamicsModel,
    DynamicsConfig,
    DynamicsForwardModel,
    babble_dynamics,
)
from pcaif_model.controller import ActiveInferenceController, ControllerConfig
from pcaif_model.episode import ArmSimulator, EpisodeRunner, PCRNNUnit
from pcaif_model.mujoco_body import MujocoBody, MujocoBodyConfig
from pcaif_model.pcrnn import PCRNN
from pcaif_model.pcrnn_parameters import PCRNNConfig

pytestmark = pytest.mark.unit

SMALL = DynamicsConfig(babbling=BabblingConfig(steps=400, batch=4, seed=0))


def _models():
    v = PCRNN.random(PCRNNConfig(n_hidden=20, n_causes=2, n_out=2), seed=1)
    m = PCRNN.random(PCRNNConfig(n_hidden=20, n_causes=2, n_out=3), seed=2)
    return v, m


def _episode(arm, plant, model=None, dynamics=None, alpha_m=0.05, iterations=1):
    v, m = _models()
    runner = EpisodeRunner(PCRNNUnit(v), PCRNNUnit(m, alpha_h=0.01),
                           ActiveInferenceController(model or arm, ControllerConfig(alpha_m=alpha_m, iterations=iterations)),
                           plant=plant, dynamics=dynamics)
    return runner.run(v.one_hot(np.array([0, 1])), m.one_hot(np.array([0, 1])), 20)


def test_babbling_learns_the_servo_dynamics_far_better_than_no_motion():
    arm = Arm()
    model, info = babble_dynamics(MujocoBody(arm), arm, 0.01, SMALL)
    assert info["held_out_pen_error"] < 0.1 * info["held_out_pen_step"]
    assert info["held_out_rms_theta"] < 0.01


def test_the_forward_model_through_the_dynamics_has_the_right_jacobian():
    arm = Arm()
    rng = np.random.default_rng(0)
    dyn = BodyDynamicsModel(3, 0.01, rng.normal(size=(6, 10)) * 0.3)
    fm = DynamicsForwardModel(arm, dyn)
    state = KinematicBody(arm).reset(4)
    fm.observe(state)
    m = rng.normal(size=(4, 3))
    _, jac = fm.forward_and_jacobian(m)
    h = 1e-6
    for j in range(3):
        dm = np.zeros_like(m)
        dm[:, j] = h
        fd = (fm.forward_and_jacobian(m + dm)[0] - fm.forward_and_jacobian(m - dm)[0]) / (2 * h)
        np.testing.assert_allclose(jac[:, :, j], fd, rtol=1e-5, atol=1e-7)
    with pytest.raises(RuntimeError, match="observe"):
        DynamicsForwardModel(arm, dyn).forward_and_jacobian(m)


def test_an_episode_with_the_kinematic_body_is_bit_identical_to_todays():
    arm = Arm()
    today = _episode(arm, ArmSimulator(arm))
    explicit = _episode(arm, ArmSimulator(arm, body=KinematicBody(arm), step_period=0.05))
    for name in ("pen", "joints", "m_star", "o_v", "error"):
        np.testing.assert_array_equal(today[name], explicit[name])


def test_an_episode_with_stiff_mujoco_servos_and_a_long_step_equals_the_kinematic_one():
    arm = Arm()
    kin = _episode(arm, ArmSimulator(arm))
    mj = _episode(arm, ArmSimulator(arm, body=MujocoBody(arm, MujocoBodyConfig(kp=5000.0)), step_period=0.2))
    np.testing.assert_allclose(mj["pen"], kin["pen"], atol=1e-3)


def test_the_correction_through_the_dynamics_follows_the_goal_closer_than_the_kinematic_correction():
    """On a lagging body (kp 100, 10 ms a step) the pen follows the controller's goal T(oᵛₜ)
    closer when the correction is computed through the learned dynamics than through the
    kinematics alone (random small networks; here 0.07 against 3.2)."""
    arm = Arm()
    cfg = MujocoBodyConfig(kp=100.0)
    model, _ = babble_dynamics(MujocoBody(arm, cfg), arm, 0.01, SMALL)
    fm = DynamicsForwardModel(arm, model)
    runs = {"kinematic_f": _episode(arm, ArmSimulator(arm, body=MujocoBody(arm, cfg)), alpha_m=0.2),
            "dynamics": _episode(arm, ArmSimulator(arm, body=MujocoBody(arm, cfg)), fm, fm, alpha_m=10.0, iterations=10)}
    gap = {k: float(np.linalg.norm(t["pen"] - t["goal"], axis=-1).mean()) for k, t in runs.items()}
    assert gap["dynamics"] < 0.5 * gap["kinematic_f"], gap


def test_the_runner_refuses_a_dynamics_model_the_controller_does_not_use():
    arm = Arm()
    v, m = _models()
    fm = DynamicsForwardModel(arm, BodyDynamicsModel(3, 0.01))
    with pytest.raises(ValueError, match="dynamics forward model"):
        EpisodeRunner(PCRNNUnit(v), PCRNNUnit(m), ActiveInferenceController(arm), ArmSimulator(arm), dynamics=fm)
