"""``ros2msg`` schemas of ROS 2 message types, as ``foxglove_bridge`` advertises them: the type's
``.msg`` file as it is, then each type it uses (nested, once each, in the order first met) after a
line of 80 ``=`` and ``MSG: pkg/Type``::

    std_msgs/Header header
    geometry_msgs/Point point
    ================================================================================
    MSG: std_msgs/Header
    ...

The ``.msg`` files are found through the ament index: the prefixes of ``AMENT_PREFIX_PATH``, then
the Python prefix, where the PyPI wheels of ROS 2 install their ``share/<package>`` folders (as
``scripts/ros2 interface show`` finds them). Field types are read with rosidl_adapter, the parser
the ROS 2 build uses.

An action's messages (``pkg/action/Name_Goal``, ``_Result``, ``_Feedback`` and
``_FeedbackMessage``, the type of its ``_action/feedback`` topic) come from its ``.action`` file:
each part is the section of the file, the feedback message is the goal id and the feedback."""

from __future__ import annotations

import importlib
import os
import sys
from functools import cache
from pathlib import Path

from rosidl_adapter.parser import parse_message_string

__all__ = ["SEPARATOR", "SchemaError", "msg_class", "msg_path", "ros2msg_schema", "ACTION_PARTS"]

ACTION_PARTS = ("Goal", "Result", "Feedback")  # the sections of a .action file, in order

SEPARATOR = "=" * 80


class SchemaError(LookupError):
    """The definition of a message type cannot be found or read."""


def _prefixes() -> list[Path]:
    env = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    return env + [Path(sys.prefix)]


def _split(name: str) -> tuple[str, str]:
    """'pkg/msg/Name' or 'pkg/Name' -> (pkg, Name); 'pkg/action/Name_Part' -> (pkg, 'action/Name_Part')."""
    parts = name.split("/")
    if len(parts) == 3 and parts[1] == "action" and parts[2] and ".." not in parts:
        return parts[0], f"action/{parts[2]}"
    if len(parts) == 3 and parts[1] == "msg":
        parts = [parts[0], parts[2]]
    if len(parts) != 2 or not all(parts) or ".." in parts:
        raise SchemaError(f"not a message type name: {name!r} (expected pkg/msg/Name)")
    return parts[0], parts[1]


def msg_path(name: str) -> Path:
    """The ``.msg`` file of a message type (the ``.action`` file of an action's message), from the
    first prefix that has its package."""
    pkg, base = _split(name)
    action = base.startswith("action/")
    for prefix in _prefixes():
        if (prefix / "share" / "ament_index" / "resource_index" / "packages" / pkg).is_file():
            if action:
                path = prefix / "share" / pkg / "action" / f"{base[len('action/'):].rpartition('_')[0]}.action"
            else:
                path = prefix / "share" / pkg / "msg" / f"{base}.msg"
            if not path.is_file():
                raise SchemaError(f"package {pkg} ({prefix}) has no {'action' if action else 'message'} for {name} "
                                  f"({path} missing)")
            return path
    raise SchemaError(f"unknown message package {pkg!r} (not in the ament index of "
                      f"{os.pathsep.join(str(p) for p in _prefixes())})")


def _definition(name: str) -> str:
    """The ``.msg`` text of a message type (of an action's message: its section of the ``.action``)."""
    pkg, base = _split(name)
    text = msg_path(name).read_text()
    if not base.startswith("action/"):
        return text
    action, _, part = base[len("action/"):].rpartition("_")
    if part == "FeedbackMessage":
        return f"unique_identifier_msgs/UUID goal_id\n{pkg}/action/{action}_Feedback feedback\n"
    sections = text.split("\n---")
    if part not in ACTION_PARTS or len(sections) != len(ACTION_PARTS):
        raise SchemaError(f"{name}: not a part of the action {pkg}/action/{action} ({msg_path(name)})")
    return sections[ACTION_PARTS.index(part)].lstrip("-").lstrip("\n")


def _dependencies(pkg: str, base: str, text: str) -> list[str]:
    if base.endswith("_FeedbackMessage"):  # the goal id and the feedback (which is no pkg/Type name)
        return ["unique_identifier_msgs/UUID", f"{pkg}/{base[:-len('Message')]}"]
    spec = parse_message_string(pkg_name=pkg, msg_name=base.rpartition("/")[2], message_string=text)
    out = []
    for f in spec.fields:
        if not f.type.is_primitive_type():
            out.append(f"{f.type.pkg_name or pkg}/{f.type.type}")
    return out


@cache
def ros2msg_schema(name: str) -> str:
    """The ``ros2msg`` schema text of 'pkg/msg/Name' (see the module docstring); SchemaError when
    a definition is missing or does not parse."""
    pkg, base = _split(name)
    root = _definition(name)
    try:
        pending = _dependencies(pkg, base, root)
        parts = [root.rstrip("\n")]
        done = {f"{pkg}/{base}"}
        while pending:
            dep = pending.pop(0)
            if dep in done:
                continue
            done.add(dep)
            dpkg, dbase = _split(dep)
            text = _definition(dep)
            parts.append(f"{SEPARATOR}\nMSG: {dep}\n{text.rstrip(chr(10))}")
            pending.extend(_dependencies(dpkg, dbase, text))
    except SchemaError:
        raise
    except Exception as exc:  # rosidl_adapter's InvalidSpecification and friends  # noqa: BLE001
        raise SchemaError(f"cannot parse the definition of {name}: {exc}") from None
    return "\n".join(parts) + "\n"


def msg_class(name: str) -> type:
    """The rclpy (rosidl Python) class of 'pkg/msg/Name' (or of an action's 'pkg/action/Name_Part')."""
    pkg, base = _split(name)
    try:
        if base.startswith("action/"):
            action, _, part = base[len("action/"):].rpartition("_")
            cls = getattr(importlib.import_module(f"{pkg}.action"), action)
            return getattr(cls.Impl, part) if part == "FeedbackMessage" else getattr(cls, part)  # type: ignore[no-any-return]
        return getattr(importlib.import_module(f"{pkg}.msg"), base)  # type: ignore[no-any-return]
    except (ImportError, AttributeError):
        raise SchemaError(f"no Python interface package {pkg!r} with msg/{base} is installed") from None
