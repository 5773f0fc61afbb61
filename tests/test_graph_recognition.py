"""Recognition live in the graph, with the shipped 20-letter models: ``pcaif graph run --recognize``
(the motor network writes every letter freely, the visual node tells which it sees from what the
arm writes), and demonstrations from the data set replayed from a bag into the visual node in
mode infer (teacher): the graph's beliefs equal the core's."""

from __future__ import annotations

import json
import subprocess
import time

import numpy as np
import pytest

from pcaif_apps.infer import arm_writing, run_inference
from pcaif_bag.dataset import dataset_trajectories
from pcaif_bag.recognition_plot import plot_recognition, recognition_series
from pcaif_graph.client import GraphClient
from pcaif_graph.processes import GraphProcesses
from pcaif_model.data import ALPHABET
from pcaif_model.models import load_model
from pcaif_model.paths import default_model
from pcaif_model.recognition import InferMethod, recognize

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


def test_graph_recognises_every_letter_the_arm_writes(tmp_path):
    """All 20 letters written by the shipped motor model through the arm, recognised by the shipped
    visual model in the graph; per-episode metrics, and the same answers as the core."""
    env = ros_env()
    letters = ",".join(ALPHABET)
    r = subprocess.run([PY, "-m", "pcaif_apps.cli", "graph", "run", "--letters", letters, "--recognize",
                        "--metrics", str(tmp_path / "m.json"), "--bag", str(tmp_path / "bag"), "--quiet"],
                       env=env, capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 0, r.stdout + r.stderr
    m = json.loads((tmp_path / "m.json").read_text())
    assert m["params"]["visual_pcrnn"]["model"].endswith("visual_all.npz")
    assert m["params"]["visual_pcrnn"]["mode"] == "infer" and m["params"]["aif_controller"]["alpha_m"] == 0.0
    per = m["recognition"]
    assert [p["letter"] for p in per] == list(ALPHABET)
    assert all(0.0 <= p["recognized_prob"] <= 1.0 for p in per)
    assert all(p["first_right_step"] == -1 or 0 <= p["first_right_step"] < 60 for p in per)
    assert m["recognition_accuracy"] >= 0.95, per
    # the core on what the same models write gives the same answers
    visual, motor = load_model(default_model("visual", ALPHABET), "visual"), load_model(default_model("motor", ALPHABET), "motor")
    drawn, labels = arm_writing(visual, motor)
    _, core = run_inference(visual, drawn, labels, InferMethod.HYPOTHESES)
    assert [p["recognized"] for p in per] == core["recognized"]
    np.testing.assert_allclose([p["recognized_prob"] for p in per], core["recognized_prob"], atol=1e-9)
    # the bag of the run holds the same beliefs, and its figure is drawn
    bag_letters, eps = recognition_series(tmp_path / "bag")
    assert tuple(bag_letters) == visual.letters and [e["recognized"] for e in eps] == core["recognized"]
    assert plot_recognition(tmp_path / "bag", tmp_path / "rec.png").stat().st_size > 10_000


def test_demonstrations_replayed_from_a_bag_are_recognised_as_in_the_core(tmp_path, data_path):
    """from-dataset (one test trajectory per letter) → play --lockstep into the graph whose visual
    node infers from visual/teacher; the recorded causes equal the core's beliefs on the same
    trajectories."""
    visual_path = default_model("visual", ALPHABET)
    demo = tmp_path / "demo"
    r = pcaif("bag", "from-dataset", "--letters", ",".join(ALPHABET), "--per-letter", "1", "--skip", "20",
              "--out", demo, "--data", data_path)
    assert r.returncode == 0, r.stderr
    env = ros_env()
    dom = int(env["ROS_DOMAIN_ID"])
    params = {"visual_pcrnn": {"model": str(visual_path), "mode": "infer", "target_source": "teacher"},
              "motor_pcrnn": {"model": str(default_model("motor", ALPHABET))}, "aif_controller": {"alpha_m": 0.0},
              "arm_sim": {}}
    procs = GraphProcesses(params, log_dir=tmp_path / "logs", domain_id=dom, env=env, run_id="")  # bag-driven
    client = recorder = None
    try:
        procs.start()
        client = GraphClient(listen=(), domain_id=dom, name="recognition_test_client")
        client.wait_for_graph(procs, 60.0)
        recorded = ["/pcaif/visual/causes", "/pcaif/episode/begin"]
        before = client.endpoint_reports()
        recorder = start_recorder(env, tmp_path / "rec", f"topics:={recorded!r}".replace('"', "'"))
        play_into_graph(client, procs, demo, env, lambda n: n.count_subscribers("/pcaif/visual/teacher") >= 1
                        and writers_matched_one_more(client, before, recorded))
        client = None
        time.sleep(1.0)  # the recorder writes the last causes
    finally:
        if client is not None:
            client.close()
        if recorder is not None:
            code, out, err = stop(recorder)
            assert code == 0, err
        procs.stop()
    letters, eps = recognition_series(tmp_path / "rec")
    visual = load_model(visual_path, "visual")
    trajs = np.stack([t for _, t in dataset_trajectories(tuple(ALPHABET), data_path, per_letter=1, skip=20)])
    core = recognize(visual.model, trajs, visual.recognition)
    assert [e["letter"] for e in eps] == list(ALPHABET)
    worst = max(float(np.max(np.abs(e["beliefs"] - core[i]))) for i, e in enumerate(eps))
    assert worst <= 1e-9, worst
    accuracy = np.mean([e["recognized"] == e["letter"] for e in eps])
    assert accuracy >= 0.9, [(e["letter"], e["recognized"]) for e in eps]


@pytest.mark.parametrize("kind", ["visual", "motor"])
def test_a_node_started_by_hand_for_all_letters_loads_the_alphabet_model(kind, tmp_path):
    """``ros2 run <kind>_pcrnn_node ... -p letters:=all`` with no ``model``: the 20-letter model;
    without ``letters``: the a, b, c one."""
    pkg = f"{kind}_pcrnn_node"
    ready = {}
    for letters in ("all", ""):
        extra = ["-p", f"letters:={letters}"] if letters else []
        p = subprocess.Popen([PY, "-m", f"{pkg}.{pkg}", "--ros-args", "-r", f"__ns:=/by_hand_{kind}", *extra],
                             env=ros_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            deadline = time.monotonic() + 60
            line = ""
            while "PC-RNN ready" not in line:
                line = p.stdout.readline()
                assert line or p.poll() is None, f"{pkg} exited with {p.returncode} before it was ready"
                assert time.monotonic() < deadline, f"{pkg} was not ready within 60 s"
            ready[letters] = line
        finally:
            p.terminate()
            p.wait(10)
    assert f"letters={ALPHABET}," in ready["all"], ready["all"]
    assert "letters=abc," in ready[""], ready[""]
