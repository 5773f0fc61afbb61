"""Episode bookkeeping shared by the nodes: the arm's announcement of an episode and the stamp
of each of its steps (step t is stamped stamp0 + t·dt: every node computes the same stamp)."""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass
from typing import Any, Optional

__all__ = ["EpisodeInfo", "parse_start", "status_json"]


@dataclass(frozen=True)
class EpisodeInfo:
    episode: int
    letter: str
    steps: int
    stamp0_ns: int
    dt_ns: int

    def stamp_of(self, t: int) -> int:
        return self.stamp0_ns + t * self.dt_ns

    def step_of(self, stamp: int) -> Optional[int]:
        """The step a stamp belongs to, or None if it is not a stamp of this episode."""
        k, r = divmod(stamp - self.stamp0_ns, self.dt_ns)
        return int(k) if r == 0 and 0 <= k < self.steps else None

    @property
    def end_ns(self) -> int:
        return self.stamp_of(self.steps)

    def to_json(self) -> str:
        return json.dumps(asdict(self))

    @classmethod
    def from_json(cls, text: str) -> "EpisodeInfo":
        try:
            d = json.loads(text)
            info = cls(episode=int(d["episode"]), letter=str(d["letter"]), steps=int(d["steps"]),
                       stamp0_ns=int(d["stamp0_ns"]), dt_ns=int(d["dt_ns"]))
        except (ValueError, KeyError, TypeError) as exc:
            raise ValueError(f"malformed episode/begin message {text!r}: {exc}") from None
        if info.steps <= 0 or info.dt_ns <= 0 or info.stamp0_ns < 0 or info.episode < 0 or len(info.letter) != 1:
            raise ValueError(f"invalid episode/begin message {text!r}")
        return info


def parse_start(text: str) -> tuple[str, Optional[int]]:
    """'a' → ('a', None); 'b 4' → ('b', 4). Raises ValueError with the reason."""
    parts = text.split()
    if not parts or len(parts) > 2 or len(parts[0]) != 1:
        raise ValueError(f"episode/start wants a letter and optionally an episode index ('b' or 'b 4'), got {text!r}")
    index = None
    if len(parts) == 2:
        try:
            index = int(parts[1])
        except ValueError:
            raise ValueError(f"episode index must be an integer, got {parts[1]!r}") from None
        if index < 0:
            raise ValueError(f"episode index must be ≥ 0, got {index}")
    return parts[0], index


def status_json(node: str, event: str, **fields: Any) -> str:
    """An ``episode/status`` event: JSON {node, event, wall_ns, ...fields}. ``wall_ns`` is the
    node's system clock when it made the event; it orders events of different nodes by cause
    (e.g. a parameter change against the next episode's begin) where the arrival order at a
    recorder, over separate DDS writers, need not. Nodes on several machines need synced clocks."""
    return json.dumps({"node": node, "event": event, "wall_ns": time.time_ns(), **fields}, default=str)
