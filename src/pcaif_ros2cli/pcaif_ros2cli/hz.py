"""``ros2 topic hz``: the average publishing rate of a topic, printed about once a second until
Ctrl-C as the real verb does (``average rate: R`` then ``min / max / std dev`` of the intervals and
the window), over the last ``--window`` intervals (default 10000). It subscribes best effort
(``sensor_data``), which matches reliable and best-effort publishers alike."""

from __future__ import annotations

import argparse
import math
import signal
from collections.abc import Callable, Sequence
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.qos import qos_profile_sensor_data

from pcaif_ros2cli.direct import (
    CliError,
    DirectNode,
    add_direct_node_arguments,
    message_class_of_topic,
    positive_int,
)

__all__ = ["add_arguments", "main", "RateMeter"]

DEFAULT_WINDOW_SIZE = 10000


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("topic_name", help="Name of the ROS topic to listen to (e.g. '/chatter')")
    p.add_argument("--window", "-w", dest="window_size", type=positive_int, default=DEFAULT_WINDOW_SIZE,
                   metavar="WINDOW",
                   help=f"window size, in # of messages, for calculating rate (default: {DEFAULT_WINDOW_SIZE})")
    p.add_argument("--filter", dest="filter_expr", default=None, metavar="EXPR",
                   help="only measure messages matching the specified Python expression (of m, the message)")
    p.add_argument("--wall-time", dest="use_wtime", action="store_true",
                   help="calculates rate using wall time which can be helpful when clock is not published "
                        "during simulation")
    add_direct_node_arguments(p, daemon=False)


class RateMeter:
    """Intervals between arrivals (ns) over a window; a report at most once per second of arrivals."""

    def __init__(self, window: int) -> None:
        self.window = window
        self.intervals: list[int] = []
        self.first = -1  # arrival of the first message (ns)
        self.last = 0  # arrival of the latest message
        self.printed = 0  # arrival time at the last report

    def arrived(self, now_ns: int) -> None:
        if now_ns == 0:  # the clock was reset (simulated time)
            if self.intervals:
                print("time has reset, resetting counters")
                self.intervals = []
            return
        if self.first < 0 or self.first > now_ns:
            self.first = self.last = now_ns
            self.intervals = []
            return
        self.intervals.append(now_ns - self.last)
        self.last = now_ns
        if len(self.intervals) > self.window:
            self.intervals.pop(0)

    def report(self) -> tuple[float, float, float, float, int] | None:
        """(rate Hz, min s, max s, std dev s, window) when a second has passed since the last one."""
        if not self.intervals:
            return None
        if self.printed == 0:
            self.printed = self.last
            return None
        if self.last < self.printed + 1_000_000_000:
            return None
        n = len(self.intervals)
        mean = sum(self.intervals) / n
        std = math.sqrt(sum((x - mean) ** 2 for x in self.intervals) / n)
        self.printed = self.last
        return (1e9 / mean if mean > 0 else 0.0, min(self.intervals) * 1e-9, max(self.intervals) * 1e-9,
                std * 1e-9, n)


def main(args: argparse.Namespace, ros_args: Sequence[str]) -> int:
    test: Callable[[Any], object] | None = None
    if args.filter_expr:
        try:
            code = compile(args.filter_expr, "<filter>", "eval")
        except SyntaxError as exc:
            raise CliError(f"invalid --filter expression: {exc.msg}") from None

        def test(m: Any) -> object:
            return eval(code, {}, {"m": m})

    try:
        cli = DirectNode(args, ros_args)
        with cli as node:
            cls = message_class_of_topic(node, args.topic_name)
            if cls is None:
                print(f"WARNING: topic [{args.topic_name}] does not appear to be published yet")
                while cls is None and cli.ok():
                    cli.spin_once(0.1)
                    cls = message_class_of_topic(node, args.topic_name)
            meter = RateMeter(args.window_size)
            clock = Clock(clock_type=ClockType.SYSTEM_TIME) if args.use_wtime else node.get_clock()

            def cb(msg: Any) -> None:
                if test is None or test(msg):
                    meter.arrived(clock.now().nanoseconds)

            node.create_subscription(cls, args.topic_name, cb, qos_profile_sensor_data)
            while cli.ok():
                cli.spin_once(0.1)
                r = meter.report()
                if r is not None:
                    print("average rate: {:.3f}\n\tmin: {:.3f}s max: {:.3f}s std dev: {:.5f}s window: {}".format(*r))
    except (KeyboardInterrupt, ExternalShutdownException):
        return int(signal.SIGINT)  # what ros2cli returns on Ctrl-C
    return 0
