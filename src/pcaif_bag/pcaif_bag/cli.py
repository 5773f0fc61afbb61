"""``pcaif bag ...``: registered into the ``pcaif`` command through the ``pcaif.commands`` entry
point group (``bag = pcaif_bag.cli:register_commands``).

    pcaif bag record --out DIR [--storage sqlite3] [--topics T ...] [--regex R]   (the recorder node)
    pcaif bag play DIR [--topics ...] [--remap A:=B] [--rate R | --fast | --step | --lockstep]
    pcaif bag info DIR [--json]
    pcaif bag plot DIR --out FIG.png [--postures N [--link-lengths L ...] [--base X Y]]
    pcaif bag export DIR --format csv|npz --out DIR2
    pcaif bag from-dataset --letters a,b,c --out DIR [--data FILE --per-letter 20]

Every error (a corrupt or truncated bag, missing topics, an unknown message type, an existing
output) is printed as ``pcaif bag: error: <file>: <problem>`` with exit code 2 (set PCAIF_DEBUG=1
to see the traceback of an unexpected one).
"""

from __future__ import annotations

import argparse
import json
import os
import sys

from pcaif_bag.errors import BagError
from pcaif_bag.play_options import add_arguments as add_play_arguments
from pcaif_ros.argtypes import Registrar, letters_argument

__all__ = ["register_commands", "add_arguments", "run"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="bag_command", required=True)

    q = sub.add_parser("record", help="record topics into a new bag (runs the recorder node until Ctrl-C)")
    q.add_argument("--out", required=True, help="bag directory to create (must not exist)")
    q.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap")
    q.add_argument("--topics", nargs="+", default=[], help="fully resolved topic names (default: all)")
    q.add_argument("--regex", default="", help="also record topics matching this regular expression")
    q.add_argument("--stamp", choices=("receive", "header"), default="receive")

    q = sub.add_parser("play", help="publish a bag into a running graph")
    add_play_arguments(q)

    q = sub.add_parser("info", help="topics, types, counts, duration, episodes and letters of a bag")
    q.add_argument("bag")
    q.add_argument("--json", action="store_true", help="print JSON")
    q.add_argument("--no-verify", action="store_true", help="trust metadata.yaml instead of reading every message")

    q = sub.add_parser("plot", help="what the arm wrote against the visual prediction, per letter; error topics "
                       "(--postures N: the arm's links at N instants of each episode over the pen trace)")
    q.add_argument("bag")
    q.add_argument("--out", required=True, help="figure file (.png)")
    q.add_argument("--namespace", help="namespace of the graph topics (default: detected)")
    q.add_argument("--postures", type=int, metavar="N",
                   help="draw the arm's posture (from joint_states) at N instants per episode instead; "
                        "the numbers drawn go beside the figure (.json)")
    q.add_argument("--link-lengths", type=float, nargs="+", metavar="L",
                   help="the drawn arm's link lengths (default: the arm's, 6 4 2)")
    q.add_argument("--base", type=float, nargs=2, metavar=("X", "Y"), help="the drawn arm's base (default: -6 -6)")

    q = sub.add_parser("plot-recognition", help="per episode, the written letter, the letter the visual network "
                       "recognised and the letters' probabilities over time")
    q.add_argument("bag")
    q.add_argument("--out", required=True, help="figure file (.png)")
    q.add_argument("--namespace", help="namespace of the graph topics (default: detected)")

    q = sub.add_parser("export", help="every topic to CSV or numpy (.npz) files")
    q.add_argument("bag")
    q.add_argument("--format", choices=("csv", "npz"), default="csv")
    q.add_argument("--out", required=True, help="directory for the files (new or empty)")
    q.add_argument("--topics", nargs="+", default=None)

    q = sub.add_parser("from-dataset", help="letters of the data set as a bag of demonstrations (visual/teacher)")
    q.add_argument("--letters", type=letters_argument, default=("a", "b", "c"))
    q.add_argument("--out", required=True, help="bag directory to create")
    q.add_argument("--data", help="Character Trajectories file (default: $PCAIF_DATA or the shared data)")
    q.add_argument("--per-letter", type=int, default=20, help="trajectories per letter (20)")
    q.add_argument("--skip", type=int, default=0, help="skip this many samples per letter first (default 0; 20 skips the training ones: the test set)")
    q.add_argument("--steps", type=int, default=60, help="T, steps per trajectory (60)")
    q.add_argument("--period", type=float, default=0.01, help="seconds between steps in the bag (0.01)")
    q.add_argument("--namespace", default="/pcaif", help="namespace of the graph topics (/pcaif)")
    q.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap")


def _run(args: argparse.Namespace) -> int:
    cmd = args.bag_command
    if cmd == "record":
        from pcaif_bag.recorder import (
            main as record,  # lazy: every pcaif command loads this module; rclpy/rosbags only when used
        )

        ros = ["pcaif-bag-record", "--ros-args", "-p", f"output:={args.out}", "-p", f"storage:={args.storage}",
               "-p", f"stamp:={args.stamp}"]
        if args.topics:
            ros += ["-p", "topics:=[" + ",".join(f"'{t}'" for t in args.topics) + "]"]
        if args.regex:
            ros += ["-p", f"regex:={args.regex}"]
        return record(ros)
    if cmd == "play":
        from pcaif_bag.player import (
            run_cli,  # lazy: every pcaif command loads this module; rclpy/rosbags only when used
        )

        return run_cli(args)
    if cmd == "info":
        from pcaif_bag.inspection import (  # lazy: every pcaif command loads this module; rclpy/rosbags only when used
            bag_info,
            format_info,
        )

        info = bag_info(args.bag, verify=not args.no_verify)
        print(json.dumps(info, indent=2) if args.json else format_info(info))
        return 0
    if cmd == "plot" and args.postures is not None:
        from pcaif_bag.posture_plot import (
            plot_postures,  # lazy: matplotlib and rosbags only when used
        )
        from pcaif_model.arm import ArmConfig

        default = ArmConfig()
        lengths = tuple(args.link_lengths or default.link_lengths)
        try:
            config = ArmConfig(link_lengths=lengths, base=tuple(args.base) if args.base else default.base,
                               joint_offsets=(0.0,) * len(lengths))  # θ is measured: the offsets play no part
        except ValueError as exc:
            raise BagError(f"--link-lengths / --base: {exc}") from None
        print(plot_postures(args.bag, args.out, args.postures, args.namespace, config))
        return 0
    if cmd == "plot":
        from pcaif_bag.bag_plot import (
            plot_bag,  # lazy: every pcaif command loads this module; rclpy/rosbags only when used
        )

        print(plot_bag(args.bag, args.out, args.namespace))
        return 0
    if cmd == "plot-recognition":
        from pcaif_bag.recognition_plot import (
            plot_recognition,  # lazy: every pcaif command loads this module; rosbags only when used
        )

        print(plot_recognition(args.bag, args.out, args.namespace))
        return 0
    if cmd == "export":
        from pcaif_bag.export import (
            export_bag,  # lazy: every pcaif command loads this module; rclpy/rosbags only when used
        )

        index = export_bag(args.bag, args.out, args.format, args.topics)
        for t, v in index.items():
            print(f"{t}: {v['messages']} messages -> {v['file']}")
        return 0
    if cmd == "from-dataset":
        from pcaif_bag.dataset import (  # lazy: every pcaif command loads this module; rclpy/rosbags only when used
            dataset_trajectories,
            write_demonstrations,
        )

        if args.per_letter < 1 or args.skip < 0 or args.steps < 2:
            raise BagError("need --per-letter ≥ 1, --skip ≥ 0 and --steps ≥ 2")
        trajs = dataset_trajectories(args.letters, args.data, args.per_letter, args.skip, args.steps)
        res = write_demonstrations(args.out, trajs, args.namespace, args.storage, args.period, custom={
            "pcaif_bag.source": "from-dataset", "pcaif_bag.letters": ",".join(args.letters),
            "pcaif_bag.per_letter": str(args.per_letter), "pcaif_bag.skip": str(args.skip),
        })
        print(f"{args.out}: {res['episodes']} episodes ({','.join(args.letters)}), {res['steps']} steps, "
              f"{res['messages']} messages")
        return 0
    raise BagError(f"unknown bag command {cmd!r}")


def run(args: argparse.Namespace) -> int:
    """Errors become one line on stderr and exit code 2, never a bare traceback."""
    try:
        return _run(args)
    except BagError as exc:
        print(f"pcaif bag {args.bag_command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"pcaif bag {args.bag_command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `pcaif bag info BAG | head`: the reader left
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except Exception as exc:  # anything a broken file can still provoke: say which file
        if os.environ.get("PCAIF_DEBUG"):
            raise
        where = getattr(args, "bag", None) or getattr(args, "out", "")
        print(f"pcaif bag {args.bag_command}: error: {where}: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 2


def register_commands(register: Registrar) -> None:
    register("bag", "record, replay, inspect and export rosbag2 bags of the graph", add_arguments, run)
