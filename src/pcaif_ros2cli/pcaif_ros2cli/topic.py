"""``ros2 topic``: ``info [-v]`` here; ``pub`` (pub.py), ``hz`` (hz.py); ``list`` and ``echo`` are
the project's first stand-ins (pcaif_ros2cli.tools)."""

from __future__ import annotations

import argparse
from collections.abc import Sequence

from rclpy.topic_endpoint_info import TopicEndpointInfo

import pcaif_ros2cli.hz as hz
import pcaif_ros2cli.pub as pub
from pcaif_ros2cli.direct import CliError, DirectNode, Verbs, add_direct_node_arguments

__all__ = ["add_verbs", "info_main", "TOOLS"]

UNKNOWN_NODE = "_NODE_NAME_UNKNOWN_"  # rmw's name for a node not discovered (yet)


def _add_info_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("topic_name", help="Name of the ROS topic to get info (e.g. '/chatter')")
    p.add_argument("--verbose", "-v", action="store_true",
                   help="Prints detailed information like the node name, node namespace, topic type, topic type "
                        "hash, GUID, and QoS Profile of the publishers and subscribers to this topic")
    add_direct_node_arguments(p)


def info_main(args: argparse.Namespace, ros_args: Sequence[str]) -> int:
    """Type, Publisher count, Subscription count; with -v every endpoint (rclpy's TopicEndpointInfo
    text: node, type, type hash, endpoint type, GID, QoS profile)."""
    cli = DirectNode(args, ros_args)
    with cli as node:
        name = args.topic_name
        types = cli.discover(lambda: dict(node.get_topic_names_and_types()).get(name))
        if types is None:
            raise CliError(f"Unknown topic '{name}'")
        if not args.verbose:
            print(f"Type: {types[0] if len(types) == 1 else types}")
            print(f"Publisher count: {node.count_publishers(name)}")
            print(f"Subscription count: {node.count_subscribers(name)}")
            return 0

        def endpoints() -> tuple[list[TopicEndpointInfo], list[TopicEndpointInfo]] | None:
            """Publishers and subscriptions once every one is known with its node (an endpoint is
            discovered before the node that owns it is)."""
            pubs, subs = node.get_publishers_info_by_topic(name), node.get_subscriptions_info_by_topic(name)
            return None if any(e.node_name == UNKNOWN_NODE for e in pubs + subs) else (pubs, subs)

        pubs, subs = cli.discover(endpoints) or (node.get_publishers_info_by_topic(name),
                                                   node.get_subscriptions_info_by_topic(name))
        print(f"Type: {types[0] if len(types) == 1 else types}", end="\n\n")
        for title, infos in (("Publisher", pubs), ("Subscription", subs)):
            print(f"{title} count: {len(infos)}", end="\n\n")
            for endpoint in infos:
                print(endpoint, end="\n\n")
    return 0


def add_verbs(sub: Verbs) -> None:
    """The topic verbs as sub-parsers of ``sub``, each with ``main(args, ros_args)`` as default."""
    for verb, help_, module in (("pub", "Publish a message to a topic", pub),
                                ("hz", "Print the average publishing rate to screen", hz)):
        p = sub.add_parser(verb, help=help_, description=help_)
        module.add_arguments(p)
        p.set_defaults(main=module.main)
    p = sub.add_parser("info", help="Print information about a topic", description="Print information about a topic")
    _add_info_arguments(p)
    p.set_defaults(main=info_main)
    for verb, (_, help_) in TOOLS.items():  # listed for the help; run by pcaif_ros2cli.tools (see __init__)
        sub.add_parser(verb, help=help_)


# verb -> (its function in pcaif_ros2cli.tools, which parses its own arguments; help)
TOOLS = {"list": ("list_main", "Output a list of available topics"),
         "echo": ("echo_main", "Output messages from a topic")}
