"""The recorder node: raw subscriptions -> a rosbag2 directory (MCAP by default, sqlite3 on request).

Run alone or from ``pcaif graph run --bag DIR``::

    ros2 run pcaif_bag recorder --ros-args -p output:=BAG [-p storage:=sqlite3] \\
        [-p topics:="['/pcaif/o_v', ...]"] [-p regex:='^/pcaif/'] [-p stamp:=header]
    python -m pcaif_bag.recorder --ros-args -p output:=BAG

Parameters:

- ``output`` (string, required): the bag directory; it must not exist (never overwritten).
- ``storage``: ``mcap`` (default) or ``sqlite3``.
- ``topics`` (string array): fully resolved topic names; empty with no ``regex``: every topic
  (except ``/rosout``, ``/parameter_events`` and hidden ones), discovered for as long as it runs.
  A topic is subscribed once it has a publisher: the publishers' QoS decides the subscription's
  (reliable if all are, transient-local if all are) and is stored as its offered QoS.
- ``regex``: also record topics whose name matches (``re.search``).
- ``exclude``: regex of topic names never recorded.
- ``stamp``: ``receive`` (default: the time the message arrived) or ``header`` (the message's
  header stamp where its type starts with a std_msgs/Header, the receive time otherwise).
- ``qos_depth``: subscription history depth (keep-last), default 10000.
- ``discovery_period``: seconds between topic discoveries, default 0.1.

Messages are written unchanged (the serialized CDR bytes), with their type, definition, type
hash and the QoS profiles their publishers offered (rosbag2's ``offered_qos_profiles``). Reception
and writing are decoupled by a queue and a writer thread (:class:`~pcaif_bag.bag_sink.BagSink`).
SIGINT or SIGTERM: the subscriptions are drained, the queue flushed and the bag finalised
(``metadata.yaml``, MCAP summary), exit code 0.
Refusing to overwrite, an unwritable directory or a full disk: a clear error, exit code 2. Messages
DDS reports lost on the way to the recorder from a reliable publisher (``message_lost`` events: a
writer no longer had them when they were asked for again) are logged as they happen; the bag is
finalised and the exit code is 4. (A loss DDS learns of only after the recorder stopped, at the
writer's next heartbeat, is not seen.)
"""

from __future__ import annotations

import contextlib
import json
import sys
import time
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.impl.rcutils_logger import RcutilsLogger
from rclpy.node import Node

from pcaif_bag.bag_sink import BagSink
from pcaif_bag.errors import BagError, RecorderError
from pcaif_bag.topic_recorder import DEFAULT_EXCLUDE, Recorder
from pcaif_ros.process import STOP_PARENT, RosProcess

__all__ = ["main"]


ORPHAN_GRACE = 6.0  # s an orphaned recorder waits for the stopping nodes (they flush for up to 5 s)
LOST_EXIT_CODE = 4  # the bag is finalised but misses messages DDS reported lost


def _string_list(value: object) -> list[str]:
    if value is None:
        return []
    if isinstance(value, str):
        return [t.strip() for t in value.split(",") if t.strip()]
    if not isinstance(value, Iterable):
        raise RecorderError(f"topics must be a list of names or a comma-separated string, got {value!r}")
    return [str(t).strip() for t in value if str(t).strip()]



@dataclass(frozen=True)
class RecorderSettings:
    """The recorder node's parameters (see the module docstring)."""

    output: str
    storage: str
    topics: list[str]
    regex: str
    exclude: str
    stamp: str
    depth: int
    period: float


def _declare_settings(node: Node) -> RecorderSettings:
    """Declare the node's parameters and check them (RecorderError with the reason)."""
    def declare(name: str, default: Any, desc: str, ptype: int | None = None, dynamic: bool = False) -> Any:
        d = ParameterDescriptor(description=desc, dynamic_typing=dynamic)
        if ptype is not None:
            d.type = ptype
        return node.declare_parameter(name, default, d).value

    settings = RecorderSettings(
        output=declare("output", "", "bag directory to create (must not exist)"),
        storage=declare("storage", "mcap", "storage plug-in: mcap or sqlite3"),
        topics=_string_list(declare("topics", None, "fully resolved topic names (empty: all topics)", dynamic=True)),
        regex=declare("regex", "", "also record topics matching this regular expression"),
        exclude=declare("exclude", DEFAULT_EXCLUDE, "never record topics matching this regular expression"),
        stamp=declare("stamp", "receive", "timestamps: 'receive' (arrival time) or 'header' (header stamp)"),
        depth=declare("qos_depth", 10000, "subscription history depth"),
        period=declare("discovery_period", 0.1, "seconds between topic discoveries"),
    )
    if not settings.output:
        raise RecorderError("parameter 'output' (the bag directory) is required")
    if not (0.001 <= float(settings.period) <= 60.0):
        raise RecorderError(f"discovery_period must be in [0.001, 60] s, got {settings.period}")
    return settings


def _open_bag(node: Node, settings: RecorderSettings) -> tuple[BagSink, Recorder]:
    """Create the bag (never over an existing one) and the recorder that feeds it."""
    sink = BagSink(settings.output, settings.storage, custom={
        "pcaif_bag.stamp": settings.stamp,
        "pcaif_bag.topics": json.dumps(settings.topics),
        "pcaif_bag.regex": settings.regex,
    })
    rec = Recorder(node, sink, settings.topics, settings.regex, settings.exclude, settings.stamp, settings.depth)
    node.get_logger().info(
        f"recording into {sink.path} ({settings.storage}); "
        + (f"topics {settings.topics}" if settings.topics else "") + (f" regex {settings.regex!r}" if settings.regex else "")
        + ("all topics" if rec.all_topics else ""))
    return sink, rec


def _record_until_stopped(proc: RosProcess, rec: Recorder, sink: BagSink, period: float, log: RcutilsLogger) -> None:
    """Discover topics every ``period`` s and take messages, until a signal or a write error."""
    t_start = time.monotonic()
    next_discovery = 0.0
    warned_missing = False
    last_call = None
    while sink.error is None:
        why = proc.stopping
        if why and why != STOP_PARENT:
            break
        if last_call is None and why == STOP_PARENT:
            # the nodes stop too, and send what they still have: record until they are gone
            log.warning("the graph runner that started this recorder is gone: finishing the bag once the "
                        "publishers have left")
            last_call = time.monotonic() + ORPHAN_GRACE
        if last_call is not None and (time.monotonic() > last_call or not rec.publishers_left()):
            break
        now = time.monotonic()
        if now >= next_discovery:
            rec.discover()
            next_discovery = now + period
            if rec.wanted and not warned_missing and now - t_start > 5.0 and rec.missing():
                log.warning(f"still waiting for topics {rec.missing()}")
                warned_missing = True
        proc.spin_once(min(0.05, period))


def _finish_recording(rec: Recorder, sink: BagSink, log: RcutilsLogger) -> int:
    """Take what the subscriptions still hold; the exit code (a write error is raised)."""
    rec.drain()
    if sink.error is not None:
        raise sink.error
    if rec.lost:
        log.error(f"{sum(rec.lost.values())} message(s) never reached the recorder (DDS reported them lost: "
                  f"{rec.lost}); the bag holds everything else")
        return LOST_EXIT_CODE
    return 0


def _close_bag(sink: BagSink, rec: Recorder | None, log: RcutilsLogger, code: int) -> int:
    """Finalise the bag and print what it holds; the exit code (2 when finalising failed)."""
    sink.close()
    if sink.error is not None and code == 0:
        log.error(str(sink.error))
        code = 2
    summary = ", ".join(f"{t}: {n}" for t, n in sorted(sink.counts.items()))
    if sink.first_ns is not None and sink.last_ns > sink.first_ns:
        span = (sink.last_ns - sink.first_ns) / 1e9
        summary += f"; {span:.2f} s, {(sink.received - 1) / span:.0f} msgs/s"
    lost = sum(rec.lost.values()) if rec is not None else 0
    msg = (f"bag {sink.path}: {sink.written} messages written of {sink.received} received"
           f"{f', {sink.dropped} NOT written' if sink.dropped else ''}"
           f"{f', {lost} LOST before the recorder' if lost else ''} ({summary})")
    print(f"pcaif_bag recorder: {msg}", file=sys.stderr)
    return code


def run(args: list[str] | None = None) -> int:
    proc = RosProcess(args)
    node = proc.node("pcaif_bag_recorder", automatically_declare_parameters_from_overrides=False)
    log = node.get_logger()
    sink: BagSink | None = None
    rec: Recorder | None = None
    code = 0
    try:
        settings = _declare_settings(node)
        sink, rec = _open_bag(node, settings)
        _record_until_stopped(proc, rec, sink, float(settings.period), log)
        code = _finish_recording(rec, sink, log)
    except BagError as exc:  # RecorderError, UnknownTypeError of a requested topic
        log.error(str(exc))  # the node logger writes to stderr (and /rosout)
        code = 2
    except Exception as exc:  # still finalise what was written (finally), and say what happened  # noqa: BLE001
        log.error(f"recorder failed: {type(exc).__name__}: {exc}")
        code = 1
    finally:
        if sink is not None:
            code = _close_bag(sink, rec, log, code)
        with contextlib.suppress(Exception):  # the bag is finalised; a failing rclpy shutdown must not change its exit code
            proc.close()
    return code


def main(args: list[str] | None = None) -> int:
    return run(sys.argv if args is None else args)


if __name__ == "__main__":
    sys.exit(main())
