"""Message types and QoS between rclpy and rosbags.

- the rosbags type store (ROS 2 Jazzy definitions), extended from a bag's own message definitions
  or from the ``.msg`` / ``.action`` files of installed interface packages for types it does not
  know (an action ``pkg/action/Name`` gives ``Name_Goal``, ``Name_Result``, ``Name_Feedback`` and
  ``Name_FeedbackMessage``, the type of its ``_action/feedback`` topic);
- the rclpy message class of a type name (needed to create raw publishers and subscriptions);
- rclpy ``QoSProfile`` <-> rosbags ``Qos`` (what rosbag2 stores as ``offered_qos_profiles``);
- the header stamp of a serialized message, read from the CDR bytes without deserialising.
"""

from __future__ import annotations

import contextlib
import importlib
import struct
import sys
from functools import cache, lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rosbags.interfaces import (
    Nodetype,
)
from rosbags.typesys import (
    Stores,
    get_types_from_idl,
    get_types_from_msg,
    get_typestore,
)

from pcaif_bag.errors import UnknownTypeError

if TYPE_CHECKING:
    from rosbags.typesys.store import Typestore


__all__ = [
    "typestore",
    "ensure_type",
    "msg_class",
    "has_header",
    "header_stamp_ns",
    "NS_PER_S",
]

NS_PER_S = 1_000_000_000


@lru_cache(maxsize=1)
def typestore() -> Typestore:
    """The process-wide rosbags type store (Jazzy), extended on demand by :func:`ensure_type`."""
    return get_typestore(Stores.ROS2_JAZZY)


def _register_from_text(store: Typestore, msgtype: str, text: str, fmt: str = "msg") -> None:
    if fmt == "idl":
        types = get_types_from_idl(text)
    elif "=" * 80 in text:  # rosbag2 concatenated definition: main type, then "MSG: pkg/Name" blocks
        types = {}
        blocks = text.split("=" * 80 + "\n")
        types.update(get_types_from_msg(blocks[0], msgtype))
        for block in blocks[1:]:
            head, _, body = block.partition("\n")
            name = head.removeprefix("MSG: ").strip()
            if "/" in name and "/msg/" not in name:
                name = name.replace("/", "/msg/", 1)
            types.update(get_types_from_msg(body, name))
    else:
        types = get_types_from_msg(text, msgtype)
    store.register(types)


# the messages an action Name defines on its topics (the services' requests and replies are not recorded)
ACTION_PARTS = ("Goal", "Result", "Feedback", "FeedbackMessage")


def _share_dirs(pkg: str) -> list[Path]:
    """Where the interface files of ``pkg`` may be: its ament share directory, the venv's share/
    (where scripts/build_ws.sh installs the project's interfaces), the Python package (the PyPI
    wheels ship the interface files inside it)."""
    out = []
    try:
        from ament_index_python.packages import (  # lazy: ROS only where the bag meets a live graph; info/export run without
            PackageNotFoundError,
            get_package_share_directory,
        )

        with contextlib.suppress(PackageNotFoundError, OSError, ValueError):  # OSError: no AMENT_PREFIX_PATH at all
            out.append(Path(get_package_share_directory(pkg)))
    except ImportError:  # pragma: no cover - ament_index_python ships with rclpy
        pass
    out.append(Path(sys.prefix) / "share" / pkg)
    try:
        mod = importlib.import_module(f"{pkg}")
        out.extend(Path(base) for base in getattr(mod, "__path__", []))
    except ImportError:
        pass
    return out


def _installed_msg_file(msgtype: str) -> Path | None:
    pkg, _, name = msgtype.partition("/msg/")
    if not name:
        return None
    return next((c for c in (d / "msg" / f"{name}.msg" for d in _share_dirs(pkg)) if c.is_file()), None)


def _installed_action_file(msgtype: str) -> Path | None:
    """The ``.action`` file behind ``pkg/action/Name_Part`` (Part one of :data:`ACTION_PARTS`)."""
    pkg, _, rest = msgtype.partition("/action/")
    name, _, part = rest.rpartition("_")
    if not name or part not in ACTION_PARTS:
        return None
    return next((c for c in (d / "action" / f"{name}.action" for d in _share_dirs(pkg)) if c.is_file()), None)


def action_types(pkg: str, name: str, text: str) -> dict[str, Any]:
    """The rosbags type definitions of the action ``pkg/action/name`` from its ``.action`` text."""
    sections = [part for part in text.replace("\r\n", "\n").split("\n---")]
    if len(sections) != 3:
        raise ValueError(f"{pkg}/action/{name}: an action has a goal, a result and a feedback separated by '---', "
                         f"got {len(sections)} sections")
    base = f"{pkg}/action/{name}"
    types: dict[str, Any] = {}
    for part, body in zip(("Goal", "Result", "Feedback"), sections):
        types.update(get_types_from_msg(body.lstrip("-").strip("\n") + "\n", f"{base}_{part}"))
    types.update(get_types_from_msg(f"unique_identifier_msgs/UUID goal_id\n{base}_Feedback feedback\n",
                                    f"{base}_FeedbackMessage"))
    return types


def ensure_type(msgtype: str, msgdef: str | None = None, fmt: str = "msg", where: str = "") -> None:
    """Make ``msgtype`` known to the type store: already known, or from ``msgdef`` (a bag's stored
    definition), or from the installed interface package. Raises :class:`UnknownTypeError`."""
    store = typestore()
    if msgtype in store.fielddefs:
        return
    problems = []
    if msgdef:
        try:
            _register_from_text(store, msgtype, msgdef, fmt)
        except Exception as exc:  # rosbags raises several parser errors  # noqa: BLE001
            problems.append(f"its stored definition does not parse ({type(exc).__name__}: {exc})")
    if msgtype not in store.fielddefs:
        path = _installed_msg_file(msgtype)
        if path is not None:
            try:
                _register_from_text(store, msgtype, path.read_text())
            except Exception as exc:  # rosbags raises several parser errors: each is named  # noqa: BLE001
                problems.append(f"{path} does not parse ({type(exc).__name__}: {exc})")
    if msgtype not in store.fielddefs:
        path = _installed_action_file(msgtype)
        if path is not None:
            pkg, _, rest = msgtype.partition("/action/")
            try:
                store.register(action_types(pkg, rest.rpartition("_")[0], path.read_text()))
            except Exception as exc:  # rosbags raises several parser errors: each is named  # noqa: BLE001
                problems.append(f"{path} does not parse ({type(exc).__name__}: {exc})")
    if msgtype not in store.fielddefs:
        detail = "; ".join(problems) if problems else "no definition stored and no interface package installed"
        raise UnknownTypeError(f"{where}unknown message type {msgtype!r}: {detail}")
    # the dependencies must be known too
    for _, (kind, spec) in store.fielddefs[msgtype][1]:
        for dep in _names_in(kind, spec):
            try:
                ensure_type(dep)
            except UnknownTypeError as exc:
                raise UnknownTypeError(f"{where}unknown message type {msgtype!r}: its definition uses "
                                       f"{dep!r}, which is unknown ({exc})") from None


def _names_in(kind: Nodetype, spec: Any) -> list[str]:
    if kind == Nodetype.NAME:
        return [spec]
    if kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
        (k2, s2), _ = spec
        return _names_in(k2, s2)
    return []


@cache
def msg_class(msgtype: str) -> Any:
    """The rclpy (rosidl Python) class of ``pkg/msg/Name`` (or of an action's message,
    ``pkg/action/Name_Feedback`` …); :class:`UnknownTypeError` if absent."""
    parts = msgtype.split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or not all(parts):
        raise UnknownTypeError(f"{msgtype!r} is not a message type name (pkg/msg/Name)")
    pkg, kind, name = parts
    try:
        mod = importlib.import_module(f"{pkg}.{kind}")
        if kind == "action":
            action, _, part = name.rpartition("_")
            if part not in ACTION_PARTS:
                raise AttributeError(name)
            cls = getattr(mod, action)
            return getattr(cls, part) if part in ("Goal", "Result", "Feedback") else getattr(cls.Impl, part)
        return getattr(mod, name)
    except (ImportError, AttributeError):
        raise UnknownTypeError(
            f"unknown message type {msgtype!r}: no Python interface package {pkg!r} with {kind}/{name} is installed"
        ) from None


def has_header(msgtype: str) -> bool:
    """True if the type's first field is a ``std_msgs/msg/Header`` (its stamp then starts the CDR
    payload)."""
    try:
        ensure_type(msgtype)
    except UnknownTypeError:
        return False
    fields = typestore().fielddefs[msgtype][1]
    if not fields:
        return False
    _, (kind, spec) = fields[0]
    return bool(spec == "std_msgs/msg/Header")


_STAMP_LE = struct.Struct("<iI")
_STAMP_BE = struct.Struct(">iI")


def header_stamp_ns(data: bytes | memoryview) -> int:
    """Header stamp (ns) of a CDR-serialized message whose first field is a std_msgs/Header."""
    if len(data) < 12:
        raise ValueError(f"a {len(data)}-byte message cannot hold a header")
    little = data[1] & 1  # encapsulation kind: 0x0001 CDR_LE, 0x0000 CDR_BE
    sec, nsec = (_STAMP_LE if little else _STAMP_BE).unpack_from(data, 4)
    return int(sec) * NS_PER_S + int(nsec)
