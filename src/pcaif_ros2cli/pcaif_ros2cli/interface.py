"""``ros2 interface show TYPE``: the definition of a message, service or action as its .msg /
.srv / .action file says, nested types expanded below their field (one tab per level), comments
kept at the top level (``--all-comments``: everywhere, ``--no-comments``: nowhere), as the real
verb. Definitions are found through the ament index: the prefixes of AMENT_PREFIX_PATH, then the
Python prefix, where the PyPI wheels of ROS 2 install their ``share/<package>`` folders."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from rosidl_adapter.parser import (
    ACTION_REQUEST_RESPONSE_SEPARATOR,
    SERVICE_REQUEST_RESPONSE_SEPARATOR,
    parse_message_string,
)

from pcaif_ros2cli.direct import CliError, Verbs

__all__ = ["add_verbs", "interface_path", "show_main"]


def _prefixes() -> list[Path]:
    env = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    return env + [Path(sys.prefix)]


def interface_path(name: str) -> Path:
    """The file of 'pkg/msg/Name' (or srv / action); LookupError / ValueError as rosidl_runtime_py's
    get_interface_path."""
    parts = name.split("/")
    if len(parts) != 3:
        raise ValueError(f"Invalid name '{name}'. Expected three parts separated by '/'")
    if not all(parts) or ".." in parts:
        raise ValueError(f"Invalid name '{name}'")
    pkg, kind, base = parts
    for prefix in _prefixes():
        if (prefix / "share" / "ament_index" / "resource_index" / "packages" / pkg).is_file():
            path = prefix / "share" / pkg / kind / f"{base}.{kind}"
            if not path.is_file():
                raise LookupError(f"Could not find the interface '{prefix / 'share' / name}.idl'")
            return path
    raise LookupError(f"Unknown package '{pkg}'")


class _Line:
    """One line of a definition, parsed alone by rosidl_adapter (comment, field, constant)."""

    def __init__(self, pkg: str, msg: str, text: str) -> None:
        self.text = text
        self.spec = None
        if text not in (SERVICE_REQUEST_RESPONSE_SEPARATOR, ACTION_REQUEST_RESPONSE_SEPARATOR):
            self.spec = parse_message_string(pkg_name=pkg, msg_name=msg, message_string=text)

    def _entry(self) -> Any:
        if self.spec is None:
            return None
        return (self.spec.fields or self.spec.constants or [None])[0]

    def is_comment(self) -> bool:
        return bool(self.spec and self.spec.annotations.get("comment"))

    def trailing_comment(self) -> str | None:
        entry = self._entry()
        comment = entry.annotations.get("comment") if entry is not None else None
        return comment[0] if comment else None

    def nested_type(self) -> str | None:
        if self.spec is None or not self.spec.fields or "/" not in str(self.spec.fields[0].type):
            return None
        t = self.spec.fields[0].type
        name = str(t)
        if t.is_array:
            name = name[:name.find("[")]
        return name.replace("/", "/msg/")


def _lines(name: str) -> Iterator[_Line]:
    path = interface_path(name)
    pkg, _, msg = name.split("/")
    with open(path) as f:
        for text in f:
            yield _Line(pkg, msg, text.rstrip())


def show(name: str, comments: bool, nested_comments: bool, level: int = 0) -> None:
    for line in _lines(name):
        text = line.text
        if not comments:
            if not text or line.is_comment():
                continue
            trailing = line.trailing_comment()
            if trailing:
                text = text[:text.find(trailing) - 1].strip()
        print(f"{chr(9) * level}{text}" if text else "")
        nested = line.nested_type()
        if nested:
            show(nested, nested_comments, nested_comments, level + 1)


def show_main(args: argparse.Namespace, ros_args: Sequence[str]) -> int:
    name = args.type
    if name == "-":
        if sys.stdin.isatty():
            raise CliError("expected stdin pipe")
        name = sys.stdin.readline().strip()
    if not name:
        raise CliError("the passed value is empty")
    try:
        show(name, comments=not args.no_comments, nested_comments=args.all_comments)
    except (ValueError, LookupError) as exc:
        raise CliError(str(exc)) from None
    return 0


def add_verbs(sub: Verbs) -> None:
    p = sub.add_parser("show", help="Output the interface definition", description="Output the interface definition")
    comments = p.add_mutually_exclusive_group()
    comments.add_argument("--all-comments", action="store_true",
                          help="Show all comments, including for nested interface definitions")
    comments.add_argument("--no-comments", action="store_true", help="Show no comments or whitespace")
    p.add_argument("type", help="Show an interface definition (e.g. 'example_interfaces/msg/String'). Passing "
                                "'-' reads the argument from stdin (e.g. 'ros2 topic type /chatter | ros2 "
                                "interface show -').")
    p.set_defaults(main=show_main)


