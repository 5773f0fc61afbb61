"""The verbs of the ros2 CLI (Jazzy) a user reaches for while the nodes run, for the PyPI wheels
that lack the CLI: ``topic pub|hz|info|list|echo``, ``node list|info``, ``interface show``,
``action list|info|send_goal``, with
the real verbs' options and output. ``python -m pcaif_ros2cli topic pub ...`` (what
``scripts/ros2`` runs). A verb's failure is one line on stderr and exit status 1; bad usage is
argparse's message and status 2, as with the real CLI."""

from __future__ import annotations

import argparse
import contextlib
import sys
from collections.abc import Callable, Sequence

from pcaif_ros2cli import action, interface, node, tools, topic
from pcaif_ros2cli.direct import CliError, split_ros_args
from pcaif_ros2cli.topic import TOOLS

__all__ = ["main"]

COMMANDS = {"topic": "Various topic related sub-commands", "node": "Various node related sub-commands",
            "interface": "Show information about ROS interfaces", "action": "Various action related sub-commands"}


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="ros2", description="ros2 is an extensible command-line tool for ROS 2.")
    commands = parser.add_subparsers(dest="command", metavar="Commands")
    for name, module in (("action", action), ("topic", topic), ("node", node), ("interface", interface)):
        p = commands.add_parser(name, help=COMMANDS[name], description=COMMANDS[name])
        verbs = p.add_subparsers(dest="verb", metavar="Commands",
                                 title=f"Call `ros2 {name} <command> -h` for more detailed usage.")
        module.add_verbs(verbs)
        p.set_defaults(command_parser=p)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    with contextlib.suppress(AttributeError):  # as ros2cli: output line by line, also into a pipe
        sys.stdout.reconfigure(line_buffering=True)  # type: ignore[union-attr]
    if len(argv) >= 2 and argv[0] == "topic" and argv[1] in TOOLS:

        tool: Callable[[Sequence[str]], int] = getattr(tools, TOOLS[argv[1]][0])
        return tool(argv[2:])
    own, ros_args = split_ros_args(argv)
    parser = _parser()
    args = parser.parse_args(own)
    if args.command is None:
        parser.print_help()
        return 0
    if getattr(args, "main", None) is None:
        args.command_parser.print_help()
        return 0
    try:
        verb: Callable[[argparse.Namespace, Sequence[str]], int] = args.main
        return verb(args, ros_args)
    except CliError as exc:
        print(exc, file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 2  # signal.SIGINT, as ros2cli
    except BrokenPipeError:  # the reader went away (`| head`): nothing left to say
        sys.stdout = None
        return 0
