"""The ``episode/status`` events, defined once (no ROS import): what the nodes publish, what the
runner, the bag replay and the bag tools read.

An event is a JSON object ``{node, event, wall_ns, ...fields, run_id}`` in a ``std_msgs/String``:

- ``node``: the node's name; ``event``: one of :class:`StatusEvent`;
- ``wall_ns``: the node's system clock when it made the event. It orders events of different
  nodes by cause (e.g. a parameter change against the next episode's begin) where the arrival
  order at a recorder, over separate DDS writers, need not. Nodes on several machines need synced
  clocks. Bags recorded before events carried it have none (``None`` here);
- ``run_id``: the node's run id, absent for a node started without one;
- the event's own fields (:data:`REQUIRED_FIELDS` lists those every event of a kind carries).

:meth:`StatusMessage.from_json` validates and raises :class:`StatusError` naming the problem; a
reader that tolerates malformed events catches it.
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

__all__ = ["StatusEvent", "StatusMessage", "StatusError", "REQUIRED_FIELDS"]


class StatusEvent(str, Enum):
    """The kinds of ``episode/status`` events (the value is the JSON ``event``)."""

    BEGIN = "begin"  # the arm began an episode (the fields of its episode/begin)
    DONE = "done"  # a node finished an episode (its counts; the arm: wall time, latencies)
    SUMMARY = "summary"  # the controller's end of an episode: tracking error, active fraction
    ABORTED = "aborted"  # a node gave up an episode (the reason)
    ERROR = "error"  # a step or a start failed (the reason)
    REJECTED = "rejected"  # an invalid or foreign input message (topic, reason, count so far)
    PARAMETERS = "parameters"  # run-time parameter changes the node accepted (values)
    ENDPOINTS = "endpoints"  # matched peers per publisher and subscription topic (readiness)
    MALFORMED = "malformed"  # made by a reader for a message it could not read (reason); never sent

    def __str__(self) -> str:
        return self.value


REQUIRED_FIELDS: dict[StatusEvent, tuple[str, ...]] = {
    StatusEvent.BEGIN: ("episode",),
    StatusEvent.DONE: ("episode",),
    StatusEvent.SUMMARY: ("episode",),
    StatusEvent.ABORTED: ("reason",),
    StatusEvent.ERROR: ("reason",),
    StatusEvent.REJECTED: ("reason",),
    StatusEvent.PARAMETERS: ("values",),
    StatusEvent.ENDPOINTS: ("publishers", "subscriptions"),
    StatusEvent.MALFORMED: ("reason",),
}

_HEADER = ("node", "event", "wall_ns", "run_id")


class StatusError(ValueError):
    """An ``episode/status`` message that is not a valid event (the message says why)."""


@dataclass(frozen=True)
class StatusMessage(Mapping[str, Any]):
    """One ``episode/status`` event. Its fields read as a mapping of the JSON object
    (``ev["reason"]``, ``ev.get("episode")``; ``ev["event"]`` is the :class:`StatusEvent`)."""

    node: str
    event: StatusEvent
    fields: Mapping[str, Any] = field(default_factory=dict)
    wall_ns: int | None = None
    run_id: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.node, str) or not self.node:
            raise StatusError(f"a status event needs its node's name, got {self.node!r}")
        try:
            object.__setattr__(self, "event", StatusEvent(self.event))
        except ValueError:
            kinds = ", ".join(e.value for e in StatusEvent)
            raise StatusError(f"unknown status event {self.event!r} from {self.node} (known: {kinds})") from None
        clash = [k for k in _HEADER if k in self.fields]
        if clash:
            raise StatusError(f"{self.event.value} event of {self.node}: {clash} are not fields of the event")
        missing = [k for k in REQUIRED_FIELDS[self.event] if k not in self.fields]
        if missing:
            raise StatusError(f"{self.event.value} event of {self.node} without {', '.join(missing)}")
        if self.wall_ns is not None and (isinstance(self.wall_ns, bool) or not isinstance(self.wall_ns, int)):
            raise StatusError(f"{self.event.value} event of {self.node}: wall_ns must be an integer, "
                              f"got {self.wall_ns!r}")
        if not isinstance(self.run_id, str):
            raise StatusError(f"{self.event.value} event of {self.node}: run_id must be a string, got {self.run_id!r}")
        object.__setattr__(self, "fields", dict(self.fields))

    @classmethod
    def now(cls, node: str, event: StatusEvent, run_id: str = "", **fields: Any) -> StatusMessage:
        """An event made now (``wall_ns``: this machine's system clock)."""
        return cls(node, event, fields, time.time_ns(), run_id)

    @property
    def episode(self) -> Any:
        """The episode index the event is about (None when it names none)."""
        return self.fields.get("episode")

    def as_dict(self) -> dict[str, Any]:
        """The JSON object: node, event, wall_ns (when known), the fields, run_id (when set)."""
        out: dict[str, Any] = {"node": self.node, "event": self.event.value}
        if self.wall_ns is not None:
            out["wall_ns"] = self.wall_ns
        out.update(self.fields)
        if self.run_id:
            out["run_id"] = self.run_id
        return out

    def to_json(self) -> str:
        return json.dumps(self.as_dict(), default=str)

    @classmethod
    def from_json(cls, text: str) -> StatusMessage:
        """Parse and validate one event; :class:`StatusError` naming the problem otherwise."""
        try:
            d = json.loads(text)
        except (TypeError, ValueError) as exc:
            raise StatusError(f"status message is not JSON ({exc}): {str(text)[:80]!r}") from None
        if not isinstance(d, dict):
            raise StatusError(f"status message is not a JSON object: {str(text)[:80]!r}")
        for key in ("node", "event"):
            if key not in d:
                raise StatusError(f"status message without {key!r}: {str(text)[:80]!r}")
        fields = {k: v for k, v in d.items() if k not in _HEADER}
        return cls(d["node"], d["event"], fields, d.get("wall_ns"), d.get("run_id", ""))

    @classmethod
    def malformed(cls, reason: str) -> StatusMessage:
        """What a tolerant reader keeps of a message it could not read."""
        return cls("?", StatusEvent.MALFORMED, {"reason": reason})

    # -- read as the JSON object ----------------------------------------------------------------
    def __getitem__(self, key: str) -> Any:
        if key == "event":
            return self.event
        if key == "node":
            return self.node
        if key == "wall_ns" and self.wall_ns is not None:
            return self.wall_ns
        if key == "run_id" and self.run_id:
            return self.run_id
        return self.fields[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self.as_dict())

    def __len__(self) -> int:
        return len(self.as_dict())
