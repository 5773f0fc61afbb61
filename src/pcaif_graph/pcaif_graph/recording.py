"""The bag recorder (``pcaif_bag``'s ``recorder`` executable) started as one more process of the
graph, subscribed to the graph's topics before the first episode."""

from __future__ import annotations

import importlib.util
import time
from pathlib import Path
from typing import Optional, Sequence

from pcaif_ros import topics

from pcaif_graph.client import GraphClient
from pcaif_graph.params_file import write_params
from pcaif_graph.processes import RECORDER, GraphError, GraphProcesses, node_command

__all__ = ["start_recorder"]


def start_recorder(procs: GraphProcesses, client: "GraphClient", bag: str, namespace: str, prefer_install: bool,
                   keys: Optional[Sequence[str]] = None) -> None:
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
    before = client.endpoint_reports()
    procs.start_process("pcaif_recorder", argv + ["--ros-args", "-r", "__node:=pcaif_recorder",
                                                  "--params-file", str(pfile)], where, stop_last=True)
    deadline = time.monotonic() + 30.0
    recorded = set(names)
    while True:
        procs.check_alive()
        unmatched = [n for n in names if not any(i.node_name == "pcaif_recorder"
                                                 for i in client.node.get_subscriptions_info_by_topic(n))]
        # and every node's writer of a recorded topic has matched the recorder (its endpoint
        # report counts one reader more), so the first messages are recorded too
        now = client.endpoint_reports()
        unmatched += [f"{node}: {topic}" for node, ev in before.items() for topic, count in ev["publishers"].items()
                      if topic in recorded and now.get(node, ev)["publishers"].get(topic, 0) < count + 1]
        if not unmatched:
            return
        if time.monotonic() > deadline:
            raise GraphError(f"the recorder did not subscribe within 30 s to: {', '.join(unmatched)}")
        client.spin_for(0.05)
