"""Bags of the real graph: `pcaif graph run --bag` records every graph topic with nothing lost,
and replaying the recorded oᵛ stream (and the episode starts) into the motor side of the graph
(motor node, controller, arm; visual node absent) reproduces the recorded m, m*, oᵐ and pen
trajectory to 1e-9."""

from __future__ import annotations

import json
import subprocess
import time
from collections import Counter

import numpy as np
import pytest
import yaml

from bag_support import (
    PY,
    ROOT,
    cleanup,
    pcaif,
    play_into_graph,
    ros_env,
    start_recorder,
    stop,
    writers_matched_one_more,
)

pytestmark = pytest.mark.graph


@pytest.fixture(autouse=True)
def _end_processes():
    yield
    cleanup()

LETTERS = "a,c,b"
# perturbation on (seeded per episode) and online motor learning: the replay must reproduce both
SETTINGS = ["--set", "arm_sim.sigma2=0.2", "--learn", "motor"]


@pytest.fixture(scope="module")
def graph_bag(tmp_path_factory):
    d = tmp_path_factory.mktemp("graph")
    env = ros_env()
    bag = d / "run"
    r = subprocess.run([PY, "-m", "pcaif_apps.cli", "graph", "run", "--letters", LETTERS, "--bag", str(bag),
                        "--metrics", str(d / "metrics.json"), "--log-dir", str(d / "log"), *SETTINGS],
                       env=env, capture_output=True, text=True, timeout=180, cwd=ROOT)
    assert r.returncode == 0, r.stdout + r.stderr
    metrics = json.loads((d / "metrics.json").read_text())
    return {"bag": bag, "metrics": metrics, "params": d / "log" / "params.yaml", "dir": d,
            "recorder_log": (d / "log" / "pcaif_recorder.log").read_text()}


class _BeginsCut:
    """A bag whose last ``cut`` episode/begin messages are missing."""

    def __init__(self, bag, cut: int) -> None:
        self._bag, self._cut = bag, cut

    def __getattr__(self, name):
        return getattr(self._bag, name)

    def messages(self, names=None):
        got = list(self._bag.messages(names))
        begins = [i for i, m in enumerate(got) if m.topic.endswith("/episode/begin")]
        drop = set(begins[len(begins) - self._cut:])
        return [m for i, m in enumerate(got) if i not in drop]


def test_graph_bag_has_every_topic_with_nothing_lost(graph_bag):
    from pcaif_bag.bagio import Bag, episodes
    from pcaif_bag.inspection import episode_series
    from pcaif_bag.recorded_episodes import recorded_episodes, stamp_of
    from pcaif_ros import topics

    m = graph_bag["metrics"]
    n_ep, steps = m["episodes"], m["steps"]
    assert m["episodes_ok"] == n_ep == 3 and m["lost_messages"] == 0
    with Bag(graph_bag["bag"]) as bag:
        counts = bag.verify()  # every message read back and deserialised
        expected = dict(topics.graph_topics())
        assert bag.topics == expected  # every graph topic, with its type
        eps = episodes(bag)
        assert [e["letter"] for e in eps] == LETTERS.split(",")
        for t in topics.TOPICS:
            if t.key == "teacher":
                continue
            name = topics.resolve(t.name)
            qos = bag.offered_qos(name)  # what the graph's publishers offered: reliable, volatile
            assert qos and all(q.reliability.name == "RELIABLE" and q.durability.name == "VOLATILE" for q in qos), name
            if t.per_step:
                # one message per step of every episode, each stamp exactly once
                assert counts[name] == steps, (name, counts[name])
                if not t.stamped:  # ros2_control's commands: no header, one per step
                    continue
                stamps = [bag.deserialize(x).header.stamp for x in bag.messages([name])]
                got = sorted(s.sec * 10**9 + s.nanosec for s in stamps)
                want = sorted(e["stamp0"] + k * e["dt_ns"] for e in eps for k in range(e["steps"]))
                assert got == want, name
            elif t.key in ("start", "begin"):
                assert counts[name] == n_ep
        status = [json.loads(bag.deserialize(x).data) for x in bag.messages([topics.resolve("episode/status")])]
        for e in eps:
            done = {s["node"] for s in status if s.get("event") == "done" and s.get("episode") == e["episode"]}
            assert done == {"arm_sim", "visual_pcrnn", "motor_pcrnn"}
        # what the runner measured is what the bag holds: tracking error from the recorded ‖e‖²
        series = episode_series(bag, ["error_sq"])
        for e, pe in zip(series, m["per_episode"]):
            assert float(np.mean(np.sqrt(e["error_sq"][:, 0]))) == pytest.approx(pe["tracking_error"], abs=1e-12)
        # what a lockstep replay plays: the episodes the arm announced, each step's stamps within its span
        start, prediction = topics.resolve("episode/start"), topics.resolve("visual/prediction")
        warned: list[str] = []
        replayed = recorded_episodes(bag, start, {prediction}, None, warned.append)
        assert not warned and [e.label.split()[0] for e in replayed] == LETTERS.split(",")
        for e, ep in zip(replayed, eps):
            assert [stamp_of(s[0].data) for s in e.steps] == [ep["stamp0"] + k * ep["dt_ns"] for k in range(ep["steps"])]
        # a bag with one begin fewer than its starts: the first ones are paired, and that is said
        short = recorded_episodes(_BeginsCut(bag, 1), start, {prediction}, None, warned.append)
        assert len(short) == 2 and [e.label for e in short] == [e.label for e in replayed[:2]]
        assert warned == [f"{bag.path}: 3 episode starts but 2 begins: replaying the first 2"]
    assert "NOT written" not in graph_bag["recorder_log"]
    written = int(graph_bag["recorder_log"].rsplit("messages written of", 1)[1].split()[0])
    assert written == sum(counts.values())


def test_replayed_visual_stream_drives_the_motor_side_to_1e_9(graph_bag, tmp_path):
    from pcaif_bag.bagio import Bag
    from pcaif_bag.inspection import episode_series
    from pcaif_graph.client import GraphClient
    from pcaif_graph.processes import GraphProcesses
    from pcaif_ros import topics
    from pcaif_ros.status import StatusEvent

    ENDS = (StatusEvent.DONE, StatusEvent.SUMMARY)

    doc = yaml.safe_load(graph_bag["params"].read_text())
    params = {k.rsplit("/", 1)[-1]: v["ros__parameters"] for k, v in doc.items()}  # the run's own parameters
    env = ros_env()
    dom = int(env["ROS_DOMAIN_ID"])
    side = ["motor_pcrnn", "aif_controller", "arm_sim"]
    procs = GraphProcesses({n: params[n] for n in side}, log_dir=tmp_path / "logs", nodes=side, domain_id=dom,
                           env=env, run_id="")  # no run id: driven by the bag player's starts
    replay = tmp_path / "replay"
    keys = ("m", "m_star", "o_m", "pen", "eps_m", "c_m", "joints", "p", "error_sq", "goal")
    names = [topics.resolve(topics.topic(k).name) for k in keys] + [topics.resolve("episode/begin")]
    rec = None
    client = None
    try:
        procs.start()
        client = GraphClient(listen=(), domain_id=dom, name="bag_test_client")
        client.wait_for_graph(procs, 60.0, nodes=tuple(side))
        before = client.endpoint_reports(tuple(side))
        rec = start_recorder(env, replay, "topics:=[" + ",".join(f"'{n}'" for n in names) + "]")

        def recorder_ready():
            return all(any(i.node_name == "pcaif_bag_recorder" for i in client.node.get_subscriptions_info_by_topic(n))
                       for n in names) and writers_matched_one_more(client, before, names)

        client.spin_for(0.1)
        deadline = time.monotonic() + 30
        while not recorder_ready():
            assert time.monotonic() < deadline, "the recorder did not subscribe"
            client.spin_for(0.05)
        client.spin_for(0.3)
        r = pcaif("bag", "play", graph_bag["bag"], "--lockstep", "--topics", "episode/start", "visual/prediction",
                  "--wait-subscribers", "30", "--json", env=env, timeout=120)
        assert r.returncode == 0, r.stdout + r.stderr
        published = json.loads(r.stdout)["published"]
        assert published == {"/pcaif/episode/start": 3, "/pcaif/visual/prediction": graph_bag["metrics"]["steps"]}
        # each node reports an episode's end after its last step's messages (the controller: its summary): the recorder is stopped when
        # all three have reported the three (it drains what has reached it on SIGINT)
        deadline = time.monotonic() + 60
        while (done := Counter(e.node for e in client.events if e["event"] in ENDS)) \
                != dict.fromkeys(side, 3):
            assert time.monotonic() < deadline, f"episodes done: {dict(done)}"
            client.spin_for(0.05)
        client.spin_for(0.2)
        code, _, err = stop(rec)
        rec = None
        assert code == 0, err
    finally:
        if rec is not None:
            stop(rec)
        if client is not None:
            client.close()
        procs.stop()
    with Bag(graph_bag["bag"]) as a, Bag(replay) as b:
        orig, again = episode_series(a, keys), episode_series(b, keys)
    assert [e["letter"] for e in again] == [e["letter"] for e in orig] == LETTERS.split(",")
    worst = {}
    for eo, er in zip(orig, again):
        for k in keys:
            assert eo[k].shape == er[k].shape == (graph_bag["metrics"]["per_episode"][0]["steps"], eo[k].shape[1]), k
            worst[k] = max(worst.get(k, 0.0), float(np.max(np.abs(eo[k] - er[k]))))
    print("replay max |difference| per signal:", worst)
    assert max(worst[k] for k in ("m", "m_star", "o_m", "pen")) <= 1e-9, worst
    assert all(v <= 1e-9 for v in worst.values()), worst


def _free_run_error(model, trajs) -> float:
    """Mean distance between the free-running prediction of ``model`` (causes = the letter) and
    the demonstrations [(label, (T, 2))]."""
    from pcaif_model.episode import PCRNNUnit

    errs = []
    for label, traj in trajs:
        unit = PCRNNUnit(model)
        unit.reset(model.one_hot([label]))
        for t in range(len(traj)):
            x = unit.predict()[0]
            unit.correct(None)
            errs.append(np.linalg.norm(x - traj[t]))
    return float(np.mean(errs))


def _learn_in_process(model, trajs):
    """What the visual node does with the demonstrations, in-process: target = the demonstration,
    the local rules applied once per episode (λ_out 0.1, λ_r 3: the node's defaults)."""
    from pcaif_model.episode import PCRNNUnit
    from pcaif_model.learning import LearningRates, LocalLearner

    unit = PCRNNUnit(model, learner=LocalLearner(model, LearningRates.uniform(0.1, 3.0), "episode"))
    for label, traj in trajs:
        unit.reset(model.one_hot([label]))
        for t in range(len(traj)):
            unit.predict()
            unit.correct(traj[t][None, :])
        unit.end_episode()
    return model


def test_demonstration_bag_trains_the_visual_node_in_the_graph(tmp_path, data_path):
    """from-dataset → play --lockstep into the four-node graph whose visual node learns from
    visual/teacher (per-episode schedule): the model it saves is the one in-process learning from
    the same demonstrations gives (to 1e-9), and it predicts the letters better than before."""
    from pcaif_bag.dataset import dataset_trajectories
    from pcaif_graph.client import GraphClient
    from pcaif_graph.processes import GraphProcesses
    from pcaif_model.models import ModelFile, load_model, save_model
    from pcaif_model.paths import default_model
    from pcaif_model.pcrnn import PCRNN
    from pcaif_model.pcrnn_parameters import PCRNNConfig

    letters = ("a", "b", "c")
    start = tmp_path / "visual_random.npz"
    save_model(start, ModelFile(model=PCRNN.random(PCRNNConfig(n_hidden=40, n_causes=3, n_out=2), 3), kind="visual",
                                letters=letters))
    learned = tmp_path / "visual_learned.npz"
    demo = tmp_path / "demo"
    r = pcaif("bag", "from-dataset", "--letters", "a,b,c", "--per-letter", "3", "--out", demo, "--data", data_path)
    assert r.returncode == 0, r.stderr
    env = ros_env()
    dom = int(env["ROS_DOMAIN_ID"])
    params = {
        "visual_pcrnn": {"model": str(start), "mode": "learn", "schedule": "episode", "target_source": "teacher",
                         "save_model": str(learned)},
        "motor_pcrnn": {"model": str(default_model("motor"))},
        "aif_controller": {}, "arm_sim": {},
    }
    procs = GraphProcesses(params, log_dir=tmp_path / "logs", domain_id=dom, env=env, run_id="")  # bag-driven
    client = None
    try:
        procs.start()
        client = GraphClient(listen=(), domain_id=dom, name="bag_test_client")
        client.wait_for_graph(procs, 60.0)
        r = play_into_graph(client, procs, demo, env, lambda n: n.count_publishers("/pcaif/visual/prediction") >= 1
                            and n.count_subscribers("/pcaif/visual/teacher") >= 1
                            and n.count_subscribers("/pcaif/episode/begin") >= 3)
        client = None
        assert json.loads(r.stdout)["published"] == {"/pcaif/episode/start": 9, "/pcaif/visual/teacher": 540}
    finally:
        if client is not None:
            client.close()
        codes = procs.stop()
    assert codes["visual_pcrnn"] in (0, -2), procs.log_tail("visual_pcrnn")
    trajs = [(letters.index(c), t) for c, t in dataset_trajectories(letters, data_path, per_letter=3)]
    graph_model = load_model(learned).model
    ref = _learn_in_process(load_model(start).model, trajs)
    diff = max(float(np.max(np.abs(getattr(graph_model.weights, n) - getattr(ref.weights, n))))
               for n in ("w_out", "w_p", "w_f", "w_c"))
    before = _free_run_error(load_model(start).model, trajs)
    after = _free_run_error(graph_model, trajs)
    print(f"visual prediction error on the demonstrations: {before:.3f} before, {after:.3f} after learning in "
          f"the graph; graph vs in-process weights max |difference| {diff:.1e}")
    assert diff <= 1e-9
    assert after < 0.8 * before, (before, after)
