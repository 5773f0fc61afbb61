"""The arm's posture in a recorded graph bag: `pcaif graph run --bag` records ros2_control's two
topics (``joint_states`` and ``forward_position_controller/commands``, one message per step), and
`pcaif bag plot --postures N` draws the links at N instants of each episode from the recorded joint
states; the numbers it drew (written beside the PNG) are the forward kinematics of the bag's joint
states, their pen tips the bag's ``arm/pen``. Bad options and a bag without joint states: clear
errors, nothing written."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest
from matplotlib.image import imread

from pcaif_bag.bagio import Bag, episodes
from pcaif_model.arm import Arm, ArmConfig
from pcaif_ros import topics

from bag_support import PY, ROOT, cleanup, pcaif, ros_env

pytestmark = pytest.mark.graph
LETTERS = "a,c"
INSTANTS = 5


@pytest.fixture(autouse=True)
def _end_processes():
    yield
    cleanup()


@pytest.fixture(scope="module")
def graph_bag(tmp_path_factory):
    d = tmp_path_factory.mktemp("posture")
    r = subprocess.run([PY, "-m", "pcaif_apps.cli", "graph", "run", "--letters", LETTERS, "--bag", str(d / "run"),
                        "--metrics", str(d / "metrics.json"), "--log-dir", str(d / "log"), "--set", "arm_sim.sigma2=0.2"],
                       env=ros_env(), capture_output=True, text=True, timeout=180, cwd=ROOT)
    assert r.returncode == 0, r.stdout + r.stderr
    return {"bag": d / "run", "metrics": json.loads((d / "metrics.json").read_text())}


def _stamp(msg) -> int:
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


def _read(bag_dir):
    """Per episode of the bag, read here with rosbags alone: the joint states, pens and commands."""
    with Bag(bag_dir) as bag:
        eps = episodes(bag)
        names = {k: topics.resolve(topics.topic(k).name) for k in ("joint_states", "pen", "commands")}
        got = {k: [bag.deserialize(m) for m in bag.messages([n])] for k, n in names.items()}
    out = []
    for i, e in enumerate(eps):
        stamps = [e["stamp0"] + t * e["dt_ns"] for t in range(e["steps"])]
        js = {_stamp(m): m for m in got["joint_states"]}
        pen = {_stamp(m): np.array([m.point.x, m.point.y]) for m in got["pen"]}
        out.append({"letter": e["letter"], "names": [list(js[s].name) for s in stamps],
                    "theta": np.array([js[s].position for s in stamps]), "pen": np.array([pen[s] for s in stamps]),
                    "commands": np.array([m.data for m in got["commands"][i * e["steps"]:(i + 1) * e["steps"]]]),
                    "rest_and_steps": [e["stamp0"] - e["dt_ns"], *stamps]})
    # every joint state is an episode's rest state (stamped one step before its first) or one of its steps
    assert sorted(_stamp(m) for m in got["joint_states"]) == sorted(s for e in out for s in e["rest_and_steps"])
    return out


def test_bags_record_joint_states_and_commands_and_the_postures_drawn_are_the_arms(graph_bag, tmp_path):
    recorded = _read(graph_bag["bag"])
    assert [e["letter"] for e in recorded] == LETTERS.split(",")
    assert sum(len(e["commands"]) for e in recorded) == graph_bag["metrics"]["steps"]  # every step's command
    for e in recorded:  # one joint state (besides the rest state) and one command per step; the kinematic body executes the set-point
        assert e["theta"].shape == e["commands"].shape == (len(e["pen"]), 3)
        assert all(n == list(topics.JOINT_NAMES) for n in e["names"])
        np.testing.assert_array_equal(e["theta"], e["commands"])
    fig = tmp_path / "fig" / "postures.png"
    r = pcaif("bag", "plot", graph_bag["bag"], "--out", fig, "--postures", INSTANTS)
    assert r.returncode == 0, r.stdout + r.stderr
    image = imread(fig)
    assert image.ndim == 3 and image.shape[0] > 300 and image.shape[1] > 600 and image.std() > 0.01
    drawn = json.loads(fig.with_suffix(".json").read_text())
    assert drawn["arm"]["link_lengths"] == list(ArmConfig().link_lengths) and drawn["instants"] == INSTANTS
    arm = Arm(ArmConfig())
    assert [d["letter"] for d in drawn["episodes"]] == LETTERS.split(",")
    for d, e in zip(drawn["episodes"], recorded):
        idx = np.array(d["steps"])
        assert len(idx) == INSTANTS and idx[0] == 0 and idx[-1] == len(e["pen"]) - 1 and np.all(np.diff(idx) > 0)
        points = np.array(d["joint_points"])
        assert points.shape == (INSTANTS, 4, 2)
        # the pen tips drawn are the pens the bag holds at those steps
        np.testing.assert_allclose(np.array(d["pen_tips"]), e["pen"][idx], rtol=0, atol=1e-9)
        np.testing.assert_allclose(points[:, -1], e["pen"][idx], rtol=0, atol=1e-9)
        # and every joint is where the arm cut after it puts its pen at the bag's joint angles
        for k in range(1, 4):
            cut = Arm(ArmConfig(link_lengths=arm.config.link_lengths[:k], joint_offsets=arm.config.joint_offsets[:k]))
            np.testing.assert_allclose(points[:, k], cut.pen(e["theta"][idx, :k]), rtol=0, atol=1e-9)
        np.testing.assert_array_equal(points[:, 0], np.broadcast_to(arm.config.base, (INSTANTS, 2)))
        assert np.ptp(points[:, -1], axis=0).max() > 0.5  # the postures differ: the arm moved


def _fails_clearly(r, *needles):
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    assert "Traceback" not in r.stderr, r.stderr
    for n in needles:
        assert str(n) in r.stderr, (n, r.stderr)


def test_bad_posture_options_and_a_bag_without_joint_states_are_clear_errors(graph_bag, tmp_path, data_path):
    out = tmp_path / "x.png"
    _fails_clearly(pcaif("bag", "plot", graph_bag["bag"], "--out", out, "--postures", "0"), "--postures must be ≥ 1")
    _fails_clearly(pcaif("bag", "plot", graph_bag["bag"], "--out", out, "--postures", "3", "--link-lengths", "6", "4"),
                   "have 3 joints", "2 links")
    _fails_clearly(pcaif("bag", "plot", graph_bag["bag"], "--out", out, "--postures", "3", "--link-lengths", "6", "-4",
                         "2"), "link lengths must be > 0")
    demo = tmp_path / "demo"
    r = pcaif("bag", "from-dataset", "--letters", "a", "--per-letter", "1", "--out", demo, "--data", data_path)
    assert r.returncode == 0, r.stderr
    _fails_clearly(pcaif("bag", "plot", demo, "--out", out, "--postures", "3"), str(demo), "joint_states")
    assert not out.exists() and not out.with_suffix(".json").exists()


def test_joint_states_named_in_another_order_are_drawn_in_the_arms_order(graph_bag, tmp_path):
    """The same run rewritten with each joint state's joints listed wrist, shoulder, elbow (names
    and values alike, as another body might publish them): the same postures are drawn."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    js_name = topics.resolve(topics.topic("joint_states").name)
    keep = {js_name} | {topics.resolve(topics.topic(k).name) for k in ("pen", "begin")}
    perm = [2, 0, 1]
    shuffled = tmp_path / "shuffled"
    with Bag(graph_bag["bag"]) as bag, Writer(shuffled, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {}
        for m in bag.messages(sorted(keep)):
            if m.topic not in conns:
                conns[m.topic] = w.add_connection(m.topic, m.msgtype, typestore=store)
            data = m.data
            if m.topic == js_name:
                msg = store.deserialize_cdr(data, m.msgtype)
                msg.name = [msg.name[i] for i in perm]
                msg.position = np.asarray(msg.position)[perm]
                data = store.serialize_cdr(msg, m.msgtype)
            w.write(conns[m.topic], m.timestamp, data)
    with Bag(shuffled) as bag:
        first = bag.deserialize(next(iter(bag.messages([js_name]))))
        assert list(first.name) == ["wrist", "shoulder", "elbow"]
    figs = {}
    for name, path in (("recorded", graph_bag["bag"]), ("shuffled", shuffled)):
        r = pcaif("bag", "plot", path, "--out", tmp_path / f"{name}.png", "--postures", INSTANTS)
        assert r.returncode == 0, r.stdout + r.stderr
        figs[name] = json.loads((tmp_path / f"{name}.json").read_text())["episodes"]
    for a, b in zip(figs["recorded"], figs["shuffled"]):
        assert a["joint_points"] == b["joint_points"] and a["steps"] == b["steps"]
