"""The arm in the live view's 3D panel: a real Foxglove WebSocket client beside a running graph
decodes the bridge's ``arm/scene`` channel (foxglove.SceneUpdate, protobuf, with the descriptor the
server advertised, as the Foxglove app does) and the ``joint_states`` channel (CDR, with the
advertised ros2msg schema). Per message, the links end where the forward kinematics of those
joint angles puts the joints and the pen (to 1e-9), the pen is what the arm published on
``arm/pen``, and the trace is the episode's pens so far. The ``arm/transforms`` channel
(foxglove.FrameTransforms), composed canvas → shoulder → elbow → wrist → pen, puts each frame's
origin on the same points."""

from __future__ import annotations

import base64
import json
import time

import numpy as np
import pytest
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from pcaif_graph.liveview import start_bridge
from pcaif_model.arm import Arm, ArmConfig
from pcaif_model.mujoco_body import MujocoBodyConfig, arm_mjcf
from pcaif_ros import topics

from foxglove_client import FoxgloveClient, free_port, protobuf_class
from graph_util import STEP_KEYS, make_models, running_graph

pytestmark = pytest.mark.graph
STEPS = 30
SCENE = "/pcaif/arm/scene"
TF = "/pcaif/arm/transforms"
TOL = 1e-9
LINKS = [(5.0, 4.5, 2.5), (6.5, 3.5, 2.0)]  # the arm's links in each episode: not the bridge's defaults (6, 4, 2)
MJCF_LINKS = (5.5, 3.5, 3.0)  # a user's MJCF file's links (the arm node's link_lengths: the defaults)


def _wait(cond, timeout: float, what) -> None:
    deadline = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < deadline, what()
        time.sleep(0.05)


def _fk_points(theta: np.ndarray, links: tuple[float, ...]) -> np.ndarray:
    """Base, joints and pen (J + 1, 2) of the arm of ``links`` at θ, each joint as the pen of the
    arm cut after it (Arm.pen's code path, not the joint_points the bridge draws with)."""
    cfg = ArmConfig(link_lengths=links)
    pts = [np.asarray(cfg.base)]
    for k in range(1, cfg.n_joints + 1):
        cut = ArmConfig(link_lengths=cfg.link_lengths[:k], base=cfg.base, joint_offsets=cfg.joint_offsets[:k])
        pts.append(Arm(cut).pen(theta[None, :k])[0])
    return np.array(pts)


def test_the_scene_draws_the_arm_where_its_forward_kinematics_puts_it(tmp_path):
    vp, mp = make_models(tmp_path)
    params = {"visual_pcrnn": {"model": str(vp)}, "motor_pcrnn": {"model": str(mp)},
              "aif_controller": {"timeout": 0.5},
              "arm_sim": {"steps": STEPS, "timeout": 2.0, "sigma2": 0.2, "link_lengths": list(LINKS[0])}}
    js_name = topics.resolve(topics.topic("joint_states").name)
    with running_graph(params, tmp_path, listen=STEP_KEYS) as (procs, client):
        url = start_bridge(procs, client, topics.DEFAULT_NAMESPACE, free_port(), prefer_install=False)
        fox = FoxgloveClient(url, {SCENE, TF, js_name, topics.resolve(topics.topic("begin").name)})
        _wait(fox.subscribed.is_set, 15, lambda: f"scene not advertised: {fox.error!r} {fox.channels}")
        time.sleep(0.5)  # the subscription reaches the server before the first episode's messages
        results = [client.run_episode("a", 0, procs)]
        client.set_parameters("arm_sim", {"link_lengths": list(LINKS[1])})  # a change of body between episodes
        results.append(client.run_episode("b", 1, procs))
        assert all(r.ok for r in results), [r.reason for r in results]
        _wait(lambda: min(fox.count(SCENE), fox.count(TF), fox.count(js_name)) >= 2 * STEPS, 15,
              lambda: f"scene {fox.count(SCENE)}, tf {fox.count(TF)}, joint_states {fox.count(js_name)} of {2 * STEPS}")
        procs.check_alive()
        fox.close()
    assert fox.error is None, repr(fox.error)
    by_topic = {c["topic"]: c for c in fox.channels.values()}
    assert by_topic[SCENE]["schemaName"] == "foxglove.SceneUpdate"
    decoders = {}
    for name in (SCENE, TF):
        c = by_topic[name]
        assert (c["encoding"], c["schemaEncoding"]) == ("protobuf", "protobuf"), c
        decoders[name] = protobuf_class(c["schemaName"], base64.b64decode(c["schema"]))  # what it advertised alone
    assert by_topic[TF]["schemaName"] == "foxglove.FrameTransforms"
    scene_cls = decoders[SCENE]
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(by_topic[js_name]["schema"], "sensor_msgs/msg/JointState"))
    states = [store.deserialize_cdr(p, "sensor_msgs/msg/JointState") for p in fox.messages[js_name]]
    theta_at = {s.header.stamp.sec * 10**9 + s.header.stamp.nanosec: np.asarray(s.position) for s in states}
    assert [list(s.name) for s in states[:1]] == [list(topics.JOINT_NAMES)]
    begin_name = topics.resolve(topics.topic("begin").name)
    store.register(get_types_from_msg(by_topic[begin_name]["schema"], "std_msgs/msg/String"))
    begins = [json.loads(store.deserialize_cdr(p, "std_msgs/msg/String").data) for p in fox.messages[begin_name]]
    assert [b["letter"] for b in begins] == ["a", "b"]
    pen_at = {}  # stamp -> (episode, step, pen the arm published)
    for i, (b, r) in enumerate(zip(begins, results)):
        for t in range(STEPS):
            pen_at[b["stamp0_ns"] + t * b["dt_ns"]] = (i, t, r.signals["pen"][t])
    # the arm sends its rest state before each episode (stamped one step before step 0): drawn, not traced
    rest_at = {b["stamp0_ns"] - b["dt_ns"]: i for i, b in enumerate(begins)}
    scenes = [scene_cls.FromString(p) for p in fox.messages[SCENE]]
    assert len(scenes) == 2 * (STEPS + 1)
    moved = 0.0
    for msg in scenes:
        ents = {e.id: e for e in msg.entities}
        assert set(ents) == {"arm", "pen_trace"}
        arm, trace = ents["arm"], ents["pen_trace"]
        stamp = arm.timestamp.seconds * 10**9 + arm.timestamp.nanos
        assert arm.frame_id == trace.frame_id == topics.FRAME_ID
        theta = theta_at[stamp]  # the joint state this scene was drawn from
        if stamp in rest_at:
            links = np.array([[p.x, p.y] for p in arm.lines[0].points])
            np.testing.assert_allclose(links, _fk_points(theta, LINKS[rest_at[stamp]]), rtol=0, atol=TOL)
            assert not any(s == stamp for s in pen_at)  # a rest state is no step of the trace
            continue
        episode, step, pen = pen_at[stamp]
        want = _fk_points(theta, LINKS[episode])
        links = np.array([[p.x, p.y, p.z] for p in arm.lines[0].points])
        np.testing.assert_allclose(links[:, :2], want, rtol=0, atol=TOL)
        assert np.all(links[:, 2] == 0.0)
        joints = np.array([[s.pose.position.x, s.pose.position.y] for s in arm.spheres])
        np.testing.assert_allclose(joints, want, rtol=0, atol=TOL)  # base, joints and (last) the pen
        np.testing.assert_allclose(want[-1], pen, rtol=0, atol=TOL)  # the pen the arm published on arm/pen
        drawn = np.array([[p.x, p.y] for p in trace.lines[0].points])
        r = results[episode]
        np.testing.assert_allclose(drawn, r.signals["pen"][:step + 1], rtol=0, atol=TOL,
                                   err_msg=f"trace of episode {episode} at step {step}")
        moved = max(moved, float(np.abs(theta - theta_at[begins[episode]["stamp0_ns"]]).max()))
    assert moved > 0.1  # the arm moved during the episodes: the postures drawn differ

    # the frames: canvas → shoulder → elbow → wrist → pen, composed, put each frame's origin on its joint
    tfs = [decoders[TF].FromString(p) for p in fox.messages[TF]]
    assert len(tfs) == 2 * (STEPS + 1)
    chain = [(topics.FRAME_ID, "shoulder"), ("shoulder", "elbow"), ("elbow", "wrist"), ("wrist", "pen")]
    for msg in tfs:
        assert [(t.parent_frame_id, t.child_frame_id) for t in msg.transforms] == chain
        stamp = msg.transforms[0].timestamp.seconds * 10**9 + msg.transforms[0].timestamp.nanos
        want = _fk_points(theta_at[stamp], LINKS[rest_at[stamp] if stamp in rest_at else pen_at[stamp][0]])
        origin, angle = np.zeros(2), 0.0
        for k, t in enumerate(msg.transforms):
            assert t.translation.z == 0.0 and t.rotation.x == t.rotation.y == 0.0
            step = np.array([t.translation.x, t.translation.y])
            origin = origin + np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]]) @ step
            angle += 2.0 * np.arctan2(t.rotation.z, t.rotation.w)
            np.testing.assert_allclose(origin, want[k], rtol=0, atol=TOL, err_msg=t.child_frame_id)


def test_the_scene_draws_the_body_of_a_users_mjcf_file(tmp_path):
    """The arm node's body is MuJoCo of a user's MJCF file whose links (MJCF_LINKS) are not its
    ``link_lengths`` (the defaults, as the bridge's): the scene draws the file's arm, so the pen it
    draws is where MuJoCo put the pen (what the arm published on arm/pen)."""
    mjcf = tmp_path / "arm.xml"
    mjcf.write_text(arm_mjcf(Arm(ArmConfig(link_lengths=MJCF_LINKS)), MujocoBodyConfig()))
    vp, mp = make_models(tmp_path)
    params = {"visual_pcrnn": {"model": str(vp)}, "motor_pcrnn": {"model": str(mp)},
              "aif_controller": {"timeout": 0.5},
              "arm_sim": {"steps": STEPS, "timeout": 2.0, "sigma2": 0.2, "body": "mujoco", "mjcf": str(mjcf),
                          "step_period": 0.01}}
    js_name = topics.resolve(topics.topic("joint_states").name)
    with running_graph(params, tmp_path, listen=STEP_KEYS) as (procs, client):
        url = start_bridge(procs, client, topics.DEFAULT_NAMESPACE, free_port(), prefer_install=False)
        fox = FoxgloveClient(url, {SCENE, js_name, topics.resolve(topics.topic("begin").name)})
        _wait(fox.subscribed.is_set, 15, lambda: f"scene not advertised: {fox.error!r} {fox.channels}")
        time.sleep(0.5)  # the subscription reaches the server before the episode's messages
        r = client.run_episode("a", 0, procs)
        assert r.ok, r.reason
        _wait(lambda: min(fox.count(SCENE), fox.count(js_name)) >= STEPS + 1, 15,  # the rest state and each step
              lambda: f"scene {fox.count(SCENE)}, joint_states {fox.count(js_name)} of {STEPS + 1}")
        fox.close()
    assert fox.error is None, repr(fox.error)
    by_topic = {c["topic"]: c for c in fox.channels.values()}
    scene_cls = protobuf_class(by_topic[SCENE]["schemaName"], base64.b64decode(by_topic[SCENE]["schema"]))
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(by_topic[js_name]["schema"], "sensor_msgs/msg/JointState"))
    theta_at = {s.header.stamp.sec * 10**9 + s.header.stamp.nanosec: np.asarray(s.position) for s in
                (store.deserialize_cdr(p, "sensor_msgs/msg/JointState") for p in fox.messages[js_name])}
    begin_name = topics.resolve(topics.topic("begin").name)
    store.register(get_types_from_msg(by_topic[begin_name]["schema"], "std_msgs/msg/String"))
    begin = json.loads(store.deserialize_cdr(fox.messages[begin_name][0], "std_msgs/msg/String").data)
    drawn_steps = 0
    for msg in (scene_cls.FromString(p) for p in fox.messages[SCENE]):
        arm = next(e for e in msg.entities if e.id == "arm")
        stamp = arm.timestamp.seconds * 10**9 + arm.timestamp.nanos
        links = np.array([[p.x, p.y] for p in arm.lines[0].points])
        np.testing.assert_allclose(links, _fk_points(theta_at[stamp], MJCF_LINKS), rtol=0, atol=TOL)
        step = (stamp - begin["stamp0_ns"]) // begin["dt_ns"]
        if step >= 0:  # not the rest state: the pen drawn is MuJoCo's pen of that step
            np.testing.assert_allclose(links[-1], r.signals["pen"][step], rtol=0, atol=1e-9)
            drawn_steps += 1
    assert drawn_steps == STEPS
