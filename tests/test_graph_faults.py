"""Faults and bad input: invalid messages are rejected and counted, a missing message aborts the
episode with a clear error and the next episode runs, a killed node makes `pcaif graph run` exit
non-zero without hanging, bad parameters are refused at start-up."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from graph_util import STEP_KEYS, domain_id, make_models, running_graph

pytestmark = pytest.mark.graph
ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable


def _params(vp, mp, **arm):
    return {"visual_pcrnn": {"model": str(vp)}, "motor_pcrnn": {"model": str(mp)},
            "aif_controller": {"timeout": 0.5}, "arm_sim": {"steps": 20, "timeout": 1.0, **arm}}


def test_invalid_messages_are_rejected_counted_and_not_propagated(tmp_path):
    from geometry_msgs.msg import PointStamped
    from sensor_msgs.msg import JointState

    from pcaif_ros.qos import STEP_QOS

    vp, mp = make_models(tmp_path)
    with running_graph(_params(vp, mp), tmp_path, listen=STEP_KEYS) as (procs, client):
        node = client.node
        bad_ov = node.create_publisher(PointStamped, "visual/prediction", STEP_QOS)
        bad_m = node.create_publisher(JointState, "motor/prediction", STEP_QOS)
        bad_ms = node.create_publisher(JointState, "motor/target", STEP_QOS)
        deadline = time.monotonic() + 10
        while min(p.get_subscription_count() for p in (bad_ov, bad_m)) < 1 or bad_ms.get_subscription_count() < 2:
            assert time.monotonic() < deadline, "injector not matched"
            client.spin_for(0.05)
        good = client.run_episode("a", 0, procs)
        assert good.ok, good.reason
        # stamps of the next episode's step 0 would be accepted if the values were valid
        nan_point = PointStamped()
        nan_point.point.x = math.nan
        bad_ov.publish(nan_point)
        short = JointState(name=["shoulder", "elbow"], position=[0.1, 0.2])
        bad_m.publish(short)
        inf_target = JointState(name=["shoulder", "elbow", "wrist"], position=[0.0, math.inf, 0.0])
        bad_ms.publish(inf_target)  # reaches the motor node and the arm
        r = client.run_episode("a", 1, procs)
        assert r.ok, r.reason
        client.spin_for(0.3)
    rejected = [e for e in client.events if e.get("event") == "rejected"]
    by_node = {}
    for e in rejected:
        by_node.setdefault(e["node"], []).append(e["reason"])
    assert any("non-finite" in x for x in by_node.get("aif_controller", [])), by_node
    assert any("has 2 values, expected 3" in x for x in by_node.get("aif_controller", [])), by_node
    assert any("non-finite" in x for x in by_node.get("motor_pcrnn", [])), by_node
    assert any("non-finite" in x for x in by_node.get("arm_sim", [])), by_node
    assert len(rejected) == 4
    # nothing of it got in: the episode after the injection equals the one before, value for value
    for key in STEP_KEYS:
        a, b = good.signals[key], r.signals[key]
        assert np.isfinite(b).all(), key
        np.testing.assert_array_equal(a, b, err_msg=key)


def test_missing_messages_abort_the_episode_and_the_next_one_runs(tmp_path):
    """Letter 'z' is unknown to both models: the RNN nodes refuse the episode, the controller
    reports the missing inputs, the arm aborts after its timeout; then 'b' runs normally."""
    vp, mp = make_models(tmp_path)
    with running_graph(_params(vp, mp), tmp_path, listen=()) as (procs, client):
        t0 = time.monotonic()
        bad = client.run_episode("z", 0, procs, timeout=20)
        took = time.monotonic() - t0
        ok = client.run_episode("b", 1, procs, timeout=20)
    assert not bad.ok
    assert "aborted at step 0" in bad.reason and "motor/target" in bad.reason
    assert "'z' is not one of this visual model's abc" in bad.reason
    assert "visual/prediction (from visual_pcrnn)" in bad.reason  # the controller named what is missing
    assert took < 5.0, "the abort took longer than the timeouts"
    assert ok.ok, ok.reason
    assert ok.steps == 20
    log = (procs.log_dir / "arm_sim.log").read_text()
    assert "episode 0 ('z') aborted at step 0" in log


def test_stopped_node_times_out_and_graph_recovers(tmp_path):
    """A node that stops answering mid-episode (SIGSTOP) aborts that episode with a clear error
    (no hang); once it answers again, the next episode runs."""
    vp, mp = make_models(tmp_path)
    params = _params(vp, mp, rate=200.0)
    params["arm_sim"]["steps"] = 200
    with running_graph(params, tmp_path, listen=()) as (procs, client):
        visual = procs.procs["visual_pcrnn"]
        client.start("a", 0)
        client.spin_for(0.3)  # ~60 steps in
        os.kill(visual.pid, signal.SIGSTOP)
        try:
            t0 = time.monotonic()
            while not any(e.get("event") == "aborted" and e.get("node") == "arm_sim" for e in client.events):
                assert time.monotonic() - t0 < 10, "no abort while the visual node was stopped"
                client.spin_for(0.05)
        finally:
            os.kill(visual.pid, signal.SIGCONT)
        abort = next(e for e in client.events if e.get("event") == "aborted" and e.get("node") == "arm_sim")
        errors = [e["reason"] for e in client.events if e.get("node") == "aif_controller" and e.get("event") == "error"]
        assert abort["episode"] == 0 and 0 < abort["step"] < 200
        assert any("no visual/prediction (from visual_pcrnn)" in x for x in errors), errors
        client.spin_for(1.0)
        r = client.run_episode("c", 1, procs, timeout=30)
        assert r.ok, r.reason


def _children(pid: int) -> dict[int, str]:
    out = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
                ppid = int(stat.rsplit(")", 1)[1].split()[1])
                if ppid == pid:
                    out[int(d.name)] = (d / "cmdline").read_bytes().replace(b"\0", b" ").decode()
            except (OSError, ValueError, IndexError):
                pass
    return out


def test_killed_node_fails_the_run_with_nonzero_exit(tmp_path):
    vp, mp = make_models(tmp_path)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id()), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    metrics = tmp_path / "m.json"
    cmd = [PY, "-m", "pcaif_apps.cli", "graph", "run", "--letters", "a,b", "--visual", str(vp), "--motor", str(mp),
           "--steps", "3000", "--set", "arm_sim.rate=300", "--metrics", str(metrics), "--python",
           "--log-dir", str(tmp_path / "logs")]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        victim = None
        while victim is None:
            assert time.monotonic() < deadline and proc.poll() is None, "graph did not start"
            if (tmp_path / "logs" / "arm_sim.log").exists() and "episode 0" in (tmp_path / "logs" / "arm_sim.log").read_text():
                victim = next((p for p, c in _children(proc.pid).items() if "motor_pcrnn_node" in c), None)
            time.sleep(0.1)
        time.sleep(0.5)  # mid-episode
        os.kill(victim, signal.SIGKILL)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 3, err
    assert "node motor_pcrnn exited with status -9" in err
    assert "episode 0 ('a') failed" in err
    m = json.loads(metrics.read_text())
    assert m["exit_code"] == 3 and m["episodes_ok"] == 0
    assert m["per_episode"][0]["ok"] is False and "motor_pcrnn" in m["per_episode"][0]["error"]
    assert not any(_children(proc.pid)), "nodes left running"


BAD = [
    ("visual_pcrnn_node", ["-p", "alpha_h:=-1.0"], "alpha_h"),
    ("visual_pcrnn_node", ["-p", "mode:=dream"], "mode: must be one of predict, infer, learn"),
    ("visual_pcrnn_node", ["-p", "alpha_c:=0.5"], "alpha_c: is only used in mode 'infer'"),
    ("motor_pcrnn_node", ["-p", "model:=/nonexistent/motor.npz"], "model file not found: /nonexistent/motor.npz"),
    ("motor_pcrnn_node", ["-p", "lr_out:=abc"], "lr_out: wrong type"),
    ("motor_pcrnn_node", ["-p", "letters:=a,bc"], "letters: letters must be single characters"),
    ("visual_pcrnn_node", ["-p", "letters:=all"], "asked for by `letters`"),
    ("arm_sim_node", ["-p", "steps:=0"], "steps"),
    ("arm_sim_node", ["-p", "base:=[1.0]"], "base: needs 2 values, got 1"),
    ("aif_controller_node", ["-p", "scale:=0.0"], "scale: must be > 0.0"),
    ("aif_controller_node", ["-p", "link_lengths:=[6.0, -4.0, 2.0]"], "link lengths must be > 0"),
    ("aif_controller_node", ["-p", "weighting:=both"], "weighting: must be one of fixed, precision"),
    ("aif_controller_node", ["-p", "precision_tau:=0.5"], "Parameter precision_tau out of range"),
    ("aif_controller_node", ["-p", "precision_prior_variance:=0.0"], "precision_prior_variance: must be > 0.0"),
    ("aif_controller_node", ["-p", "forward_model:=neural"], "forward_model: must be one of analytic, learned"),
    ("aif_controller_node", ["-p", "forward_model:=learned"], "forward_model = learned needs a forward model file"),
    ("aif_controller_node", ["-p", "forward_model_file:=/nonexistent/f.npz", "-p", "forward_model:=learned"],
     "forward model file not found: /nonexistent/f.npz"),
    ("aif_controller_node", ["-p", "forward_model_file:=/nonexistent/f.npz"], "but forward_model is 'analytic'"),
    ("aif_controller_node", ["-p", "forward_lr:=-0.1"], "forward_lr"),
    ("aif_controller_node", ["-p", "sensory_source:=camera"], "sensory_source: must be one of forward_model, measured"),
    ("aif_controller_node", ["-p", "delay_compensation:=true"], "delay compensation needs sensory_source = measured"),
    ("aif_controller_node", ["-p", "sensor_delay:=-1"], "sensor_delay"),
    ("arm_sim_node", ["-p", "sensor_sigma:=-0.5"], "sensor_sigma"),
    ("arm_sim_node", ["-p", "sensor_delay:=-2"], "sensor_delay"),
    ("motor_pcrnn_node", ["-p", "learn:=true"], "learn: renamed: learning is spelled mode:=learn on both PC-RNN nodes"),
    ("arm_sim_node", ["-p", "sigma2:=.nan"], "sigma2: Invalid parameter value (nan)"),
    ("arm_sim_node", ["-p", "sigma2"], "bad ROS arguments: Couldn't parse parameter override rule: '-p sigma2'"),
]


@pytest.mark.parametrize("pkg,args,reason", BAD, ids=[f"{b[0]}:{b[1][1]}" for b in BAD])
def test_bad_parameters_are_refused_at_startup(pkg, args, reason, tmp_path):
    vp, mp = make_models(tmp_path)
    model = {"visual_pcrnn_node": ["-p", f"model:={vp}"], "motor_pcrnn_node": ["-p", f"model:={mp}"]}.get(pkg, [])
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id()), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    p = subprocess.run([PY, "-m", f"{pkg}.{pkg}", "--ros-args", *model, *args], env=env, capture_output=True,
                       text=True, timeout=30)
    assert p.returncode == 2, p.stdout + p.stderr
    text = p.stdout + p.stderr
    assert "refusing to start" in text and reason in text and "Traceback" not in text, text


def test_a_node_warns_about_overrides_it_does_not_declare_and_runs(tmp_path):
    """A misspelt -p is named at start, with the closest parameter the node has; the node runs."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id()), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    log = tmp_path / "arm.log"
    with open(log, "wb") as out:
        p = subprocess.Popen([PY, "-m", "arm_sim_node.arm_sim_node", "--ros-args", "-p", "sigma22:=0.1"], env=env,
                             stdout=out, stderr=subprocess.STDOUT)
        try:
            deadline = time.monotonic() + 60
            while "arm ready" not in log.read_text() and p.poll() is None and time.monotonic() < deadline:
                time.sleep(0.1)
        finally:
            p.send_signal(signal.SIGINT)
            p.wait(30)
    text = log.read_text()
    assert "arm ready" in text, text
    assert "parameter override sigma22 ignored: sigma22: no such parameter of arm_sim (did you mean sigma2?)" in text
    assert p.returncode == 0, text
