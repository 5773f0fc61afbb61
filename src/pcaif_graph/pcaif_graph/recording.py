"""The bag recorder (``pcaif_bag``'s ``recorder`` executable) started as one more process of the
graph, subscribed to the graph's topics before the first episode."""

from __future__ import annotations

import importlib.util
from collections.abc import Sequence
from pathlib import Path

from pcaif_graph.client import GraphClient
from pcaif_graph.observer import start_observer
from pcaif_graph.params_file import write_params
from pcaif_graph.processes import RECORDER, GraphError, GraphProcesses, node_command
from pcaif_ros import topics

__all__ = ["start_recorder"]


def start_recorder(procs: GraphProcesses, client: GraphClient, bag: str, namespace: str, prefer_install: bool,
                   keys: Sequence[str] | None = None) -> None:
    """Start the pcaif_bag recorder as one more process of the graph, recording the graph's topics
    (``keys``: only these topic keys) into the new rosbag2 folder ``bag`` (MCAP), and wait until
    it has subscribed to all of them."""
    pkg, exe, module = RECORDER
    argv, where = node_command(pkg, exe, module, prefer_install=prefer_install)
    if where != "install" and importlib.util.find_spec(pkg) is None:
        raise GraphError("--bag needs the pcaif_bag package (its 'recorder' executable), which is not installed: "
                         "build ros_ws (scripts/build_ws.sh) or pip install -e src/pcaif_bag")
    if Path(bag).exists():
        raise GraphError(f"--bag {bag}: exists already; the recorder never overwrites a bag")
    if keys is None:
        names = [n for n, _ in topics.graph_topics(namespace)]
    else:
        names = [topics.resolve(topics.topic(k).name, namespace) for k in keys]
    pfile = write_params(procs.log_dir / "recorder_params.yaml",
                         {"pcaif_recorder": {"output": str(Path(bag).resolve()), "storage": "mcap", "topics": names}}, "")
    start_observer(procs, client, "pcaif_recorder", argv + ["--ros-args", "-r", "__node:=pcaif_recorder",
                                                            "--params-file", str(pfile)], where, names, "recorder")
