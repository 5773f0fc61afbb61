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
the ROS 2 build uses."""

from __future__ import annotations

import importlib
import os
import sys
from functools import lru_cache
from pathlib import Path

from rosidl_adapter.parser import parse_message_string

__all__ = ["SEPARATOR", "SchemaError", "msg_class", "msg_path", "ros2msg_schema"]

SEPARATOR = "=" * 80


class SchemaError(LookupError):
    """The definition of a message type cannot be found or read."""


def _prefixes() -> list[Path]:
    env = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    return env + [Path(sys.prefix)]


def _split(name: str) -> tuple[str, str]:
    """'pkg/msg/Name' or 'pkg/Name' -> (pkg, Name)."""
    parts = name.split("/")
    if len(parts) == 3 and parts[1] == "msg":
        parts = [parts[0], parts[2]]
    if len(parts) != 2 or not all(parts) or ".." in parts:
        raise SchemaError(f"not a message type name: {name!r} (expected pkg/msg/Name)")
    return parts[0], parts[1]


def msg_path(name: str) -> Path:
    """The ``.msg`` file of a message type, from the first prefix that has its package."""
    pkg, base = _split(name)
    for prefix in _prefixes():
        if (prefix / "share" / "ament_index" / "resource_index" / "packages" / pkg).is_file():
            path = prefix / "share" / pkg / "msg" / f"{base}.msg"
            if not path.is_file():
                raise SchemaError(f"package {pkg} ({prefix}) has no message {base} ({path} missing)")
            return path
    raise SchemaError(f"unknown message package {pkg!r} (not in the ament index of "
                      f"{os.pathsep.join(str(p) for p in _prefixes())})")


def _dependencies(pkg: str, base: str, text: str) -> list[str]:
    spec = parse_message_string(pkg_name=pkg, msg_name=base, message_string=text)
    out = []
    for f in spec.fields:
        if not f.type.is_primitive_type():
            out.append(f"{f.type.pkg_name or pkg}/{f.type.type}")
    return out


@lru_cache(maxsize=None)
def ros2msg_schema(name: str) -> str:
    """The ``ros2msg`` schema text of 'pkg/msg/Name' (see the module docstring); SchemaError when
    a definition is missing or does not parse."""
    pkg, base = _split(name)
    root = msg_path(name).read_text()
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
            text = msg_path(dep).read_text()
            parts.append(f"{SEPARATOR}\nMSG: {dep}\n{text.rstrip(chr(10))}")
            pending.extend(_dependencies(dpkg, dbase, text))
    except SchemaError:
        raise
    except Exception as exc:  # rosidl_adapter's InvalidSpecification and friends
        raise SchemaError(f"cannot parse the definition of {name}: {exc}") from None
    return "\n".join(parts) + "\n"


def msg_class(name: str) -> type:
    """The rclpy (rosidl Python) class of 'pkg/msg/Name'."""
    pkg, base = _split(name)
    try:
        return getattr(importlib.import_module(f"{pkg}.msg"), base)  # type: ignore[no-any-return]
    except (ImportError, AttributeError):
        raise SchemaError(f"no Python interface package {pkg!r} with msg/{base} is installed") from None
