"""What every verb of the stand-in shares, as ros2cli's ``DirectNode`` (there is no daemon): a
hidden node ``_ros2cli_<pid>`` that spins ``--spin-time`` seconds for discovery, and on until the
graph it sees stayed the same for :data:`SETTLE_S` s, before the verb looks at the graph, the ``--ros-args`` split, message classes from their names, and the error a
verb ends with (one line on stderr, exit 1, as ros2cli does with a verb's returned message)."""

from __future__ import annotations

import argparse
import importlib
import os
import time
from collections.abc import Sequence

import rclpy
from rclpy.expand_topic_name import expand_topic_name
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

__all__ = ["SETTLE_S", "settled_graph", "CliError", "DirectNode", "add_direct_node_arguments", "split_ros_args", "get_message",
           "message_class_of_topic", "positive_int", "positive_float", "nonnegative_int"]

DEFAULT_SPIN_TIME = 0.5  # ros2cli.node.direct.DEFAULT_TIMEOUT
# There is no daemon holding the graph, so what a verb sees is what this node discovered in
# --spin-time (as the real CLI with --no-daemon); a verb looking for a named node or topic goes on
# discovering until it is there, for at most LOOKUP_TIMEOUT s more, before it calls it unknown.
LOOKUP_TIMEOUT = 5.0
NODE_NAME_PREFIX = "_ros2cli"  # rclpy's HIDDEN_NODE_PREFIX + 'ros2cli', as ros2cli names its node


class CliError(Exception):
    """A verb's failure: its message is printed on one line to stderr and the exit status is 1."""


def split_ros_args(argv: Sequence[str]) -> tuple[list[str], list[str]]:
    """(the verb's arguments, ``--ros-args ...`` for rclpy.init)."""
    argv = list(argv)
    if "--ros-args" in argv:
        i = argv.index("--ros-args")
        return argv[:i], argv[i:]
    return argv, []


def _checked(convert, ok, message: str):
    """An argparse type: ``convert`` the text, refuse values ``ok`` rejects with ``message``."""
    def parse(text: str):
        value = convert(text)
        if not ok(value):
            raise argparse.ArgumentTypeError(message)
        return value
    return parse


positive_int = _checked(int, lambda v: v > 0, "Value must be positive")
positive_float = _checked(float, lambda v: v > 0, "Value must be positive")
nonnegative_int = _checked(int, lambda v: v >= 0, "Value must be positive or zero")


def add_direct_node_arguments(parser: argparse.ArgumentParser, daemon: bool = True) -> None:
    parser.add_argument("--spin-time", type=float, default=DEFAULT_SPIN_TIME,
                        help="Spin time in seconds to wait for discovery (only applies when not using an "
                             "already running daemon)")
    parser.add_argument("-s", "--use-sim-time", action="store_true", help="Enable ROS simulation time")
    if daemon:  # this stand-in never has a daemon: accepted for compatibility
        parser.add_argument("--no-daemon", action="store_true", help="Do not spawn nor use an already running daemon")


SETTLE_S = 1.5  # discovery has settled when the graph looked the same for this long
ALONE_S = 4.0  # ... and, while this node sees no other node, at least this long (an empty graph; a lost
# first answer of a peer comes again with its next announcement, every 3 s with Fast DDS)


def settled_graph(node, wait: float, settle: float = SETTLE_S, alone: float = ALONE_S, limit: float = 10.0,
                  spin=None):
    """The topics (with their types) of the graph once discovery has settled: after at least
    ``wait`` s, when neither the topics nor the nodes changed for ``settle`` s, and, while no other
    node is seen, not before ``alone`` s (a loaded machine may take over a second to answer a new
    participant); at most ``limit`` s in all. There is no daemon that holds the graph, so each call
    discovers it anew; a fixed wait listed a part of it on a busy machine (22, 27 and 2 topics in
    three calls). ``spin()`` spins the node's executor a little (default: ``rclpy.spin_once``)."""
    spin = spin or (lambda: rclpy.spin_once(node, timeout_sec=0.05))
    t0 = time.monotonic()
    last, since = None, t0
    me = (node.get_name(), node.get_namespace())
    while True:
        now = time.monotonic()
        nodes = sorted(node.get_node_names_and_namespaces())
        seen = (sorted(node.get_topic_names_and_types()), nodes)
        if seen != last:
            last, since = seen, now
        others = [n for n in nodes if n != me]
        if now - t0 >= wait and now - since >= settle and (others or now - t0 >= alone):
            return seen[0]
        if now - t0 >= limit:
            return seen[0]
        spin()


class DirectNode:
    """``with DirectNode(args, ros_args) as node:`` a hidden node, after ``args.spin_time`` s of
    discovery; shut down on exit."""

    def __init__(self, args, ros_args: Sequence[str] = (), node_name: str | None = None,
                 signals: bool = True) -> None:
        """``signals=False``: rclpy installs no signal handler (a Ctrl-C is a KeyboardInterrupt and
        the node stays usable, e.g. to cancel a goal)."""
        self._rclpy = rclpy
        rclpy.init(args=["ros2", *ros_args],
                   signal_handler_options=SignalHandlerOptions.ALL if signals else SignalHandlerOptions.NO)
        self.node = rclpy.create_node(
            node_name or f"{NODE_NAME_PREFIX}_{os.getpid()}", start_parameter_services=False,
            parameter_overrides=[Parameter("use_sim_time", value=bool(getattr(args, "use_sim_time", False)))])
        settled_graph(self.node, max(0.0, float(getattr(args, "spin_time", DEFAULT_SPIN_TIME))))
        self.deadline = time.monotonic() + LOOKUP_TIMEOUT

    def discover(self, found):
        """Spin until ``found()`` returns something true (returned), or None at the deadline."""
        while True:
            result = found()
            if result or time.monotonic() >= self.deadline:
                return result or None
            self._rclpy.spin_once(self.node, timeout_sec=0.05)

    def __enter__(self):
        return self.node

    def __exit__(self, *exc) -> None:
        self.node.destroy_node()
        self._rclpy.try_shutdown()


def get_message(identifier: str):
    """The message class of 'pkg/msg/Name' (or 'pkg/Name'), as rosidl_runtime_py.utilities.get_message."""
    parts = identifier.split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or not all(parts) or parts[1] != "msg":
        raise ValueError(f"Invalid message type '{identifier}'")
    try:
        cls = getattr(importlib.import_module(f"{parts[0]}.msg"), parts[2])
    except (ImportError, AttributeError):
        raise ValueError(f"Unknown message type '{identifier}'") from None
    if not hasattr(cls, "get_fields_and_field_types"):
        raise ValueError(f"Expected the full name of a message, got '{identifier}'")
    return cls


def message_class_of_topic(node, topic: str):
    """The message class of a topic the graph knows, None if it is not known (yet)."""

    try:
        name = expand_topic_name(topic, node.get_name(), node.get_namespace())
    except ValueError as exc:
        raise CliError(str(exc)) from None
    for n, types in node.get_topic_names_and_types():
        if n == name:
            if len(types) > 1:
                raise CliError(f"Cannot echo topic '{topic}', as it contains more than one type: [{', '.join(types)}]")
            try:
                return get_message(types[0])
            except ValueError:
                raise CliError(f"The message type '{types[0]}' is invalid") from None
    return None
