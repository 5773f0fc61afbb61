"""An external body in place of arm_sim_node: a process that speaks only ros2_control's topics
(joint_states out, forward_position_controller/commands in) plus the episode protocol
(tests/external_body.py) is driven through episodes by the visual, motor and controller nodes;
bad commands are rejected, counted and the body holds its last set-point. The commands are the
core's (EpisodeRunner with the same body), also with the controller's correction through the
body's learned dynamics, which starts each step from the body's joint_states (the external body's
rest state at each begin, then its state after each step)."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from pcaif_model.arm import Arm
from pcaif_model.babbling import BabblingConfig
from pcaif_model.body_dynamics import DynamicsConfig
from pcaif_model.dynamics_file import learn_body_dynamics, save_dynamics
from pcaif_model.mujoco_config import MujocoBodyConfig

from graph_util import domain_id, make_models, reference

pytestmark = pytest.mark.graph
HERE = Path(__file__).resolve().parent
NODES = ("visual_pcrnn", "motor_pcrnn", "aif_controller")


def _wait(client, what, cond, seconds=60.0):
    deadline = time.monotonic() + seconds
    while not cond():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        client.spin_for(0.05)


def _ended(client, first):
    from pcaif_ros.status import StatusEvent

    return {e.node: e for e in client.events[first:] if e.event in (StatusEvent.DONE, StatusEvent.SUMMARY)}


@pytest.mark.parametrize("body, forward_model", [("kinematic", "analytic"), ("mujoco", "analytic"), ("mujoco", "dynamics")])
def test_an_external_body_on_ros2_control_topics_is_driven_through_episodes(body, forward_model, tmp_path):
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray, String

    from pcaif_graph.client import GraphClient
    from pcaif_graph.processes import GraphProcesses
    from pcaif_ros.episodes import StartRequest
    from pcaif_ros.qos import STEP_QOS
    from pcaif_ros.status import StatusEvent

    vp, mp = make_models(tmp_path, n_hidden=30, seed=5)
    steps, slack = 20, {"timeout": 10.0}
    controller: dict = {"timeout": 8.0}
    if forward_model == "dynamics":  # the external body's MuJoCo arm (kp 100, 1 ms physics), babbled at its step period
        dyn = learn_body_dynamics(Arm(), MujocoBodyConfig(kp=100.0), 0.01,
                                  config=DynamicsConfig(babbling=BabblingConfig(steps=600, batch=4, seed=0)))
        controller |= {"forward_model": "dynamics", "forward_model_file": str(save_dynamics(tmp_path / "dyn.npz", dyn)),
                       "alpha_m": 1.0, "iterations": 5}
    params = {"visual_pcrnn": {"model": str(vp), **slack}, "motor_pcrnn": {"model": str(mp), **slack},
              "aif_controller": controller}
    dom = domain_id()
    procs = GraphProcesses(params, log_dir=tmp_path / "logs", prefer_install=False, domain_id=dom, nodes=NODES)
    procs.start()
    client = None
    log = tmp_path / "external_body.log"
    env = dict(os.environ, ROS_DOMAIN_ID=str(dom), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    with open(log, "wb") as out:
        ext = subprocess.Popen([sys.executable, str(HERE / "external_body.py"), "--run-id", procs.run_id, "--body",
                                body, "--step-period", "0.01", "--readers", "4", "--ros-args", "-r", "__ns:=/pcaif"], env=env,
                               stdout=out, stderr=subprocess.STDOUT)
    try:
        client = GraphClient(listen=(), domain_id=dom, run_id=procs.run_id)
        client.wait_for_graph(procs, 60.0, nodes=NODES)  # the three nodes, and the body reads episode/start
        _wait(client, "the external body", lambda: "ready" in log.read_text() or ext.poll() is not None)
        assert "external body ready" in log.read_text(), log.read_text()
        states: list = []
        m_star: list = []
        client.node.create_subscription(JointState, "joint_states", states.append, STEP_QOS)
        client.node.create_subscription(JointState, "motor/target", m_star.append, STEP_QOS)
        bad = client.node.create_publisher(Float64MultiArray, "forward_position_controller/commands", STEP_QOS)
        _wait(client, "the injector's match", lambda: bad.get_subscription_count() >= 1)
        for values in ([0.1, 0.2], [0.1, float("nan"), 0.3], [float("inf"), 0.0, 0.0]):
            bad.publish(Float64MultiArray(data=values))
        rejected = lambda: [e for e in client.events if e.node == "external_body"  # noqa: E731
                            and e.event is StatusEvent.REJECTED]
        _wait(client, "3 rejections", lambda: len(rejected()) == 3)
        assert "2 values for a body of 3 joints" in rejected()[0]["reason"]
        assert "non-finite" in rejected()[1]["reason"] and "non-finite" in rejected()[2]["reason"]
        for episode, letter in enumerate("ab"):
            first = len(client.events)
            client.pub_start.publish(String(data=StartRequest(letter, episode, procs.run_id, steps).to_text()))
            _wait(client, f"episode {episode}", lambda f=first: {"external_body", *NODES} <= set(_ended(client, f)))
            ended = _ended(client, first)["external_body"]
            assert ended["steps"] == steps and ended["rejected"] == 3, ended
        client.spin_for(0.3)
    finally:
        ext.terminate()
        ext.wait(30)
        if client is not None:
            client.close()
        procs.exit_codes = procs.stop()
    assert len(states) == 2 * (steps + 1) and len(m_star) == 2 * steps, (len(states), len(m_star))
    stamp_of = lambda msg: msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec  # noqa: E731
    commanded = {stamp_of(m) for m in m_star}
    rest = [s for s in states if stamp_of(s) not in commanded]  # the body at rest, sent with each begin
    states = [s for s in states if stamp_of(s) in commanded]
    assert len(rest) == 2 and all(np.array_equal(r.position, Arm().joint_map.to_theta(np.zeros((1, 3)))[0]) for r in rest)
    # the commands are the core's, with the same body in EpisodeRunner
    ref = reference({**params, "arm_sim": {"body": body, "step_period": 0.01, "kp": 100.0, "sigma2": 0.0}}, "ab", steps)
    sent = np.array([m.position for m in m_star]).reshape(2, steps, 3)
    assert max(float(np.abs(sent[i] - ref[i]["m_star"]).max()) for i in range(2)) == 0.0
    pos = np.array([s.position for s in states])
    asked = Arm().joint_map.to_theta(np.array([m.position for m in m_star]))
    lag = float(np.max(np.abs(pos - asked)))
    if body == "kinematic":  # it executes the command θ(m*) at once: the controller's command, unchanged
        assert lag == 0.0
    else:  # the MuJoCo arm lags behind its set-points, and it moves
        assert lag > 1e-3 and np.abs(np.array([s.velocity for s in states])).max() > 0.1
    stamps = np.array([s.header.stamp.sec * 10**9 + s.header.stamp.nanosec for s in states])
    mstamps = np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in m_star])
    np.testing.assert_array_equal(stamps, mstamps)  # joint_states carry the step's stamp
