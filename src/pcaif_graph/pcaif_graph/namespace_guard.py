"""Before a graph starts: is its namespace already used by another graph of the same ROS domain?
Two graphs in one namespace would share ``episode/start`` and every step topic, so ``pcaif graph
run`` refuses to start (exit status 5) and names ``--namespace``. A runner on this machine is
known by its lease (:mod:`~pcaif_graph.namespace_lease`), anything else by discovery."""

from __future__ import annotations

import os
import time
from collections.abc import Sequence

from rclpy.node import Node

from pcaif_graph.client import GraphClient
from pcaif_graph.namespace_lease import NamespaceLease, lease_namespace
from pcaif_graph.preflight import DISCOVERY_WAIT
from pcaif_graph.processes import OBSERVER_NODES, GraphError
from pcaif_ros import topics

__all__ = ["NAMESPACE_IN_USE", "NamespaceInUse", "graph_in_namespace", "refuse_if_in_use", "DISCOVERY_WAIT"]

NAMESPACE_IN_USE = 5  # exit status of pcaif graph run when its namespace is taken
UNKNOWN_NODE = "_NODE_NAME_UNKNOWN_"  # rmw's node name of an endpoint whose node is not discovered yet


SETTLE = 1.0  # s the discovered graph must stay unchanged before "nothing there" is believed
MAX_EXTRA = 10.0  # s of discovery past ``wait`` at most, while what is discovered keeps changing


def _snapshot(node: Node) -> tuple[tuple[tuple[str, str], ...], tuple[tuple[str, int, int], ...]]:
    """What discovery knows of the whole domain now: the nodes, and the topics with their numbers
    of publishers and subscribers (a change means discovery is still under way)."""
    topics_ = tuple(sorted((t, node.count_publishers(t), node.count_subscribers(t))
                           for t, _ in node.get_topic_names_and_types()))
    return tuple(sorted(node.get_node_names_and_namespaces())), topics_


def graph_in_namespace(client: GraphClient, wait: float, peers: Sequence[str] = ()) -> list[str]:
    """What of a graph already uses ``client``'s namespace in its ROS domain: nodes in the
    namespace other than the client, publishers of ``episode/begin`` (an arm), subscribers of
    ``episode/start``, another publisher of ``episode/start`` (a runner). Observers (a recorder,
    the live view's bridge: :data:`~pcaif_graph.processes.OBSERVER_NODES`) are not a graph. It
    returns as soon as something is seen; [] only after ``wait`` seconds of discovery *and* once
    discovery has settled: nothing it knows of the domain (nodes, endpoints) changed for
    :data:`SETTLE` s (at most :data:`MAX_EXTRA` s more), so a node whose endpoints are still being
    discovered on a loaded machine is waited for.

    ``peers``: nodes of this graph that run elsewhere (``pcaif graph run --nodes``, another host):
    they are expected, and so are the begin publisher and start subscribers they bring; another
    node or another runner still counts."""
    ns = client.namespace.rstrip("/")
    start, begin = (f"{ns}/{topics.topic(k).name}" for k in ("start", "begin"))
    node = client.node
    me = f"{ns}/{node.get_name()}"
    t0 = time.monotonic()
    deadline, hard = t0 + wait, t0 + wait + MAX_EXTRA
    last, changed = None, t0
    while True:
        now = time.monotonic()
        snap = _snapshot(node)
        if snap != last:
            last, changed = snap, now
        late = now >= hard or (now >= deadline and now - changed >= SETTLE)
        names = sorted(f"{n_ns.rstrip('/')}/{n}" for n, n_ns in snap[0]
                       if n_ns == client.namespace and n not in OBSERVER_NODES)
        if me in names:
            names.remove(me)  # this runner (another runner of the same name stays listed)
        found = [f"node {n}" for n in names if n not in {f"{ns}/{p}" for p in peers}]
        if node.count_publishers(begin) > int("arm_sim" in peers):
            found.append(f"{node.count_publishers(begin)} publisher(s) of {begin}")
        readers = [i.node_name for i in node.get_subscriptions_info_by_topic(start) if i.node_name not in OBSERVER_NODES]
        # an endpoint is seen before its node's name (DDS discovery, then ROS's): wait for the name
        undecided = bool(readers) and all(n == UNKNOWN_NODE for n in readers) and now < hard and not peers
        if readers and not undecided and not peers:
            found.append(f"{len(readers)} subscriber(s) of {start} ({', '.join(sorted(set(readers)))})")
        if node.count_publishers(start) > 1:
            found.append(f"{node.count_publishers(start) - 1} other publisher(s) of {start}")
        if (found and not undecided) or (late and not undecided):
            return found
        client.spin_for(0.05)


class NamespaceInUse(GraphError):
    """Another graph uses the namespace (the message names what was seen and ``--namespace``)."""


def refuse_if_in_use(client: GraphClient, wait: float, peers: Sequence[str] = (),
                     holder: str = "pcaif graph run") -> NamespaceLease | None:
    """Raise :class:`NamespaceInUse` when another runner on this machine holds the namespace's lease
    (:mod:`~pcaif_graph.namespace_lease`) or :func:`graph_in_namespace` finds a graph; else the
    lease, which the caller keeps until its graph has stopped (``wait`` ≤ 0: no check, no lease)."""
    if wait <= 0:
        return None
    lease = lease_namespace(client.context.get_domain_id(), client.namespace, holder)
    held = None if isinstance(lease, str) else lease
    if held is None:
        found = [f"its lease ({lease})"]
    else:
        found = graph_in_namespace(client, wait, peers)
        if found:
            held.release()
    if found:
        raise NamespaceInUse(
            f"a graph already runs in the namespace {client.namespace} of this ROS domain "
            f"(ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID', '0')}): {'; '.join(found)}. Start this one beside "
            "it with --namespace /OTHER (or in another ROS_DOMAIN_ID), or stop the other one first")
    return held
