"""An experiment through the node graph, recorded to a bag, gives the same numbers as in-process
(`pcaif graph experiment`; impairment, whose batches change the visual node's gains and causes;
the perturbation's seeded noise through the graph is a parity case, tests/test_graph_parity.py);
the run-time parameters that make that possible (set between episodes, validated, refused while
an episode runs)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from pcaif_model.settings import EpisodeSettings

from graph_util import domain_id, make_models, running_graph

pytestmark = pytest.mark.graph
ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "models"


def test_parameters_set_between_episodes_change_the_next_episode_and_bad_ones_are_refused(tmp_path):
    from pcaif_graph.processes import GraphError

    vp, mp = make_models(tmp_path, n_hidden=30, seed=5)
    (tmp_path / "ab").mkdir()
    other_letters, _ = make_models(tmp_path / "ab", n_hidden=30, seed=5, letters=("a", "b"))
    params = {"visual_pcrnn": {"model": str(vp)}, "motor_pcrnn": {"model": str(mp)},
              "aif_controller": {"alpha_m": 0.05}, "arm_sim": {"steps": 15}}
    with running_graph(params, tmp_path, listen=("p", "m", "m_star", "o_v")) as (procs, client):
        before = client.run_episode("b", 0, procs, timeout=60)
        assert before.ok and np.all(before.signals["p"] == 0.0)
        client.set_parameters("arm_sim", {"sigma2": 0.5, "seed": 3, "t0": 4})
        client.set_parameters("aif_controller", {"alpha_m": 0.0})
        after = client.run_episode("b", 0, procs, timeout=60)
        assert after.ok, after.reason
        p = after.signals["p"]
        assert np.all(p[:5] == 0.0) and np.all(p[5:] != 0.0)  # σ² = 0.5 for t > t₀ = 4
        # α_m = 0: no correction, m* = m + p exactly
        assert np.array_equal(after.signals["m_star"], after.signals["m"] + p)
        events = [e for e in client.events if e.get("event") == "parameters"]
        assert {e["node"] for e in events} == {"arm_sim", "aif_controller"}

        refused = {
            ("arm_sim", "sigma2", -1.0): "out of range",
            ("arm_sim", "perturbation", "pink"): "must be one of white, offset",
            ("aif_controller", "timeout", 3.0): "read-only",
            ("aif_controller", "scale", 0.0): "outside (0.0",
            ("aif_controller", "weighting", "both"): "must be one of fixed, precision",
            ("aif_controller", "precision_prior_weight", 0.0): "outside (0.0",
            ("aif_controller", "precision_tau", float("nan")): "precision_tau out of range",
            ("visual_pcrnn", "alpha_c", 0.3): "only used in mode 'infer'",
            ("visual_pcrnn", "model", str(tmp_path / "missing.npz")): "not found",
            ("motor_pcrnn", "model", str(vp)): "holds a visual model",
            ("visual_pcrnn", "model", str(other_letters)): "letters ab with 2 outputs",
            ("aif_controller", "alpha_m", -2): "out of range",  # an integer: taken as the double it means
            ("arm_sim", "rate", 20.0): "read-only",  # pacing is set at start-up
        }
        for (node, name, value), reason in refused.items():
            with pytest.raises(GraphError, match="refused") as err:
                client.set_parameters(node, {name: value})
            assert reason in str(err.value), (node, name, value, str(err.value))
        # all or nothing: a valid and an invalid value together change nothing
        with pytest.raises(GraphError, match="refused"):
            client.set_parameters("arm_sim", {"sigma2": 0.1, "perturbation": "pink"})
        again = client.run_episode("b", 0, procs, timeout=60)  # the refused changes left every node as it was
        assert again.ok and all(np.array_equal(again.signals[k], after.signals[k]) for k in after.signals)
        client.set_parameters("aif_controller", {"alpha_m": 1})
        assert [e["values"] for e in client.events if e.get("event") == "parameters"][-1] == {"alpha_m": 1.0}
    # refused while an episode runs: the arm paced at 20 steps/s, 60 steps take 3 s
    slow_params = dict(params, arm_sim={"steps": 60, "rate": 20.0})
    with running_graph(slow_params, tmp_path / "slow", listen=()) as (procs, client):
        running = {"arm_sim": {"sigma2": 0.2}, "aif_controller": {"alpha_m": 0.1}, "motor_pcrnn": {"alpha_h": 0.01}}
        for node in running:  # idle: accepted (and the parameter clients are ready before the episode)
            client.set_parameters(node, {k: v * 2 for k, v in running[node].items()})
        n0 = len(client.events)
        client.start("a", 0)
        deadline = time.monotonic() + 30
        while not any(e.get("event") == "begin" for e in client.events[n0:]) and time.monotonic() < deadline:
            client.spin_for(0.02)
        client.spin_for(0.5)  # ten steps in: every node is inside the episode
        for node, values in running.items():
            with pytest.raises(GraphError, match="is running|in progress") as err:
                client.set_parameters(node, values)
            assert "between episodes" in str(err.value)
        with pytest.raises(GraphError, match="is running") as err:  # the body too: only between episodes
            client.set_parameters("arm_sim", {"link_lengths": [7.0, 3.0, 2.0]})
        while not any(e.get("event") == "done" and e.get("node") == "arm_sim" for e in client.events[n0:]) \
                and time.monotonic() < deadline:
            client.spin_for(0.02)
        client.spin_for(0.3)
        client.set_parameters("motor_pcrnn", {"alpha_h": 0.01})  # idle again: accepted


def _graph_experiment(name: str, out: Path) -> dict:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id()), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    cmd = [sys.executable, "-m", "pcaif_apps.cli", "graph", "experiment", name, "--quick", "--out", str(out),
           "--visual", str(MODELS / "visual_abc.npz"), "--motor", str(MODELS / "motor_abc.npz")]
    p = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, p.stdout + p.stderr[-4000:]
    assert "they agree" in p.stdout
    report = json.loads((out / f"{name}_graph_check.json").read_text())
    for part in ("inprocess", "graph", "from_bag"):
        assert (out / part / f"{name}.json").is_file()
        assert list((out / part).glob("*.png")), part
    assert all(code == 0 for code in report["node_exit_codes"].values()), report["node_exit_codes"]
    assert "episode_server" in report["node_exit_codes"]  # the episodes were goals of the write action
    return report


def _bag_counts(bag: Path) -> dict:
    from pcaif_bag.inspection import bag_info

    return {t["topic"]: t["count"] for t in bag_info(bag)["topics"]}


def test_impairment_through_the_graph_and_its_bag_gives_the_in_process_numbers(tmp_path):
    report = _graph_experiment("impairment", tmp_path)
    assert report["agree"]
    assert report["graph_vs_inprocess"]["max_abs_difference"] <= 1e-9
    assert report["bag_vs_graph"]["max_abs_difference"] <= 1e-9
    graph = json.loads((tmp_path / "graph" / "impairment.json").read_text())["numbers"]
    # compared: at least the two curves and their spreads at every σᵢ² and the gain grid's points
    least = 4 * len(graph["sigma_i2"]) + 2 * len(graph["gain_grid"])
    assert report["graph_vs_inprocess"]["leaves"] >= least and not report["graph_vs_inprocess"]["mismatched"]
    # the paper's claim, on the graph's own numbers: correction from the motor RNN helps the impaired model
    k = graph["sigma_i2"].index(0.1)
    assert graph["curves"]["corrected"][k] < graph["curves"]["uncorrected"][k]
    # the bag holds every step of every episode, readable by the rosbag2 readers
    counts = _bag_counts(Path(report["bag"]))
    steps = report["graph_steps"]
    assert counts["/pcaif/visual/prediction"] == steps and counts["/pcaif/controller/motor_prediction"] == steps
    assert counts["/pcaif/episode/begin"] == report["graph_episodes"]
    # a replay checks the settings recorded with each episode: the first batch (σᵢ² = 0, corrected)
    # asked for without the correction gain is refused
    from pcaif_bag.errors import BagError
    from pcaif_graph.bag_architecture import BagArchitecture

    gain = graph["gain"]["alpha_h_v"]
    with pytest.raises(BagError, match="other settings.*visual_pcrnn.alpha_h"):
        BagArchitecture(Path(report["bag"]), ("a", "b", "c")).run(None, None, None, np.arange(3),
                                                                 EpisodeSettings(alpha_h_v=0.0))
    first = BagArchitecture(Path(report["bag"]), ("a", "b", "c")).run(None, None, None, np.arange(3),
                                                                      EpisodeSettings(alpha_h_v=gain))
    assert first["o_v"].shape == (3, 60, 2) and first["active"].dtype == bool


def _settings_bag(path: Path, arrival_after_begin: bool, with_wall: bool = True) -> None:
    """A two-episode bag as the recorder writes it: arm_sim changes its perturbation between the
    episodes. The change's event is made before the second begin (its wall_ns) but, with
    ``arrival_after_begin``, logged after it, as a recorder can receive it over another writer."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    from pcaif_bag.typesupport import typestore
    from pcaif_ros.episodes import EpisodeInfo
    from pcaif_ros.topics import FRAME_ID, resolve, topic

    store = typestore()
    String = store.types["std_msgs/msg/String"]
    Point, PointStamped = store.types["geometry_msgs/msg/Point"], store.types["geometry_msgs/msg/PointStamped"]
    Header, Time = store.types["std_msgs/msg/Header"], store.types["builtin_interfaces/msg/Time"]

    def text(conn, t, data):
        w.write(conn, t, bytes(store.serialize_cdr(String(data=data), "std_msgs/msg/String")))

    def status(t, wall, **ev):
        text(c_status, t, json.dumps({**ev, **({"wall_ns": wall} if with_wall else {})}))

    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c_begin = w.add_connection(resolve(topic("begin").name), "std_msgs/msg/String", typestore=store)
        c_status = w.add_connection(resolve(topic("status").name), "std_msgs/msg/String", typestore=store)
        c_pen = w.add_connection(resolve(topic("pen").name), "geometry_msgs/msg/PointStamped", typestore=store)
        status(900, 900, node="arm_sim", event="parameters", values={"perturbation": "white"})
        for e, t0 in enumerate((1_000, 5_000)):
            if e == 1 and not arrival_after_begin:
                status(t0 - 10, t0 - 10, node="arm_sim", event="parameters", values={"perturbation": "offset"})
            info = EpisodeInfo(episode=0, letter="a", steps=2, stamp0_ns=t0, dt_ns=10)
            text(c_begin, t0, info.to_json())
            status(t0 + 1, t0 + 1, node="arm_sim", event="begin", stamp0_ns=t0, episode=0, letter="a")
            if e == 1 and arrival_after_begin:  # made before the begin, received after it
                status(t0 + 2, t0 - 10, node="arm_sim", event="parameters", values={"perturbation": "offset"})
            for k in range(2):
                stamp = t0 + 10 * k
                msg = PointStamped(header=Header(stamp=Time(sec=0, nanosec=stamp), frame_id=FRAME_ID),
                                   point=Point(x=float(k), y=0.0, z=0.0))
                w.write(c_pen, stamp + 5, bytes(store.serialize_cdr(msg, "geometry_msgs/msg/PointStamped")))


@pytest.mark.parametrize("arrival_after_begin", [False, True])
def test_bag_replay_orders_parameter_changes_by_when_the_nodes_made_them(tmp_path, arrival_after_begin):
    from pcaif_graph.bag_architecture import BagArchitecture

    _settings_bag(tmp_path / "bag", arrival_after_begin)
    replay = BagArchitecture(tmp_path / "bag", ("a",))
    assert [s["arm_sim"]["perturbation"] for s in replay.settings] == ["white", "offset"]


def test_bag_replay_without_wall_clocks_falls_back_to_arrival_order(tmp_path):
    """Bags recorded before events carried wall_ns: the log time decides, so a late change is
    taken for the next episode's and the replay's settings check refuses the episode."""
    from pcaif_graph.bag_architecture import BagArchitecture

    _settings_bag(tmp_path / "bag", arrival_after_begin=True, with_wall=False)
    assert [s["arm_sim"]["perturbation"] for s in BagArchitecture(tmp_path / "bag", ("a",)).settings] == \
        ["white", "white"]
