"""The live view (``pcaif graph run --foxglove [PORT]``): the ``pcaif_viz`` bridge started as one
more process of the graph, serving every graph topic to the Foxglove app over WebSocket, and
subscribed to the graph's topics before the first episode. A bridge that cannot serve (the port is
in use, a bad address) exits at once with the reason, which the runner reports (exit 3)."""

from __future__ import annotations

import importlib.util

from pcaif_graph.client import GraphClient
from pcaif_graph.observer import start_observer
from pcaif_graph.processes import BRIDGE, GraphError, GraphProcesses, node_command
from pcaif_ros import topics
from pcaif_viz.defaults import DEFAULT_HOST, DEFAULT_PORT

__all__ = ["start_bridge"]


def start_bridge(procs: GraphProcesses, client: GraphClient, namespace: str, port: int = DEFAULT_PORT,
                 host: str = DEFAULT_HOST, prefer_install: bool = True) -> str:
    """Start the bridge (node ``pcaif_viz`` in ``namespace``) serving ``ws://host:port``; wait until
    it reads every topic of the graph; the URL."""
    pkg, exe, module = BRIDGE
    argv, where = node_command(pkg, exe, module, prefer_install=prefer_install)
    if where != "install" and importlib.util.find_spec(pkg) is None:
        raise GraphError("--foxglove needs the pcaif_viz package (its 'bridge' executable), which is not installed: "
                         "build ros_ws (scripts/build_ws.sh) or pip install -e src/pcaif_viz")
    ns = "/" + namespace.strip("/")
    names = [n for n, _ in topics.graph_topics(ns)]
    start_observer(procs, client, "pcaif_viz", argv + ["--ros-args", "-r", "__node:=pcaif_viz", "-r", f"__ns:={ns}",
                                                       "-p", f"namespace:={ns}", "-p", f"host:={host}",
                                                       "-p", f"port:={int(port)}"], where, names, "live view bridge")
    return f"ws://{host}:{int(port)}"
