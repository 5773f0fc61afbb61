"""launch/pcaif.launch.xml of pcaif_graph (for ``ros2 launch`` on a full ROS 2 install, which is
not installable here): parsed as XML and checked against the launcher's own node table, and found
in the colcon install space."""

from __future__ import annotations

import re
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

from pcaif_graph.processes import NODES, install_dir
from pcaif_ros import topics

ROOT = Path(__file__).resolve().parents[1]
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
    assert {n.get("name"): (n.get("pkg"), n.get("exec")) for n in nodes} == NODES
    assert len(nodes) == len(NODES)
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
