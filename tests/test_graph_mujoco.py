"""The arm node driving the MuJoCo body in lockstep: the graph's episodes equal the in-process
EpisodeRunner's with the same ArmSimulator(body=MujocoBody(...), step_period=...), signal for
signal, and the node refuses at start (exit 2) a bad MJCF file, a body of another number of joints
and a step period that is no whole number of physics steps, naming the file or both values."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from pcaif_model.arm import Arm
from pcaif_model.mujoco_body import MujocoBodyConfig, arm_mjcf

from graph_util import (
    assert_graph_equals_core,
    domain_id,
    graph_signal,
    make_models,
    reference,
    running_graph,
)

pytestmark = pytest.mark.graph
PY = sys.executable


def _user_file(tmp_path) -> str:
    """The generated model with renamed joints, as a user's file (the node takes its hinge joints in order)."""
    path = tmp_path / "user_arm.xml"
    text = arm_mjcf(Arm(), MujocoBodyConfig(timestep=0.002))
    path.write_text(text.replace('name="shoulder"', 'name="j1"').replace('name="elbow"', 'name="j2"'))
    return str(path)


CASES = {
    # the generated model, 10 ms a step (10 physics steps of 1 ms), kp 100 (kv default), perturbed
    "generated": dict(arm={"steps": 30, "body": "mujoco", "step_period": 0.01, "kp": 100.0, "sigma2": 0.3, "t0": 5,
                           "seed": 2}, controller={"alpha_m": 1 / 24}),
    # a user's MJCF file, soft servos with their own damping, 2 ms physics, 20 ms a step
    "user_file": dict(arm={"steps": 25, "body": "mujoco", "step_period": 0.02, "kp": 20.0, "kv": 1.5,
                           "physics_step": 0.002}, controller={"alpha_m": 0.03}),
}


@pytest.mark.parametrize("case", list(CASES))
def test_graph_matches_the_core_with_the_mujoco_body(case, tmp_path):
    cfg = CASES[case]
    vp, mp = make_models(tmp_path, n_hidden=30, seed=5)
    arm = dict(cfg["arm"])
    if case == "user_file":
        arm["mjcf"] = _user_file(tmp_path)
    slack = {"timeout": 10.0}
    params = {"visual_pcrnn": {"model": str(vp), "mode": "predict", **slack},
              "motor_pcrnn": {"model": str(mp), "alpha_h": 1e-3, **slack},
              "aif_controller": {**cfg["controller"], "timeout": 8.0}, "arm_sim": {**arm, **slack}}
    letters, steps = ["a", "b", "c"], arm["steps"]
    with running_graph(params, tmp_path) as (procs, client):
        results = [client.run_episode(letter, i, procs, timeout=60) for i, letter in enumerate(letters)]
    ref = reference(params, letters, steps)
    worst, lag = assert_graph_equals_core(results, ref, steps, tol=1e-12, what=f"{case}: "), []
    kinematic = Arm()
    for r in results:
        # the body is the MuJoCo arm, not the kinematics: the pen lags what m* asks for
        asked = kinematic.pen(kinematic.joint_map.to_theta(graph_signal(r, "m_star")))
        lag.append(float(np.mean(np.linalg.norm(graph_signal(r, "pen") - asked, axis=1))))
    assert min(lag) > 0.01, lag
    print(f"{case}: max |graph − core| = {worst:.3e}; mean pen lag behind f(θ(m*)) per episode {lag}")


def _refused(args, tmp_path) -> str:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id()), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    p = subprocess.run([PY, "-m", "arm_sim_node.arm_sim_node", "--ros-args", *args], env=env, capture_output=True,
                       text=True, timeout=60)
    text = p.stdout + p.stderr
    assert p.returncode == 2, text
    assert "refusing to start" in text and "Traceback" not in text, text
    return text


def test_the_default_step_period_is_refused_for_the_mujoco_body_naming_both_values(tmp_path):
    text = _refused(["-p", "body:=mujoco"], tmp_path)  # step_period 1/60 s, physics_step 1 ms
    assert "step_period/physics_step" in text and "0.016666" in text and "0.001 s" in text, text
    text = _refused(["-p", "body:=mujoco", "-p", "step_period:=0.01", "-p", "physics_step:=0.003"], tmp_path)
    assert "step_period = 0.01 s" in text and "physics_step = 0.003 s" in text, text


def test_bad_mjcf_files_are_refused_at_start_naming_the_file_and_what_is_missing(tmp_path):
    good = arm_mjcf(Arm(), MujocoBodyConfig())
    cases = {
        "broken.xml": ("<mujoco><worldbody><body></mujoco>", "does not parse"),
        "no_pen.xml": (good.replace('<site name="pen"', '<site name="tip"'), "no site named 'pen'"),
        "two_joints.xml": (good.replace('name="elbow" type="hinge"', 'name="elbow" type="slide"'),
                           "has 2 hinge joints, the motor model 3"),
    }
    for name, (text, reason) in cases.items():
        path = tmp_path / name
        path.write_text(text)
        out = _refused(["-p", "body:=mujoco", "-p", "step_period:=0.01", "-p", f"mjcf:={path}"], tmp_path)
        assert f"mjcf: MJCF file {path}" in out and reason in out, (name, out)
    out = _refused(["-p", "body:=mujoco", "-p", "step_period:=0.01", "-p", f"mjcf:={tmp_path / 'absent.xml'}"],
                   tmp_path)
    assert "absent.xml: no such file" in out, out


def test_ros2_control_topics_carry_the_joint_states_and_the_commands_of_each_step(tmp_path):
    """joint_states: the body at rest at the begin, then its joints (names, position = arm/joint_states,
    velocity, effort) stamped with the step's stamp; forward_position_controller/commands: θ(m*ₜ) of the joint map, one per step."""
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from pcaif_ros.qos import STEP_QOS

    vp, mp = make_models(tmp_path, n_hidden=30, seed=5)
    steps, slack = 20, {"timeout": 10.0}
    params = {"visual_pcrnn": {"model": str(vp), **slack}, "motor_pcrnn": {"model": str(mp), **slack},
              "aif_controller": {"timeout": 8.0},
              "arm_sim": {"steps": steps, "body": "mujoco", "step_period": 0.01, "kp": 100.0, **slack}}
    states: list = []
    commands: list = []
    with running_graph(params, tmp_path) as (procs, client):
        client.node.create_subscription(JointState, "joint_states", states.append, STEP_QOS)
        client.node.create_subscription(Float64MultiArray, "forward_position_controller/commands",
                                        lambda m: commands.append(list(m.data)), STEP_QOS)
        r = client.run_episode("a", 0, procs, timeout=60)
        client.spin_for(0.5)  # the last step's messages
    assert r.ok and r.steps == steps, r.reason
    assert len(states) == steps + 1 and len(commands) == steps, (len(states), len(commands))
    begin_stamps = [s.header.stamp.sec * 10**9 + s.header.stamp.nanosec for s in states]
    # the body at rest, one step period before step 0, then one per step, the step's stamp (dt = 10 ms)
    assert np.all(np.diff(begin_stamps) == 10_000_000)
    assert all(list(s.name) == ["shoulder", "elbow", "wrist"] for s in states)
    rest, states = states[0], states[1:]
    np.testing.assert_array_equal(rest.position, Arm().joint_map.offsets)
    assert not np.any(rest.velocity)
    pos = np.array([s.position for s in states])
    np.testing.assert_array_equal(pos, graph_signal(r, "joints"))
    vel, eff = np.array([s.velocity for s in states]), np.array([s.effort for s in states])
    assert vel.shape == eff.shape == (steps, 3) and np.abs(vel).max() > 0.1 and np.abs(eff).max() > 0.1
    np.testing.assert_array_equal(np.array(commands), Arm().joint_map.to_theta(graph_signal(r, "m_star")))
