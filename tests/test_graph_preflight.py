"""Mistakes named before anything starts: ``pcaif graph run`` refuses an existing ``--bag`` and a
``--foxglove`` port in use with exit 2 before any node starts; ``--quiet`` never silences a
refusal; the namespace guard refuses every one of 20 runs with a node started by hand in the
namespace; ``ros2 param set`` of a name the node does not declare names it and the closest one.
Each case: the message, the exit code, and nothing left running or written."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pcaif_graph.namespace_guard import NAMESPACE_IN_USE

from graph_util import assert_nothing_left, child_pids, domain_id, running

pytestmark = pytest.mark.graph

ROOT = Path(__file__).resolve().parents[1]


def _env(dom: int) -> dict:
    return dict(os.environ, ROS_DOMAIN_ID=str(dom), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")


def _graph_run(tmp: Path, dom: int, *extra: str, timeout: float = 120) -> tuple[subprocess.CompletedProcess, float]:
    t0 = time.monotonic()
    p = subprocess.run([sys.executable, "-m", "pcaif_apps.cli", "graph", "run", "--letters", "a", "--steps", "5",
                        "--log-dir", str(tmp / "logs"), *extra], env=_env(dom), capture_output=True, text=True,
                       timeout=timeout)
    return p, time.monotonic() - t0



def test_an_existing_bag_is_refused_before_anything_starts(tmp_path):
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "metadata.yaml").write_text("kept: true\n")
    p, took = _graph_run(tmp_path, domain_id(), "--bag", str(bag), "--quiet", "--metrics", str(tmp_path / "m.json"))
    assert p.returncode == 2, p.stderr
    assert f"--bag {bag}: exists already; the recorder never overwrites a bag" in p.stderr, p.stderr
    assert took < 20, took  # no node start-up (about 9 s before): refused while parsing
    assert [f.name for f in bag.iterdir()] == ["metadata.yaml"] and (bag / "metadata.yaml").read_text() == "kept: true\n"
    assert_nothing_left(tmp_path / "logs", tmp_path / "m.json")


def test_a_foxglove_port_in_use_is_refused_before_anything_starts(tmp_path):
    with socket.socket() as held:
        held.bind(("127.0.0.1", 0))
        held.listen()
        port = held.getsockname()[1]
        p, took = _graph_run(tmp_path, domain_id(), "--foxglove", str(port), "--quiet", "--bag", str(tmp_path / "bag"),
                             "--metrics", str(tmp_path / "m.json"))
    assert p.returncode == 2, p.stderr
    assert f"--foxglove {port}: cannot serve on 127.0.0.1:{port}: Address already in use" in p.stderr, p.stderr
    assert took < 20, took
    assert_nothing_left(tmp_path / "logs", tmp_path / "bag", tmp_path / "m.json")


def _start_arm_by_hand(tmp: Path, dom: int) -> subprocess.Popen:
    log = open(tmp / "arm.log", "wb")  # the process writes it while it runs  # noqa: SIM115
    arm = subprocess.Popen([sys.executable, "-m", "arm_sim_node.arm_sim_node", "--ros-args", "-r", "__ns:=/pcaif"],
                           env=_env(dom), stdout=log, stderr=subprocess.STDOUT)
    deadline = time.monotonic() + 60
    while "arm ready" not in (tmp / "arm.log").read_text():
        assert arm.poll() is None and time.monotonic() < deadline, (tmp / "arm.log").read_text()
        time.sleep(0.1)
    return arm


@pytest.mark.slow
def test_every_run_beside_a_hand_started_node_is_refused_and_says_so_even_quiet(tmp_path):
    """20 tries out of 20: a fresh runner process, its own discovery each time, with --quiet (as
    scripts/demo.sh runs it): exit 5, the reason on stderr, nothing started."""
    dom = domain_id()
    arm = _start_arm_by_hand(tmp_path, dom)
    try:
        for i in range(20):
            try_dir = tmp_path / f"try{i}"
            p, _ = _graph_run(try_dir, dom, "--quiet", "--metrics", str(try_dir / "m.json"))
            assert p.returncode == NAMESPACE_IN_USE, f"try {i}: {p.returncode} {p.stderr}"
            assert "refusing to start: a graph already runs in the namespace /pcaif" in p.stderr, p.stderr
            assert "node /pcaif/arm_sim" in p.stderr or "publisher(s) of /pcaif/episode/begin" in p.stderr, p.stderr
            assert "--namespace /OTHER" in p.stderr, p.stderr
            assert_nothing_left(try_dir / "logs")  # its metrics file records the refusal (exit_code 5)
        assert [pid for pid in child_pids(os.getpid()) if pid != arm.pid] == []
        assert arm.poll() is None, "the hand-started node stopped"
    finally:
        arm.send_signal(signal.SIGINT)
        arm.wait(30)
    assert arm.returncode == 0 and not running(arm.pid)
    assert "rejected" not in (tmp_path / "arm.log").read_text(), "a refused run sent the arm a start"


def test_setting_an_undeclared_parameter_names_it_and_the_closest_one(tmp_path):
    dom = domain_id()
    arm = _start_arm_by_hand(tmp_path, dom)
    try:
        p = subprocess.run([str(ROOT / "scripts" / "ros2"), "param", "set", "/pcaif/arm_sim", "sigma22", "0.1"],
                           env=_env(dom), capture_output=True, text=True, timeout=60)
        assert p.returncode == 1, p.stdout + p.stderr
        assert "sigma22: no such parameter of /pcaif/arm_sim (did you mean sigma2?)" in p.stderr, p.stderr
        assert "Invalid access to undeclared parameter" not in p.stderr
        from pcaif_graph.client import GraphClient
        from pcaif_graph.processes import GraphError

        client = GraphClient(domain_id=dom)
        try:
            with pytest.raises(GraphError) as info:
                client.set_parameters("arm_sim", {"sigma2": 0.2, "stepz": 5})
            assert "stepz: no such parameter of /pcaif/arm_sim (did you mean steps?)" in str(info.value)
            client.set_parameters("arm_sim", {"sigma2": 0.2})  # the node is unchanged otherwise and still takes a change
        finally:
            client.close()
    finally:
        arm.send_signal(signal.SIGINT)
        arm.wait(30)
    assert arm.returncode == 0
    assert "parameters changed: sigma2=0.2" in (tmp_path / "arm.log").read_text()
