"""Small stand-ins for the ros2 CLI verbs this project needs (the ros2 CLI is not in the PyPI
wheels): ``topic list`` and ``topic echo``. Used by ``scripts/ros2``."""

from __future__ import annotations

import argparse
import array
import importlib
import os
import sys
import time
from collections.abc import Sequence
from typing import Any

import yaml
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from pcaif_ros.process import RosProcess
from pcaif_ros2cli.direct import settled_graph, split_ros_args

# `topic list` is the whole graph: it waits longer than a lost endpoint announcement takes to come
# again (Fast DDS resends after its next heartbeat, 3 s); with 1.5 s, 1 of 10 calls listed 21 of 28
# topics on this loaded 2-core machine
LIST_SETTLE_S = 3.2

__all__ = ["list_main", "echo_main", "to_yaml"]


def _init(args: Sequence[str]) -> tuple[RosProcess, Node]:
    """The tool's process (:mod:`pcaif_ros.process`: SIGINT / SIGTERM end its loops) and node."""
    proc = RosProcess(args, watch_parent=False)
    return proc, proc.node(f"_ros2cli_{os.getpid()}")  # hidden, as the real CLI's node: not in `ros2 node list`


def list_main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="ros2 topic list", description="Output a list of available topics")
    p.add_argument("-t", "--show-types", action="store_true", help="Additionally show the topic type")
    p.add_argument("-c", "--count-topics", action="store_true", help="Only display the number of topics discovered")
    p.add_argument("--wait", type=float, default=0.5, help="seconds of discovery at least, before the list counts as "
                   f"settled once it stayed the same for {LIST_SETTLE_S} s (default 0.5)")
    own, ros_args = split_ros_args(argv or [])
    a = p.parse_args(own)
    proc, node = _init(ros_args)
    try:
        found = settled_graph(node, a.wait, lambda: proc.spin_once(0.05), settle=LIST_SETTLE_S)
        if a.count_topics:
            print(len(found))
        for name, types in ([] if a.count_topics else found):
            print(f"{name} [{', '.join(types)}]" if a.show_types else name)
    finally:
        proc.close()
    return 0


def to_yaml(msg: Any) -> str:
    """YAML of a message (what ``ros2 topic echo`` prints)."""

    def conv(v: Any) -> Any:
        if hasattr(v, "get_fields_and_field_types"):
            return {k: conv(getattr(v, k)) for k in v.get_fields_and_field_types()}
        if isinstance(v, (list, tuple)):
            return [conv(x) for x in v]
        if isinstance(v, array.array):
            return v.tolist()
        if hasattr(v, "tolist"):
            return v.tolist()
        return v

    return yaml.safe_dump(conv(msg), sort_keys=False, allow_unicode=True)


def echo_main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="ros2 topic echo", description="print the messages of a topic")
    p.add_argument("topic")
    p.add_argument("type", nargs="?", help="message type, e.g. geometry_msgs/msg/PointStamped (default: discovered)")
    p.add_argument("--once", action="store_true", help="print one message and exit")
    p.add_argument("-n", "--count", type=int, default=0, help="exit after N messages")
    p.add_argument("--timeout", type=float, default=0.0, help="give up after this many seconds (0: never)")
    p.add_argument("--best-effort", action="store_true", help="best-effort subscription (default reliable)")
    own, ros_args = split_ros_args(argv or [])
    a = p.parse_args(own)
    proc, node = _init(ros_args)
    count = 1 if a.once else a.count
    seen = 0
    t0 = time.monotonic()
    try:
        type_ = a.type
        while type_ is None and not proc.stopping:
            for name, types in node.get_topic_names_and_types():
                if name == a.topic and types:
                    type_ = types[0]
            if type_ is None:
                if a.timeout and time.monotonic() - t0 > a.timeout:
                    print(f"ros2 topic echo: topic {a.topic} not found within {a.timeout} s", file=sys.stderr)
                    return 1
                proc.spin_once(0.1)
        if type_ is None:  # stopped by Ctrl-C / SIGTERM while waiting for the topic
            return 0 if not count else 1
        pkg, _, name = type_.replace("/msg/", "//").partition("//")
        try:
            cls = getattr(importlib.import_module(f"{pkg}.msg"), name)
        except (ImportError, AttributeError):
            print(f"ros2 topic echo: unknown message type {type_}", file=sys.stderr)
            return 1
        qos = QoSProfile(depth=100)
        qos.reliability = ReliabilityPolicy.BEST_EFFORT if a.best_effort else ReliabilityPolicy.RELIABLE

        def cb(msg: Any) -> None:
            nonlocal seen
            seen += 1
            sys.stdout.write(to_yaml(msg) + "---\n")
            sys.stdout.flush()

        node.create_subscription(cls, a.topic, cb, qos)
        left = (lambda: a.timeout - (time.monotonic() - t0)) if a.timeout else (lambda: None)
        proc.spin(until=lambda: bool(count and seen >= count), timeout=left())  # or Ctrl-C / SIGTERM
    except ExternalShutdownException:
        pass
    finally:
        proc.close()
    return 0 if (not count or seen >= count) else 1
