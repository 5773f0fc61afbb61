"""What every verb of the stand-in shares, as ros2cli's ``DirectNode`` (there is no daemon): a
hidden node ``_ros2cli_<pid>`` in the project's process harness (:mod:`pcaif_ros.process`) that
spins ``--spin-time`` seconds for discovery, and on until the graph it sees stayed the same for
:data:`SETTLE_S` s, before the verb looks at the graph; the ``--ros-args`` split, message classes
from their names, and the error a verb ends with (one line on stderr, exit 1, as ros2cli does with
a verb's returned message)."""

from __future__ import annotations

import argparse
import importlib
import os
import time
from collections.abc import Callable, Sequence
from typing import Any, Protocol, TypeVar

from rclpy.expand_topic_name import expand_topic_name
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future

from pcaif_ros.process import STOP_SIGNAL, RosArgumentsError, RosProcess

__all__ = ["SETTLE_S", "settled_graph", "CliError", "Verbs", "DirectNode", "add_direct_node_arguments", "split_ros_args", "get_message",
           "message_class_of_topic", "positive_int", "positive_float", "nonnegative_int"]

T = TypeVar("T")
N = TypeVar("N", int, float)

DEFAULT_SPIN_TIME = 0.5  # ros2cli.node.direct.DEFAULT_TIMEOUT
# There is no daemon holding the graph, so what a verb sees is what this node discovered in
# --spin-time (as the real CLI with --no-daemon); a verb looking for a named node or topic goes on
# discovering until it is there, for at most LOOKUP_TIMEOUT s more, before it calls it unknown.
LOOKUP_TIMEOUT = 5.0
NODE_NAME_PREFIX = "_ros2cli"  # rclpy's HIDDEN_NODE_PREFIX + 'ros2cli', as ros2cli names its node


class Verbs(Protocol):
    """What a verb module's ``add_verbs`` adds its verbs to (argparse's sub-parsers)."""

    def add_parser(self, name: str, **kwargs: Any) -> argparse.ArgumentParser: ...


class CliError(Exception):
    """A verb's failure: its message is printed on one line to stderr and the exit status is 1."""


def split_ros_args(argv: Sequence[str]) -> tuple[list[str], list[str]]:
    """(the verb's arguments, ``--ros-args ...`` for rclpy.init)."""
    argv = list(argv)
    if "--ros-args" in argv:
        i = argv.index("--ros-args")
        return argv[:i], argv[i:]
    return argv, []


def _checked(convert: Callable[[str], N], ok: Callable[[N], bool], message: str) -> Callable[[str], N]:
    """An argparse type: ``convert`` the text, refuse values ``ok`` rejects with ``message``."""
    def parse(text: str) -> N:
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


def settled_graph(node: Node, wait: float, spin: Callable[[], None], settle: float = SETTLE_S, alone: float = ALONE_S,
                  limit: float = 10.0) -> list[tuple[str, list[str]]]:
    """The topics (with their types) of the graph once discovery has settled: after at least
    ``wait`` s, when neither the topics nor the nodes changed for ``settle`` s, and, while no other
    node is seen, not before ``alone`` s (a loaded machine may take over a second to answer a new
    participant); at most ``limit`` s in all. There is no daemon that holds the graph, so each call
    discovers it anew; a fixed wait listed a part of it on a busy machine (22, 27 and 2 topics in
    three calls). ``spin()`` spins the node's process a little."""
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
    discovery, in a process of the project's harness (:class:`pcaif_ros.process.RosProcess`: a
    context of its own, its executor, closed on exit). A verb spins it with :meth:`spin_once` /
    :meth:`spin_until` and checks :meth:`ok`."""

    def __init__(self, args: argparse.Namespace, ros_args: Sequence[str] = (), node_name: str | None = None,
                 signals: bool = True) -> None:
        """``signals=True``: rclpy's signal handlers (a Ctrl-C ends the verb: rclpy shuts the context
        down); ``False``: the process's own handler only notes a Ctrl-C, and :meth:`spin_once` /
        :meth:`spin_until` raise it as KeyboardInterrupt between rclpy calls, never inside one (where
        rclpy's executor would keep it in a task's future, losing it), the node staying usable, e.g.
        to cancel a goal."""
        self.interruptible = not signals
        try:
            self.process = RosProcess(["ros2", *ros_args], signals="rclpy" if signals else True,
                                      watch_parent=False)
        except RosArgumentsError as exc:
            raise CliError(str(exc)) from None
        self.node = self.process.add(Node(
            node_name or f"{NODE_NAME_PREFIX}_{os.getpid()}", context=self.process.context,
            start_parameter_services=False,
            parameter_overrides=[Parameter("use_sim_time", value=bool(getattr(args, "use_sim_time", False)))]))
        settled_graph(self.node, max(0.0, float(getattr(args, "spin_time", DEFAULT_SPIN_TIME))), self.spin_once)
        self.deadline = time.monotonic() + LOOKUP_TIMEOUT

    def spin_once(self, timeout: float = 0.05) -> None:
        self._interrupt_if_signalled()
        self.process.spin_once(timeout)
        self._interrupt_if_signalled()

    def spin_until(self, future: Future, timeout: float | None = None) -> None:
        """Spin until ``future`` is done (or ``timeout`` s, or the process is stopping)."""
        self.process.spin(until=future.done, timeout=timeout, period=0.05)
        self._interrupt_if_signalled()

    def _interrupt_if_signalled(self) -> None:
        if self.interruptible and self.process.stopping == STOP_SIGNAL:
            self.process.clear_stop(STOP_SIGNAL)  # one Ctrl-C, one interrupt: the verb goes on spinning after it
            raise KeyboardInterrupt

    def ok(self) -> bool:
        """The process is not stopping (its context is up)."""
        return self.process.stopping is None

    def discover(self, found: Callable[[], T | None]) -> T | None:
        """Spin until ``found()`` returns something true (returned), or None at the deadline."""
        while True:
            result = found()
            if result or time.monotonic() >= self.deadline:
                return result or None
            self.spin_once(0.05)

    def __enter__(self) -> Node:
        return self.node

    def __exit__(self, *exc: object) -> None:
        self.process.close()


def get_message(identifier: str) -> Any:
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


def message_class_of_topic(node: Node, topic: str) -> Any:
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
