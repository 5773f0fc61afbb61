"""The body's dynamics for a command arriving at any latency into its step, from the joints' effort
(pcaif_model.latency_dynamics): the late body, the learned model against today's one-latency model,
the forward model's Jacobian, the file, and the correction through it on late commands."""

import numpy as np
import pytest

from pcaif_apps.experiments.dynamics import QUICK_BABBLING, LetterWriter
from pcaif_apps.experiments.paths import ALPHABET_MOTOR_FILE, ALPHABET_VISUAL_FILE
from pcaif_model.arm import Arm
from pcaif_model.babbling import BabblingConfig, babbling_commands
from pcaif_model.body import KinematicBody
from pcaif_model.body_dynamics import (
    DynamicsConfig,
    DynamicsForwardModel,
    babble_dynamics,
)
from pcaif_model.dynamics_file import learn_body_dynamics, load_dynamics, save_dynamics
from pcaif_model.latency_dynamics import (
    LatencyDynamicsModel,
    LatencyForwardModel,
    babble_latency_dynamics,
)
from pcaif_model.models import load_model
from pcaif_model.mujoco_body import MujocoBody, MujocoBodyConfig
from pcaif_model.plant import LateBody

pytestmark = pytest.mark.unit

SMALL = DynamicsConfig(babbling=BabblingConfig(steps=2000, batch=4, seed=0))
DT = 0.01


def test_a_late_body_with_a_latency_drawn_each_step_is_the_constant_one_when_the_draws_are():
    arm = Arm()
    theta = arm.joint_map.to_theta(babbling_commands(BabblingConfig(steps=30, batch=2, seed=3), arm.n_joints))
    a, b = LateBody(MujocoBody(arm), 0.004), LateBody(MujocoBody(arm), lambda: 0.004)
    a.reset(2), b.reset(2)
    for t in range(30):
        a.command(theta[t]), b.command(theta[t])
        sa, sb = a.advance(DT), b.advance(DT)
        np.testing.assert_array_equal(sa.position, sb.position)
    assert b.last_latency == 0.004
    b.latency = lambda: DT  # a command no earlier than the step's end: refused, naming it
    b.command(theta[0])
    with pytest.raises(ValueError, match="not within the step"):
        b.advance(DT)


def _held_out(arm: Arm, late: float, holds: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """States (θ, θ̇, τ), commands and next (θ, θ̇) on a fresh body, commands ``late`` s into each step;
    ``holds``: every other command repeats the one before (so the set-point held varies on its own)."""
    theta = arm.joint_map.to_theta(babbling_commands(BabblingConfig(steps=200, batch=2, seed=9), arm.n_joints))
    if holds:
        theta[1::2] = theta[0:-1:2]
    body = LateBody(MujocoBody(arm), late)
    state = body.reset(2)
    xs, cs, ns = [], [], []
    for t in range(len(theta)):
        xs.append(np.concatenate([state.position, state.velocity, state.effort], axis=1))
        body.command(theta[t])
        state = body.advance(DT)
        cs.append(theta[t])
        ns.append(np.concatenate([state.position, state.velocity], axis=1))
    return np.concatenate(xs), np.concatenate(cs), np.concatenate(ns), theta


@pytest.mark.parametrize(("late", "factor"), [(0.002, 1.0), (0.007, 0.5)])
def test_the_model_for_every_latency_predicts_late_commands_better_than_one_babbled_at_3_ms(late, factor):
    """Measured: at 2 ms 5.3e-4 rad against 6.1e-4 (today's is babbled near there); at 7 ms 5.4e-4 against 2.1e-3."""
    arm = Arm()
    model, info = babble_latency_dynamics(MujocoBody(arm), arm, DT, 0.001, SMALL)
    assert model.latencies == 10 and info["latency_models"] == 10
    today, _ = babble_dynamics(LateBody(MujocoBody(arm), 0.003), arm, DT, SMALL)
    x, c, nxt, _ = _held_out(arm, late, holds=True)
    j = arm.n_joints
    err_late = np.sqrt(np.mean((model.predict(x, c, late)[:, :j] - nxt[:, :j]) ** 2))
    err_today = np.sqrt(np.mean((today.predict(x[:, : 2 * j], c)[:, :j] - nxt[:, :j]) ** 2))
    assert err_late < factor * err_today, (err_late, err_today)
    assert model.index(late) == round(late / 0.001) and model.index(1.0) == 9 and model.index(-1.0) == 0


def test_the_forward_model_jacobian_is_the_derivative_of_its_prediction():
    arm = Arm()
    model, _ = babble_latency_dynamics(MujocoBody(arm), arm, DT, 0.001, SMALL)
    fm = LatencyForwardModel(arm, model)
    with pytest.raises(RuntimeError, match="observe"):
        fm.forward_and_jacobian(np.zeros((1, 3)))
    rng = np.random.default_rng(0)
    fm.observe_joints(rng.normal(size=(2, 3)) * 0.3, rng.normal(size=(2, 3)), rng.normal(size=(2, 3)) * 5)
    fm.expect(0.005)
    m = rng.normal(size=(2, 3)) * 0.5
    pen, jac = fm.forward_and_jacobian(m)
    eps = 1e-6
    for k in range(3):
        d = np.zeros_like(m)
        d[:, k] = eps
        num = (fm.forward_and_jacobian(m + d)[0] - fm.forward_and_jacobian(m - d)[0]) / (2 * eps)
        np.testing.assert_allclose(jac[:, :, k], num, rtol=1e-5, atol=1e-7)
    fm.expect(0.0)
    assert not np.allclose(fm.forward_and_jacobian(m)[0], pen)  # the latency changes the prediction


def test_the_file_keeps_the_model_for_every_latency_and_reads_files_without_it(tmp_path):
    arm = Arm()
    cfg = MujocoBodyConfig(kp=100.0)
    aware = learn_body_dynamics(arm, cfg, DT, 0.003, SMALL, latency_aware=True)
    plain = learn_body_dynamics(arm, cfg, DT, 0.003, SMALL)
    assert aware.latency is not None and plain.latency is None
    np.testing.assert_array_equal(aware.dynamics.w, plain.dynamics.w)  # the one-latency model is unchanged
    back = load_dynamics(save_dynamics(tmp_path / "aware.npz", aware))
    assert back.latency is not None and back.latency.physics_step == cfg.timestep
    np.testing.assert_array_equal(back.latency.w, aware.latency.w)
    assert load_dynamics(save_dynamics(tmp_path / "plain.npz", plain)).latency is None
    with pytest.raises(ValueError, match="no whole number of physics steps"):
        LatencyDynamicsModel(3, 0.01, 0.003, aware.latency.w)
    with pytest.raises(ValueError, match="latency dynamics weights"):
        LatencyDynamicsModel(3, 0.01, 0.001, aware.latency.w[:5])


def test_with_commands_6_ms_late_the_latency_aware_correction_writes_nearer_the_kinematic_writing():
    """In-process (the graph's real time with every command 6 ms late: LateBody), the shipped 20-letter
    models write 6 letters through the MuJoCo arm (kp 100, 10 ms) with one gradient step a step at the
    graph's α_m 30: through the model for every latency (told the latency) nearer the kinematic writing
    than through today's model babbled 3 ms late, and both far nearer than open loop. Measured: 0.367
    against 0.451, open loop 1.102."""
    visual, motor = load_model(ALPHABET_VISUAL_FILE, "visual"), load_model(ALPHABET_MOTOR_FILE, "motor")
    arm, late, cfg = Arm(motor.arm), 0.006, MujocoBodyConfig(kp=100.0)
    w = LetterWriter(visual, motor, arm, DT, labels=np.arange(0, 20, 3)[:6])
    kinematic = w.run(KinematicBody(arm))["pen"]
    learned = learn_body_dynamics(arm, cfg, DT, 0.003, QUICK_BABBLING, latency_aware=True)
    assert learned.latency is not None

    def distance(**kw) -> float:
        pen = w.run(LateBody(MujocoBody(arm, cfg), late), **kw)["pen"]
        return float(np.linalg.norm(pen - kinematic, axis=-1).mean())

    open_loop = distance()
    today = distance(alpha_m=30.0, dynamics=DynamicsForwardModel(arm, learned.dynamics))
    aware = distance(alpha_m=30.0, dynamics=LatencyForwardModel(arm, learned.latency, late))
    print(f"6 ms late: open loop {open_loop:.3f}, today's model {today:.3f}, latency-aware {aware:.3f}")
    assert aware < 0.9 * today < 0.9 * open_loop, (aware, today, open_loop)
