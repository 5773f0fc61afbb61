"""The options of the bag player (``pcaif bag play``, the ``player`` executable) and their
command-line arguments; no ROS import, so the ``pcaif`` command builds its parser without rclpy."""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field

__all__ = ["PlayOptions", "add_arguments"]


@dataclass
class PlayOptions:
    topics: list[str] = field(default_factory=list)
    remap: list[str] = field(default_factory=list)
    rate: float = 1.0
    fast: bool = False
    step: bool = False
    lockstep: bool = False
    namespace: str | None = None  # of the bag's graph topics (default: detected)
    live_namespace: str | None = None  # of the running graph, in lockstep (default: the bag's)
    wait_subscribers: float | None = None  # None: play_wait.TIMED_WAIT (timed) / LOCKSTEP_WAIT (lockstep)
    wait_for: list[str] = field(default_factory=list)  # more topics whose subscribers a timed replay waits for
    step_timeout: float = 10.0
    qos_depth: int = 1000
    keep_stamps: bool = False
    quiet: bool = False

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> PlayOptions:
        """The options of ``pcaif bag play`` / ``player`` (:func:`add_arguments`)."""
        return cls(topics=args.topics, remap=args.remap, rate=args.rate, fast=args.fast, step=args.step,
                   lockstep=args.lockstep, namespace=args.namespace, live_namespace=args.live_namespace,
                   wait_subscribers=args.wait_subscribers, wait_for=args.wait_for, step_timeout=args.step_timeout,
                   qos_depth=args.qos_depth, keep_stamps=args.keep_stamps, quiet=args.quiet)


def add_arguments(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("bag", help="bag directory")
    ap.add_argument("--topics", nargs="+", default=[], metavar="TOPIC",
                    help="topics to publish (absolute, relative to the graph namespace, or keys such as o_v); default all")
    ap.add_argument("--remap", action="append", default=[], metavar="FROM:=TO", help="publish FROM under the name TO")
    mode = ap.add_mutually_exclusive_group()
    mode.add_argument("--rate", type=float, default=PlayOptions.rate, help="speed factor of the original timing (default 1)")
    mode.add_argument("--fast", action="store_true", help="as fast as possible")
    mode.add_argument("--step", action="store_true", help="one message group per line read on stdin")
    mode.add_argument("--lockstep", action="store_true", help="driven by the running graph's episodes and step ticks")
    ap.add_argument("--namespace", help="namespace of the graph topics in the bag (default: detected)")
    ap.add_argument("--live-namespace", help="namespace of the running graph, for --lockstep (default: the bag's)")
    ap.add_argument("--wait-subscribers", type=float, default=PlayOptions.wait_subscribers, metavar="S",
                    help="seconds to wait for the subscribers the replay expects: the graph nodes the topic table "
                         "names for a topic, and --wait-for topics (default 2); with --lockstep for the graph's "
                         "arm_sim and every replayed topic (default 10)")
    ap.add_argument("--wait-for", nargs="+", default=[], metavar="TOPIC",
                    help="also wait for a subscriber of these topics (e.g. a recorder of the replay)")
    ap.add_argument("--json", action="store_true", help="print {published: {topic: count}, messages: N} instead of "
                    "the one-line summary")
    ap.add_argument("--step-timeout", type=float, default=PlayOptions.step_timeout, help="lockstep: seconds to wait for the graph (10)")
    ap.add_argument("--qos-depth", type=int, default=PlayOptions.qos_depth, help="publisher history depth (1000)")
    ap.add_argument("--keep-stamps", action="store_true", help="lockstep: keep the recorded header stamps")
    ap.add_argument("--quiet", action="store_true")
