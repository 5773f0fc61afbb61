"""Replay of a bag into a running graph: ``pcaif bag play DIR`` (or the ``player`` executable).

Modes:

- timed (default): the original timing, scaled by ``--rate`` (2: twice as fast);
- ``--fast``: as fast as the publishers go (reliable QoS keeps every message);
- ``--step``: one group of messages (those sharing a log time) per line read on stdin;
- ``--lockstep``: the graph's clock drives the replay (:mod:`pcaif_bag.lockstep_replay`). This is how a recorded oᵛ stream stands in for the visual node,
  or a demonstration bag (``pcaif bag from-dataset``) teaches it.

Messages are published unchanged (raw CDR) with the QoS their publishers offered (reliability,
durability; the depth is raised to ``--qos-depth``). ``--topics`` selects topics (absolute
names, names relative to the bag's graph namespace, or keys of ``pcaif_ros.topics``),
``--remap FROM:=TO`` renames them (:mod:`pcaif_bag.replay_node`).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Any

from pcaif_bag.bagio import Bag
from pcaif_bag.errors import BagError
from pcaif_bag.lockstep_replay import play_lockstep
from pcaif_bag.play_options import PlayOptions, add_arguments
from pcaif_bag.play_wait import summary_line
from pcaif_bag.replay_node import ReplayNode, select_topics
from pcaif_bag.typesupport import NS_PER_S
from pcaif_ros.process import RosProcess, flush_publishers

__all__ = ["PlayOptions", "play", "select_topics", "add_arguments", "run_cli", "main"]


def play_timed(replay: ReplayNode) -> None:
    """Timed (``--rate``), ``--fast`` or ``--step`` replay of the selected topics."""
    rate = float("inf") if replay.opts.fast else float(replay.opts.rate)
    t0_wall = None
    t0_bag = None
    group_time = None
    for m in replay.bag.messages(list(replay.mapping)):
        if replay.opts.step:
            if m.timestamp != group_time:
                group_time = m.timestamp
                line = sys.stdin.readline()
                if not line:  # end of input: stop
                    return
        elif rate != float("inf"):
            if t0_wall is None or t0_bag is None:
                t0_wall, t0_bag = time.monotonic(), m.timestamp
            due = t0_wall + (m.timestamp - t0_bag) / NS_PER_S / rate
            while True:
                wait = due - time.monotonic()
                if wait <= 0:
                    break
                replay.spin(min(wait, 0.05))
        replay.publish(m)


def play(path: str, opts: PlayOptions, args: list[str] | None = None,
         report: dict[str, Any] | None = None) -> dict[str, int]:
    """Replay the bag; returns {topic: messages published}. Its own rclpy process
    (:mod:`pcaif_ros.process`; Ctrl-C stays the command's KeyboardInterrupt); at the end every
    reliable subscriber gets everything (at most 5 s). ``report`` (if given) gets the seconds
    waited for subscribers (``waited``) and the expected topics nobody subscribed to (``lonely``)."""
    with RosProcess(args, signals="rclpy") as proc, Bag(path) as bag:
        p = ReplayNode(bag, opts, proc)
        if not opts.lockstep:
            p.wait_for_subscribers(p.timed_wait)
            play_timed(p)
        else:
            play_lockstep(p)
        flush_publishers(p.node, 5.0)
        if report is not None:
            report.update(waited=p.waited, lonely=p.lonely)
        return {p.mapping[t]: n for t, n in p.published.items()}


def run_cli(args: argparse.Namespace) -> int:
    if not (args.rate > 0):
        raise BagError(f"--rate must be > 0, got {args.rate}")
    t0 = time.monotonic()
    report: dict[str, Any] = {}
    counts = play(args.bag, PlayOptions.from_args(args), report=report)
    total = sum(counts.values())
    if args.json:
        print(json.dumps({"published": counts, "messages": total}))
    else:
        print(summary_line(args.bag, counts, time.monotonic() - t0, report.get("waited", 0.0), report.get("lonely")))
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="player", description=__doc__.split("\n")[0])
    add_arguments(ap)
    argv = sys.argv[1:] if argv is None else argv
    if "--ros-args" in argv:
        argv = argv[: argv.index("--ros-args")]
    args = ap.parse_args(argv)
    try:
        return run_cli(args)
    except BagError as exc:
        print(f"player: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
