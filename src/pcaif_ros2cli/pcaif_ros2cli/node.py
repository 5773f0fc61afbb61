"""``ros2 node list`` and ``ros2 node info /ns/name``, as the real verbs: hidden nodes (a name
starting with '_', such as this CLI's own) only with ``-a`` / ``--include-hidden``."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterable, Sequence

from rclpy.action import (
    get_action_client_names_and_types_by_node,
    get_action_server_names_and_types_by_node,
)
from rclpy.node import Node

from pcaif_ros2cli.direct import CliError, DirectNode, Verbs, add_direct_node_arguments

__all__ = ["add_verbs", "node_names", "list_main", "info_main"]

HIDDEN_PREFIX = "_"


def _hidden(name: str) -> bool:
    return any(part.startswith(HIDDEN_PREFIX) for part in name.split("/"))


def node_names(node: Node, include_hidden: bool = False) -> list[str]:
    """Fully qualified names of the nodes of the graph (duplicates kept)."""
    return [ns + ("" if ns.endswith("/") else "/") + name for name, ns in node.get_node_names_and_namespaces()
            if include_hidden or (name and not name.startswith(HIDDEN_PREFIX))]


def list_main(args: argparse.Namespace, ros_args: Sequence[str]) -> int:
    with DirectNode(args, ros_args) as node:
        names = sorted(node_names(node, args.all))
    if args.count_nodes:
        print(len(names))
    elif names:
        if len(set(names)) < len(names):
            print("WARNING: Be aware that there are nodes in the graph that share an exact name, which can have "
                  "unintended side effects.", file=sys.stderr)
        print(*names, sep="\n")
    return 0


def _section(title: str, names_and_types: Iterable[tuple[str, list[str]]], include_hidden: bool) -> None:
    print(f"  {title}:")
    print(*[f"    {n}: {', '.join(t)}" for n, t in names_and_types if include_hidden or not _hidden(n)], sep="\n")


def info_main(args: argparse.Namespace, ros_args: Sequence[str]) -> int:
    """The node's subscribers, publishers, service servers and clients, action servers and clients."""

    full = args.node_name if args.node_name.startswith("/") else "/" + args.node_name
    ns, name = full.rsplit("/", 1)
    ns = ns or "/"
    cli = DirectNode(args, ros_args)
    with cli as node:
        count = cli.discover(lambda: node_names(node, args.include_hidden).count(full)) or 0
        if count == 0:
            raise CliError(f"Unable to find node '{args.node_name}'")
        if count > 1:
            print(f'There are {count} nodes in the graph with the exact name "{args.node_name}". '
                  "You are seeing information about only one of them.", file=sys.stderr)
        print(args.node_name)
        hidden = args.include_hidden
        _section("Subscribers", node.get_subscriber_names_and_types_by_node(name, ns), hidden)
        _section("Publishers", node.get_publisher_names_and_types_by_node(name, ns), hidden)
        _section("Service Servers", node.get_service_names_and_types_by_node(name, ns), hidden)
        _section("Service Clients", node.get_client_names_and_types_by_node(name, ns), hidden)
        _section("Action Servers", get_action_server_names_and_types_by_node(node, name, ns), hidden)
        _section("Action Clients", get_action_client_names_and_types_by_node(node, name, ns), hidden)
    return 0


def add_verbs(sub: Verbs) -> None:
    p = sub.add_parser("list", help="Output a list of available nodes", description="Output a list of available nodes")
    p.add_argument("-a", "--all", action="store_true", help="Display all nodes even hidden ones")
    p.add_argument("-c", "--count-nodes", action="store_true", help="Only display the number of nodes discovered")
    add_direct_node_arguments(p)
    p.set_defaults(main=list_main)
    p = sub.add_parser("info", help="Output information about a node", description="Output information about a node")
    p.add_argument("node_name", help="Node name to request information")
    p.add_argument("--include-hidden", action="store_true",
                   help="Display hidden topics, services, and actions as well")
    add_direct_node_arguments(p)
    p.set_defaults(main=info_main)


