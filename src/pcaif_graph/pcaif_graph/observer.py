"""An observer process of the graph (the bag recorder, the live view's bridge): started beside the
nodes before the first episode, and waited for until it has subscribed to every topic it observes
and every node's writer of those topics has matched it (so it gets the first step's messages); it
is stopped after the nodes (so it gets their last ones too)."""

from __future__ import annotations

import time
from collections.abc import Sequence

from pcaif_graph.client import GraphClient
from pcaif_graph.processes import GraphError, GraphProcesses

__all__ = ["start_observer"]


def start_observer(procs: GraphProcesses, client: GraphClient, name: str, argv: list[str], where: str,
                   names: Sequence[str], what: str, timeout: float = 30.0) -> None:
    """Start ``argv`` as the graph's process ``name`` (its ROS node name too) and wait until it
    reads every topic of ``names``; a process that exits first raises :class:`NodeDied` with its
    log's end, one that does not subscribe within ``timeout`` s :class:`GraphError`."""
    before = client.endpoint_reports()
    procs.start_process(name, argv, where, stop_last=True)  # stopped after the nodes: it gets their last messages
    deadline = time.monotonic() + timeout
    observed = set(names)
    while True:
        procs.check_alive()
        unmatched = [n for n in names if not any(i.node_name == name
                                                 for i in client.node.get_subscriptions_info_by_topic(n))]
        # and every node's writer of an observed topic has matched the observer (its endpoint
        # report counts one reader more)
        now = client.endpoint_reports()
        unmatched += [f"{node}: {topic}" for node, ev in before.items() for topic, count in ev["publishers"].items()
                      if topic in observed and now.get(node, ev)["publishers"].get(topic, 0) < count + 1]
        if not unmatched:
            return
        if time.monotonic() > deadline:
            raise GraphError(f"the {what} did not subscribe within {timeout:.0f} s to: {', '.join(unmatched)}")
        client.spin_for(0.05)
