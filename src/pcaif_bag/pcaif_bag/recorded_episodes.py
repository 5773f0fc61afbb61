"""A bag's episodes as the lockstep replay (:mod:`pcaif_bag.player`) plays them back: per episode
its ``episode/start`` request and its stepped messages grouped by step; and the re-stamping that
puts a recorded step's message on the live graph's step (the graph joins by exact stamp).

Read from the bag alone (no ROS context)."""

from __future__ import annotations

import bisect
import struct
from collections.abc import Callable
from dataclasses import dataclass

from pcaif_bag.bagio import Bag, BagMessage, episodes
from pcaif_bag.errors import BagError
from pcaif_bag.typesupport import NS_PER_S

__all__ = ["RecordedEpisode", "recorded_episodes", "restamp", "stamp_of"]

# the header stamp (sec int32, nanosec uint32) is the first field after the 4-byte CDR header
_STAMP = struct.Struct("<iI")


def restamp(data: bytes | memoryview, stamp_ns: int) -> bytes:
    """The CDR bytes of a message with a header, its stamp replaced by ``stamp_ns``."""
    buf = bytearray(data)
    if not buf[1] & 1:
        raise BagError("big-endian CDR cannot be re-stamped")
    _STAMP.pack_into(buf, 4, *divmod(int(stamp_ns), NS_PER_S))
    return bytes(buf)


def stamp_of(data: bytes | memoryview) -> int:
    """The header stamp (ns) of a message's little-endian CDR bytes."""
    sec, nsec = _STAMP.unpack_from(data, 4)
    return int(sec) * NS_PER_S + int(nsec)


@dataclass(frozen=True)
class RecordedEpisode:
    start: BagMessage  # its episode/start request
    label: str  # that request's text (the letter, its index, the run id)
    steps: list[list[BagMessage]]  # per step, the messages recorded for it, in bag order


def recorded_episodes(bag: Bag, start_topic: str, stepped: set[str], namespace: str | None,
                      warn: Callable[[str], object]) -> list[RecordedEpisode]:
    """The bag's episodes in bag order.

    With the arm's ``episode/begin`` announcements in the bag, the k-th start request goes with
    the k-th announced episode and a message belongs to the episode whose stamps
    [stamp0, stamp0 + steps·dt) hold its header stamp (``warn`` is told when starts and begins
    differ in number: the first of each are paired). Without them (a demonstration bag), the
    messages logged between two start requests belong to the first one. Within an episode, step
    k is the k-th distinct header stamp of the ``stepped`` topics."""
    starts = list(bag.messages([start_topic]))
    if not starts:
        raise BagError(f"{bag.path}: no episode/start message to replay")
    by_stamp: list[dict[int, list[BagMessage]]] = [{} for _ in starts]
    announced = [e for e in episodes(bag, namespace) if "stamp0" in e and "dt_ns" in e]
    if bag.graph_topic("begin", namespace, required=False) and announced:
        if len(announced) != len(starts):
            warn(f"{bag.path}: {len(starts)} episode starts but {len(announced)} begins: "
                 f"replaying the first {min(len(starts), len(announced))}")
            starts, by_stamp = starts[: len(announced)], by_stamp[: len(announced)]
        spans = [(int(e["stamp0"]), int(e["stamp0"]) + int(e["steps"]) * int(e["dt_ns"])) for e in announced]
        for m in bag.messages(sorted(stepped)):
            s = stamp_of(m.data)
            for i, (lo, hi) in enumerate(spans[: len(starts)]):
                if lo <= s < hi:
                    by_stamp[i].setdefault(s, []).append(m)
                    break
    else:
        times = [m.timestamp for m in starts]
        for m in bag.messages(sorted(stepped)):
            i = bisect.bisect_right(times, m.timestamp) - 1
            if i >= 0:
                by_stamp[i].setdefault(stamp_of(m.data), []).append(m)
    return [RecordedEpisode(start=m, label=bag.deserialize(m).data, steps=[steps[s] for s in sorted(steps)])
            for m, steps in zip(starts, by_stamp)]
