"""``pcaif viz``: the live view's bridge for a graph that is already running (started by
``pcaif graph run``, a launch file or ``ros2 run``), in this process, until Ctrl-C. Exit status as
the bridge's (:mod:`pcaif_viz.bridge`): 0 stopped, 2 a bad option or the port cannot be bound."""

from __future__ import annotations

import argparse
import os
import sys

from pcaif_ros.argtypes import Registrar
from pcaif_viz.defaults import DEFAULT_HOST, DEFAULT_PORT

__all__ = ["register_commands", "add_arguments", "run"]


def register_commands(register: Registrar) -> None:
    register("viz", "serve a running graph's topics to the Foxglove app (live view over WebSocket)", add_arguments, run)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--namespace", default="/pcaif", help="the graph's namespace (/pcaif)")
    p.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"TCP port (default {DEFAULT_PORT}; 0: any free port)")
    p.add_argument("--host", default=DEFAULT_HOST,
                   help=f"address to bind ({DEFAULT_HOST}: this machine only; 0.0.0.0: every interface)")


def run(args: argparse.Namespace) -> int:
    from pcaif_viz.bridge import (  # lazy: rclpy and foxglove; pcaif loads this for every command
        BridgeError,
        BridgeSettings,
    )
    from pcaif_viz.bridge import run as run_bridge

    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    try:
        settings = BridgeSettings(namespace="/" + args.namespace.strip("/"), host=args.host, port=args.port)
    except BridgeError as exc:
        print(f"pcaif viz: error: {exc}", file=sys.stderr)
        return 2
    return run_bridge(None, settings)
