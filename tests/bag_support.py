"""Helpers of the bag tests: isolated ROS environments, the recorder and publisher processes."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ros_domains import domain_id

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable
PUBLISHER = str(Path(__file__).with_name("bag_publisher.py"))


def ros_env(**extra) -> dict:
    """A ROS domain of this test process's own (:mod:`ros_domains`) and localhost-only discovery."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id())
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.pop("ROS_STATIC_PEERS", None)
    env["PYTHONUNBUFFERED"] = "1"
    env.update({k: str(v) for k, v in extra.items()})
    return env


_started: list[subprocess.Popen] = []


def spawn(cmd, env, **kw) -> subprocess.Popen:
    """A child process that :func:`cleanup` ends if the test did not."""
    p = subprocess.Popen([str(c) for c in cmd], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         cwd=ROOT, **kw)
    _started.append(p)
    return p


def cleanup() -> None:
    """SIGINT, then SIGKILL, every process a test started and left running."""
    while _started:
        p = _started.pop()
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
            try:
                p.communicate(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.communicate()


def start_recorder(env, output, *params, preexec_fn=None) -> subprocess.Popen:
    cmd = [PY, "-m", "pcaif_bag.recorder", "--ros-args", "-p", f"output:={output}"]
    for p in params:
        cmd += ["-p", p]
    return spawn(cmd, env, preexec_fn=preexec_fn)


def publish(env, *args, timeout: float = 60.0) -> dict:
    """Run the publisher to completion; its JSON summary."""
    r = subprocess.run([PY, PUBLISHER, *map(str, args)], env=env, capture_output=True, text=True, timeout=timeout,
                       cwd=ROOT)
    assert r.returncode == 0, f"publisher failed ({r.returncode}): {r.stdout}\n{r.stderr}"
    return json.loads(r.stdout.strip().splitlines()[-1])


def stop(proc: subprocess.Popen, sig=signal.SIGINT, timeout: float = 30.0) -> tuple[int, str, str]:
    if proc.poll() is None:
        proc.send_signal(sig)
    out, err = proc.communicate(timeout=timeout)
    return proc.returncode, out, err


def pcaif(*args, env=None, timeout: float = 60.0, input=None) -> subprocess.CompletedProcess:
    return subprocess.run([PY, "-m", "pcaif_apps.cli", *map(str, args)], env=env or ros_env(), capture_output=True,
                          text=True, timeout=timeout, cwd=ROOT, input=input)


def play_into_graph(client, procs, demo, env, ready, node: str = "visual_pcrnn") -> subprocess.CompletedProcess:
    """Wait (spinning ``client``) until ``ready(client.node)`` holds, close the client, then play the
    bag ``demo`` in lockstep into the running graph; the player's completed process."""
    deadline = time.monotonic() + 30
    while not ready(client.node):
        assert time.monotonic() < deadline, procs.log_tail(node)
        client.spin_for(0.05)
    client.spin_for(0.5)
    client.close()
    r = pcaif("bag", "play", demo, "--lockstep", "--wait-subscribers", "30", "--json", env=env, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    return r


def writers_matched_one_more(client, before: dict, names) -> bool:
    """Every node's writer of a topic of ``names`` has matched one reader more than in the endpoint
    reports ``before`` (``client.endpoint_reports()`` taken before a recorder started): the
    recorder gets the first messages too (volatile QoS loses what is sent before the match)."""
    writers = [(node, t, count) for node, ev in before.items() for t, count in ev["publishers"].items() if t in names]
    assert writers, f"no node of {sorted(before)} writes any of {sorted(names)}"
    now = client.endpoint_reports(tuple(before))
    return all(now.get(node, before[node])["publishers"].get(t, 0) > count for node, t, count in writers)


def wait_until(pred, timeout: float, what: str, interval: float = 0.05):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        v = pred()
        if v:
            return v
        time.sleep(interval)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def realtime_run(tmp_path: Path, name: str, letters: str, extra: list[str]) -> dict:
    """`pcaif graph run` of ``letters`` in real time (10 ms a step, the MuJoCo arm; ``extra``
    options after these) to its metrics JSON, which it returns; a failed run fails the test."""
    out = tmp_path / f"{name}.json"
    args = ["--letters", letters, "--clock", "realtime", "--step-period", "0.01", "--set", "arm_sim.body=mujoco",
            "--metrics", str(out), "--python", "--quiet", "--log-dir", str(tmp_path / f"logs_{name}"), *extra]
    p = subprocess.run([PY, "-m", "pcaif_apps.cli", "graph", "run", *args], env=ros_env(), cwd=ROOT,
                       capture_output=True, text=True, timeout=180)
    assert p.returncode == 0, p.stdout + p.stderr
    return dict(json.loads(out.read_text()))


def realtime_runs_on_time(tmp_path: Path, letters: str, configs: dict[str, list[str]],
                          attempts: int) -> tuple[dict[str, dict], list[int], dict]:
    """Each configuration (name → options) run in real time (:func:`realtime_run`, every episode
    complete), the set made again up to ``attempts`` times until some letters kept their deadlines
    (at most 10 % of their steps missed) in every run: (the metrics by name, those letters'
    indices, a summary by name); when none did, the test skips, naming the misses (a missed step
    holds the body's last command: a loaded machine's numbers are not the correction's)."""
    n, misses = len(letters.split(",")), []
    for attempt in range(attempts):
        runs = {name: realtime_run(tmp_path, f"{name.replace(' ', '_')}{attempt}", letters, extra)
                for name, extra in configs.items()}
        for m in runs.values():
            assert m["episodes_ok"] == n and m["writing_episodes_left_out"] == 0, m
        summary = {name: (round(m["writing_error"], 3), m["pen_recognition_accuracy"], m["deadline_misses"]["arm_sim"])
                   for name, m in runs.items()}
        print(f"real time, letters {letters}: (writing error, pens recognised, steps missed) {summary}")
        on_time = [i for i in range(n) if all(m["per_episode_timing"][i]["missed"].get("arm_sim", 0)
                                              <= 0.1 * m["per_episode"][i]["steps"] for m in runs.values())]
        if on_time:
            return runs, on_time, summary
        misses.append({name: [m["per_episode_timing"][i]["missed"].get("arm_sim") for i in range(n)]
                       for name, m in runs.items()})
    pytest.skip(f"the graph missed its deadlines in {attempts} attempts (steps missed per episode: {misses})")


def writing_error_on(m: dict, letters: list[int]) -> float:
    """The mean writing error of a run's episodes ``letters`` (from its metrics)."""
    return sum(m["pen_recognition"][i]["writing_error"] for i in letters) / len(letters)
