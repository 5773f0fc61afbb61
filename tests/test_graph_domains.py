"""Graphs sharing a ROS domain: a second ``pcaif graph run`` in a namespace already in use refuses
to start; one beside it (``--namespace``) runs undisturbed; foreign ``episode/start`` and step
messages are rejected, counted and never used."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from pcaif_graph.namespace_guard import NAMESPACE_IN_USE

from graph_util import (
    STEP_KEYS,
    assert_nothing_left,
    domain_id,
    graph_signal,
    make_models,
    reference,
    running_graph,
)

pytestmark = pytest.mark.graph

SETTINGS = ["visual_pcrnn.mode=infer", "visual_pcrnn.inference=gradient", "visual_pcrnn.alpha_h=0.05", "visual_pcrnn.alpha_c=0.5",
            "motor_pcrnn.alpha_h=0.01", "aif_controller.alpha_m=0.03", "aif_controller.scale=0.8",
            "arm_sim.sigma2=0.4", "arm_sim.t0=5", "arm_sim.seed=7", "visual_pcrnn.timeout=10.0",
            "motor_pcrnn.timeout=10.0", "arm_sim.timeout=10.0", "aif_controller.timeout=8.0"]


def _tracking_errors(params: dict, letters: list[str], steps: int) -> list[float]:
    return [float(np.mean(np.sqrt(ep["error_sq"]))) for ep in reference(params, letters, steps)]


def test_second_graph_in_a_namespace_refuses_and_one_beside_it_runs_as_alone(tmp_path):
    vp, mp = make_models(tmp_path, n_hidden=30, seed=3)
    letters, steps = list("abc" * 5), 30
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id()), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")

    def graph_run(name: str, *extra: str) -> subprocess.Popen:
        argv = [sys.executable, "-m", "pcaif_apps.cli", "graph", "run", "--letters", ",".join(letters),
                "--visual", str(vp), "--motor", str(mp), "--steps", str(steps), "--metrics",
                str(tmp_path / f"{name}.json"), "--log-dir", str(tmp_path / name), *extra]
        # paced (the numbers do not depend on it): ~23 s of episodes, so that the first still runs when the
        # second, started after its first episode, has come up (a loaded machine took over 9 s for that)
        for s in SETTINGS + ["arm_sim.rate=20.0"]:
            argv += ["--set", s]
        return subprocess.Popen(argv, env=env, stderr=subprocess.PIPE, text=True)

    first = graph_run("first")
    beside = graph_run("beside", "--namespace", "/other")
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(first.stderr), daemon=True)
    reader.start()
    deadline = time.monotonic() + 90
    while not any(line.startswith("episode 0 ") for line in lines):
        assert first.poll() is None and time.monotonic() < deadline, "".join(lines)
        time.sleep(0.1)
    t0 = time.monotonic()
    second = graph_run("second")
    err = second.communicate(timeout=60)[1]
    refused_after = time.monotonic() - t0
    first_ran = first.poll() is None
    assert second.returncode == NAMESPACE_IN_USE, (f"(the first run was {'still' if first_ran else 'no longer'} "
                                                   f"running after {refused_after:.1f} s) {err}")
    assert "already runs in the namespace /pcaif" in err and "--namespace" in err, err
    # promptly: while the first still runs (its ~23 s of episodes; a loaded machine took 17 s to bring the second up),
    # asserted below
    assert_nothing_left(tmp_path / "second")  # its metrics file records the refusal (below)
    assert first.poll() is None, "the first run ended before the second one was refused: make it longer"
    assert first.wait(timeout=120) == 0, "".join(lines)
    reader.join(5)
    beside_err = beside.communicate(timeout=120)[1]
    assert beside.returncode == 0, beside_err

    runs = {name: json.loads((tmp_path / f"{name}.json").read_text()) for name in ("first", "beside")}
    want = _tracking_errors(runs["first"]["params"], letters, steps)
    for name, m in runs.items():
        assert m["episodes_ok"] == len(letters) and m["rejected_messages"] == 0, (name, m["per_episode"])
        diff = np.max(np.abs(np.array(m["tracking_error_curve"]) - want))
        assert diff <= 1e-9, f"{name}: max |graph − core| tracking error = {diff:.3e}"
    assert runs["first"]["tracking_error_curve"] == runs["beside"]["tracking_error_curve"]
    assert runs["first"]["run_id"] != runs["beside"]["run_id"]
    assert json.loads((tmp_path / "second.json").read_text())["exit_code"] == NAMESPACE_IN_USE


def test_foreign_starts_and_step_messages_are_rejected_counted_and_unused(tmp_path):
    import rclpy
    from geometry_msgs.msg import PointStamped
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Header, String

    from pcaif_ros.convert import to_time
    from pcaif_ros.qos import EVENT_QOS, STEP_QOS

    vp, mp = make_models(tmp_path, n_hidden=30, seed=4)
    params = {"visual_pcrnn": {"model": str(vp), "mode": "predict", "alpha_h": 0.05, "timeout": 10.0},
              "motor_pcrnn": {"model": str(mp), "alpha_h": 0.01, "timeout": 10.0},
              "aif_controller": {"alpha_m": 0.03, "timeout": 8.0},
              "arm_sim": {"steps": 30, "sigma2": 0.3, "t0": 5, "seed": 2, "rate": 300.0, "timeout": 10.0}}
    letters, steps = list("abcab"), 30
    with running_graph(params, tmp_path) as (procs, client):
        context = rclpy.Context()  # a stray publisher: another participant of the domain
        rclpy.init(context=context, domain_id=int(procs.env["ROS_DOMAIN_ID"]))
        node = rclpy.create_node("stray", namespace="/pcaif", context=context)
        names = ["shoulder", "elbow", "wrist"]

        def _header(stamp):
            return Header(stamp=stamp, frame_id="canvas")

        strays = {  # key: (publisher, message maker, readers among the graph's nodes and the client)
            "start": (node.create_publisher(String, "episode/start", EVENT_QOS),
                      lambda i: String(data="a 7" if i % 2 else "b 8 run=0123abcd"), 1),
            "o_v": (node.create_publisher(PointStamped, "visual/prediction", STEP_QOS),
                    lambda i: PointStamped(header=_header(to_time(i))), 2),
            "m_star": (node.create_publisher(JointState, "motor/target", STEP_QOS),
                       lambda i: JointState(header=_header(to_time(time.time_ns())), name=names,
                                            position=[0.1, 0.2, 0.3]), 3),
            "visual_target": (node.create_publisher(PointStamped, "visual/target", STEP_QOS),
                              lambda i: PointStamped(header=_header(to_time(time.time_ns() + 7))), 2),
        }
        try:
            deadline = time.monotonic() + 30
            while any(pub.get_subscription_count() < n for pub, _, n in strays.values()):
                assert time.monotonic() < deadline, {k: p.get_subscription_count() for k, (p, _, _) in strays.items()}
                client.spin_for(0.05)
            sent = {k: 0 for k in strays}
            stop = threading.Event()

            def publish_strays() -> None:  # during and between the episodes
                i = 0
                while not stop.is_set():
                    for key, (pub, make, _) in strays.items():
                        pub.publish(make(i))
                        sent[key] += 1
                    i += 1
                    time.sleep(0.03)

            thread = threading.Thread(target=publish_strays)
            thread.start()
            try:
                results = [client.run_episode(letter, i, procs, timeout=60) for i, letter in enumerate(letters[:-1])]
            finally:
                stop.set()
                thread.join()
            client.spin_for(1.0)  # every stray delivered before the last episode reports its counts
            results.append(client.run_episode(letters[-1], len(letters) - 1, procs, timeout=60))
        finally:
            node.destroy_node()
            rclpy.try_shutdown(context=context)
    assert min(sent.values()) >= 10, sent
    for r in results:
        assert r.ok and r.steps == steps and r.lost == 0, r.reason
    ref = reference(params, letters, steps)
    for i, (r, want) in enumerate(zip(results, ref)):
        for key in STEP_KEYS:
            if key in want:
                diff = float(np.max(np.abs(graph_signal(r, key) - want[key].astype(np.float64))))
                assert diff <= 1e-9, f"episode {i}, {key}: max |graph − core| = {diff:.3e}"
    last = {e["node"]: e for e in results[-1].events if e.get("event") in ("done", "summary")
            and e.get("node") in ("arm_sim", "visual_pcrnn", "motor_pcrnn", "aif_controller")}
    assert last["arm_sim"]["rejected"] == {"start": sent["start"], "m_star": sent["m_star"]}
    assert last["motor_pcrnn"]["rejected"] == {"m_star": sent["m_star"]}
    assert last["visual_pcrnn"]["rejected"] == {"visual_target": sent["visual_target"]}
    assert last["aif_controller"]["rejected"] == {"o_v": sent["o_v"]}
    assert [b["episode"] for b in client.begins] == list(range(len(letters)))  # no stray start began anything
    assert not any("superseded" in str(e.get("reason")) for r in results for e in r.events)

