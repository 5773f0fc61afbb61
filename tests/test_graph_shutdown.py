"""The graph stops in order: the nodes first, the recorder (``stop_last``) after they have exited,
so that what a stopping node still had in flight reaches the bag; and it stops by itself when the
runner is killed and cannot stop it."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rclpy
from std_msgs.msg import String

from pcaif_graph.processes import GraphProcesses, kill_with_stacks
from pcaif_ros.dds_profile import PROFILE_ENV, PROFILE_XML, with_dds_profile
from pcaif_ros.lifetime import PARENT_ENV, adopt, parent_gone
from pcaif_ros.node_base import flush_publishers
from pcaif_ros.qos import STEP_QOS

from graph_util import (
    assert_nothing_left,
    child_pids,
    domain_id,
    make_models,
    run_processes,
    running,
)

pytestmark = pytest.mark.graph

CHILD = """
import signal, sys, time
out = sys.argv[1]
def stop(signum, frame):
    with open(out, "w") as f:
        f.write(repr(time.time()))
    time.sleep(float(sys.argv[2]))  # a node flushing its last messages
    with open(out, "a") as f:
        f.write(" " + repr(time.time()))
    sys.exit(0)
signal.signal(signal.SIGINT, stop)
open(out + ".ready", "w").close()
while True:
    time.sleep(0.05)
"""


def _times(path: Path) -> tuple[float, float]:
    got, left = path.read_text().split()
    return float(got), float(left)


def test_the_recorder_is_stopped_after_every_node_has_exited(tmp_path):
    procs = GraphProcesses({}, log_dir=tmp_path / "logs", prefer_install=False)
    script = tmp_path / "child.py"
    script.write_text(CHILD)
    files = {name: tmp_path / f"{name}.times" for name in ("node_a", "node_b", "recorder")}
    for name in ("recorder", "node_a", "node_b"):  # the recorder started first, as in the graph
        procs.start_process(name, [sys.executable, str(script), str(files[name]), "0.5" if name == "node_b" else "0"],
                            stop_last=name == "recorder")
    deadline = time.monotonic() + 30
    while not all(Path(str(f) + ".ready").exists() for f in files.values()):
        assert time.monotonic() < deadline, "the child processes did not start"
        time.sleep(0.05)
    codes = procs.stop(timeout=10, last_timeout=10)
    assert codes == {"recorder": 0, "node_a": 0, "node_b": 0}
    recorder_signalled, _ = _times(files["recorder"])
    for node in ("node_a", "node_b"):
        _, node_exited = _times(files[node])
        assert node_exited <= recorder_signalled, f"the recorder was stopped before {node} had finished"


READER = """
import sys, time
import rclpy
from std_msgs.msg import String
from pcaif_ros.qos import STEP_QOS
rclpy.init()
node = rclpy.create_node("flush_reader")
node.create_subscription(String, sys.argv[1], lambda m: None, STEP_QOS)
print("ready", flush=True)
while True:
    time.sleep(1)  # never spins: DDS acknowledges without it
"""


def test_a_stopping_node_knows_whether_its_readers_have_everything(tmp_path, monkeypatch):
    """flush_publishers: True once a live reliable reader has acknowledged every message (with the
    graph's DDS profile), False (and a warning) when the reader died without a word."""
    env = with_dds_profile({"ROS_DOMAIN_ID": str(domain_id()), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}, tmp_path)
    assert Path(env[PROFILE_ENV]).read_text() == PROFILE_XML
    assert with_dds_profile({PROFILE_ENV: "/mine.xml"}, tmp_path)[PROFILE_ENV] == "/mine.xml"  # the user's stays
    for k, v in env.items():
        monkeypatch.setenv(k, v)
    script = tmp_path / "reader.py"
    script.write_text(READER)
    topic = "/flush_test/chatter"
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    reader = subprocess.Popen([sys.executable, str(script), topic], stdout=subprocess.PIPE, text=True, env=dict(os.environ))
    try:
        assert reader.stdout.readline().strip() == "ready"
        node = rclpy.create_node("flush_writer", context=ctx)
        pub = node.create_publisher(String, topic, STEP_QOS)
        deadline = time.monotonic() + 30
        while pub.get_subscription_count() < 1:
            assert time.monotonic() < deadline, "the reader was not discovered"
            time.sleep(0.05)
        time.sleep(0.3)  # the reader has matched the writer too
        for i in range(20):
            pub.publish(String(data=str(i)))
        assert flush_publishers(node, 5.0)
        reader.kill()
        reader.wait(10)
        for i in range(20):
            pub.publish(String(data=str(i)))
        t0 = time.monotonic()
        assert not flush_publishers(node, 1.0)  # nobody acknowledges: it gives up after its timeout
        assert time.monotonic() - t0 < 5.0
        node.destroy_node()
    finally:
        if reader.poll() is None:
            reader.kill()
        rclpy.shutdown(context=ctx)


@pytest.mark.slow
def test_a_killed_runner_takes_its_nodes_and_recorder_with_it(tmp_path):
    """SIGKILL leaves the runner no chance to stop the graph: the nodes and the recorder see that
    the process that started them is gone and shut down by themselves, the bag finalised."""
    from pcaif_bag.inspection import bag_info

    vp, mp = make_models(tmp_path)
    logs, bag = tmp_path / "logs", tmp_path / "bag"
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id()), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    runner = subprocess.Popen([sys.executable, "-m", "pcaif_apps.cli", "graph", "run", "--letters", "a", "--visual",
                               str(vp), "--motor", str(mp), "--steps", "100000", "--set", "arm_sim.rate=200",
                               "--bag", str(bag), "--metrics", str(tmp_path / "m.json"), "--python", "--log-dir", str(logs)],
                              env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    children: list[int] = []
    try:
        deadline = time.monotonic() + 60
        while not ((logs / "arm_sim.log").exists() and "episode 0" in (logs / "arm_sim.log").read_text()):
            assert time.monotonic() < deadline and runner.poll() is None, "the graph did not start"
            time.sleep(0.1)
        children = child_pids(runner.pid)
        assert len(children) == 6, children  # four nodes, the episode server and the recorder
        assert sorted(run_processes(logs, runner.pid)) == sorted([runner.pid, *children])  # what the check below sees
        runner.kill()
        runner.wait()
        # the nodes, the server and the recorder end by themselves; no metrics file (the runner had
        # no chance to write one), and the bag is finalised (below)
        assert_nothing_left(logs, tmp_path / "m.json", runner=runner.pid, started=True)
    finally:
        for c in children:
            if running(c):
                os.kill(c, signal.SIGKILL)
        if runner.poll() is None:
            runner.kill()
    for name in ("visual_pcrnn", "motor_pcrnn", "aif_controller", "arm_sim"):
        assert "graph runner that started this node is gone" in (logs / f"{name}.log").read_text(), name
    info = bag_info(bag)  # finalised: rosbags reads its metadata
    assert info["messages"] > 0


def test_only_processes_the_runner_started_watch_their_parent(monkeypatch):
    monkeypatch.delenv(PARENT_ENV, raising=False)
    assert parent_gone()() is False  # ros2 run, a launch file: no variable, no watch
    monkeypatch.setenv(PARENT_ENV, str(os.getppid()))
    assert parent_gone()() is False
    monkeypatch.setenv(PARENT_ENV, str(os.getppid() + 1))
    assert parent_gone()() is True
    env: dict[str, str] = {}
    adopt(env)
    assert env == {PARENT_ENV: str(os.getpid())}


HUNG = """
import signal, time
from pcaif_ros.lifetime import enable_faulthandler
enable_faulthandler()
signal.signal(signal.SIGINT, signal.SIG_IGN)
def stuck_in_shutdown():
    print("ready", flush=True)
    time.sleep(60)
stuck_in_shutdown()
"""


def test_a_node_that_does_not_stop_says_where_it_hung_before_it_is_killed(tmp_path):
    """A node that did not stop in time is killed (GraphProcesses.stop, stop_one); first it is
    asked for its threads' stacks, which land in its log and name the function it hung in."""
    log = tmp_path / "hung.log"
    with open(log, "w") as fh:
        p = subprocess.Popen([sys.executable, "-c", HUNG], stdout=subprocess.PIPE, stderr=fh, text=True)
        assert p.stdout is not None and p.stdout.readline().strip() == "ready"
        p.send_signal(signal.SIGINT)  # ignored, as by a node stuck in its shutdown
        with pytest.raises(subprocess.TimeoutExpired):
            p.wait(0.5)
        kill_with_stacks(p)
    assert p.returncode == -signal.SIGKILL
    text = log.read_text()
    assert "stuck_in_shutdown" in text, text
