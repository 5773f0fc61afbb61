"""launch/pcaif.launch.xml of pcaif_graph: parsed as XML and checked against the launcher's own
node table, found in the colcon install space, and run by the stand-in's ``ros2 launch`` (a goal of
the write action through it; Ctrl-C leaves nothing running; bad arguments refused before start)."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import threading
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from pcaif_graph.processes import NODES, install_dir
from pcaif_ros import topics

from ros_domains import domain_id

ROOT = Path(__file__).resolve().parents[1]
ROS2 = str(ROOT / "scripts" / "ros2")
LAUNCH = ROOT / "src" / "pcaif_graph" / "launch" / "pcaif.launch.xml"


def _launch() -> ET.Element:
    root = ET.parse(LAUNCH).getroot()
    assert root.tag == "launch"
    return root


def test_launch_file_starts_the_launchers_nodes():
    root = _launch()
    args = {a.get("name"): a.get("default") for a in root.findall("arg")}
    assert args == {"namespace": topics.DEFAULT_NAMESPACE, "letters": "", "visual_model": "", "motor_model": ""}
    nodes = root.findall("node")
    server = {"episode_server": ("pcaif_graph", "episode_server")}  # the write action
    assert {n.get("name"): (n.get("pkg"), n.get("exec")) for n in nodes} == {**NODES, **server}
    assert len(nodes) == len(NODES) + 1
    assert [{p.get("name"): p.get("value") for p in n.findall("param")} for n in nodes
            if n.get("name") == "episode_server"] == [{"letters": "$(var letters)"}]
    nodes = [n for n in nodes if n.get("name") in NODES]
    models = {"visual_pcrnn": "$(var visual_model)", "motor_pcrnn": "$(var motor_model)"}
    for n in nodes:
        name, pkg = n.get("name"), n.get("pkg")
        assert n.get("namespace") == "$(var namespace)", name
        params = n.findall("param")
        files = [p.get("from") for p in params if p.get("from")]
        assert files == [f"$(find-pkg-share {pkg})/config/{name}.yaml"], (name, files)
        assert (ROOT / "src" / pkg / "config" / f"{name}.yaml").is_file()
        # the params file comes first, so the launch arguments override it
        assert params[0].get("from") == files[0]
        values = {p.get("name"): p.get("value") for p in params if p.get("name")}
        assert values == ({"model": models[name], "letters": "$(var letters)"} if name in models else {}), (name, values)
    used = set(re.findall(r"\$\(var (\w+)\)", LAUNCH.read_text()))
    assert used == set(args)


def test_launch_file_is_installed_by_colcon():
    subprocess.run([str(ROOT / "scripts" / "build_ws.sh")], check=True, cwd=ROOT)  # skipped when up to date
    installed = install_dir() / "pcaif_graph" / "share" / "pcaif_graph" / "launch" / "pcaif.launch.xml"
    assert installed.is_file(), installed
    assert installed.read_text() == LAUNCH.read_text()


def _running(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.graph
def test_ros2_launch_runs_the_file_and_a_goal_writes_a_letter():
    """`scripts/ros2 launch pcaif_graph pcaif.launch.xml letters:=abc` starts the four nodes and the
    episode server from the install space; a goal of the write action succeeds; Ctrl-C stops every
    node it started (exit 0, none left running)."""
    subprocess.run([str(ROOT / "scripts" / "build_ws.sh")], check=True, cwd=ROOT)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id()), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    launch = subprocess.Popen([ROS2, "launch", "pcaif_graph", "pcaif.launch.xml", "letters:=abc"], env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(iter(launch.stdout.readline, "")), daemon=True)
    reader.start()
    try:
        want = sorted([f"/pcaif/{n}" for n in NODES] + ["/pcaif/episode_server"])
        deadline = time.monotonic() + 90
        while subprocess.run([ROS2, "node", "list"], env=env, capture_output=True, text=True).stdout.split() != want:
            assert launch.poll() is None, "".join(lines)
            assert time.monotonic() < deadline, "".join(lines)
        goal = subprocess.run([ROS2, "action", "send_goal", "/pcaif/write", "pcaif_interfaces/action/WriteLetter",
                               "{letter: c, steps: 15}"], env=env, capture_output=True, text=True, timeout=120)
        assert goal.returncode == 0 and goal.stdout.rstrip().endswith("SUCCEEDED"), goal.stdout + goal.stderr
    finally:
        os.killpg(launch.pid, signal.SIGINT)
        code = launch.wait(60)
        reader.join(10)
    out = "".join(lines)
    assert code == 0, out
    pids = [int(p) for p in re.findall(r"process started with pid \[(\d+)\]", out)]
    assert len(pids) == len(NODES) + 1, out
    assert not [p for p in pids if _running(p)], out
    assert "[arm_sim_node-4]" in out and "[episode_server-5]" in out


@pytest.mark.parametrize("args, message", [
    (["pcaif_graph", "pcaif.launch.xml", "letterz:=abc"], "pcaif.launch.xml has no argument letterz; its arguments: "
                                                         "namespace (default '/pcaif'), letters (default ''), "),
    (["pcaif_graph", "nope.launch.xml"], "file 'nope.launch.xml' was not found in the share directory of package "
                                         "'pcaif_graph'"),
    (["no_such_pkg", "x.launch.xml"], "package 'no_such_pkg' not found in "),
    (["pcaif_graph", "pcaif.launch.xml", "letters"], "launch arguments are name:=value, got 'letters'"),
])
def test_ros2_launch_refuses_bad_arguments_before_starting_anything(args, message):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id()), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    r = subprocess.run([ROS2, "launch", *args], env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and message in r.stderr, r.stderr
    assert "process started" not in r.stdout and "Traceback" not in r.stderr
