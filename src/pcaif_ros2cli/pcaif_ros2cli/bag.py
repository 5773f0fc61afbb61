"""``ros2 bag record | play | info`` with the options of the real ``ros2 bag`` that the pcaif_bag
tools implement (the recorder node, ``pcaif bag play``, ``pcaif bag info``)::

    ros2 bag record -o DIR [-s mcap|sqlite3] [-a | TOPIC... | -e REGEX] [--use-header-stamp]
    ros2 bag play DIR [--topics T...] [-r RATE] [--remap A:=B...] [pcaif bag play options]
    ros2 bag info DIR

Bags are ordinary rosbag2 directories: a full ROS 2 install's ``ros2 bag`` reads them too. An
unknown option is refused with the usage (exit 2)."""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Sequence

from pcaif_graph.processes import RECORDER, node_command

__all__ = ["main"]


def _exec(argv: list[str]) -> int:
    sys.stdout.flush()
    os.execv(argv[0], argv)
    return 0  # not reached


def record(argv: Sequence[str]) -> int:
    p = argparse.ArgumentParser(prog="ros2 bag record", description="Record ROS data to a bag")
    p.add_argument("topics", nargs="*", help="topics to record")
    p.add_argument("--topics", dest="more_topics", nargs="+", default=[], metavar="TOPIC", help="topics to record")
    p.add_argument("-o", "--output", help="the bag folder (default: rosbag2_<date>-<time>)")
    p.add_argument("-s", "--storage", choices=("mcap", "sqlite3"), default="mcap", help="storage format (mcap)")
    p.add_argument("-a", "--all", action="store_true", help="record every topic (the default without topics)")
    p.add_argument("-e", "--regex", help="record the topics that match this regular expression")
    p.add_argument("--use-header-stamp", action="store_true", help="log time = the header stamp (a pcaif extension)")
    a = p.parse_args(argv)
    out = a.output or time.strftime("rosbag2_%Y_%m_%d-%H_%M_%S")
    args = ["--ros-args", "-p", f"output:={out}", "-p", f"storage:={a.storage}",
            "-p", f"stamp:={'header' if a.use_header_stamp else 'receive'}"]
    topics = [*a.topics, *a.more_topics]
    if topics:
        args += ["-p", "topics:=[" + ",".join(f"'{t}'" for t in topics) + "]"]
    if a.regex:
        args += ["-p", f"regex:={a.regex}"]
    pkg, exe, module = RECORDER
    cmd, _ = node_command(pkg, exe, module)
    return _exec(cmd + args)


def play(argv: Sequence[str]) -> int:
    """``pcaif bag play`` with ros2 bag's ``-r/--rate`` and ``-m/--remap`` spellings."""
    out: list[str] = []
    args, i = list(argv), 0
    while i < len(args):
        arg = args[i]
        if arg in ("-r", "--rate") and i + 1 < len(args):
            out += ["--rate", args[i + 1]]
            i += 2
        elif arg in ("-m", "--remap"):  # ros2 bag: -m A:=B C:=D; pcaif bag play: --remap A:=B --remap C:=D
            i += 1
            while i < len(args) and not args[i].startswith("-"):
                out += ["--remap", args[i]]
                i += 1
        else:
            out.append(arg)
            i += 1
    return _exec([sys.executable, "-m", "pcaif_apps.cli", "bag", "play", *out])


def info(argv: Sequence[str]) -> int:
    return _exec([sys.executable, "-m", "pcaif_apps.cli", "bag", "info", *argv])


VERBS = {"record": record, "play": play, "info": info}


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__.split("::")[1].split("\n\n")[0].rstrip() if argv else "usage: ros2 bag {record,play,info} ...")
        return 0 if argv else 2
    verb = VERBS.get(argv[0])
    if verb is None:
        print(f"usage: ros2 bag {{record,play,info}} ...\nros2 bag: error: invalid choice: '{argv[0]}' "
              "(choose from 'record', 'play', 'info')", file=sys.stderr)
        return 2
    return verb(argv[1:])


if __name__ == "__main__":
    raise SystemExit(main())
