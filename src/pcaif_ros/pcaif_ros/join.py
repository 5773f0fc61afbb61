"""Exact-stamp join of several input streams: a step is complete when every input carries the
same stamp. Partial steps remember when their first input arrived, for timeouts."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

__all__ = ["StampJoin"]


class StampJoin:
    def __init__(self, keys: Sequence[str], clock: Callable[[], float] = time.monotonic) -> None:
        self.keys = tuple(keys)
        self.clock = clock
        self._pending: dict[int, dict[str, Any]] = {}
        self._since: dict[int, float] = {}
        self._reported: set[int] = set()

    def add(self, key: str, stamp: int, value: Any) -> dict[str, Any] | None:
        """Store one input; returns all inputs of the stamp once complete (and forgets them)."""
        if key not in self.keys:
            raise KeyError(key)
        slot = self._pending.get(stamp)
        if slot is None:
            slot = self._pending[stamp] = {}
            self._since[stamp] = self.clock()
        if key in slot:
            raise ValueError(f"two '{key}' messages with stamp {stamp}")
        slot[key] = value
        if len(slot) == len(self.keys):
            del self._pending[stamp], self._since[stamp]
            self._reported.discard(stamp)
            return slot
        return None

    def pending(self) -> dict[int, list[str]]:
        """{stamp: keys received} of the partial steps."""
        return {s: sorted(slot) for s, slot in self._pending.items()}

    def discard(self, stamp: int) -> list[str]:
        """Forget the partial step ``stamp``; the keys it had."""
        self._since.pop(stamp, None)
        self._reported.discard(stamp)
        return sorted(self._pending.pop(stamp, {}))

    def take(self, stamp: int) -> dict[str, Any]:
        """Forget the partial step ``stamp``; the inputs it had, by key."""
        self._since.pop(stamp, None)
        self._reported.discard(stamp)
        return self._pending.pop(stamp, {})

    def drop_before(self, stamp: int) -> int:
        """Forget partial steps older than ``stamp``; returns how many."""
        old = [s for s in self._pending if s < stamp]
        for s in old:
            del self._pending[s], self._since[s]
        self._reported = {s for s in self._reported if s >= stamp}
        return len(old)

    def expired(self, timeout: float, remove: bool = False) -> list[tuple[int, list[str], list[str]]]:
        """Partial steps waiting longer than ``timeout`` s, each reported once: (stamp, have, missing).
        They are kept (a late input still completes the step) unless ``remove``."""
        now = self.clock()
        out = []
        for s in [s for s, t0 in self._since.items() if now - t0 > timeout and s not in self._reported]:
            have = sorted(self._pending[s])
            out.append((s, have, [k for k in self.keys if k not in have]))
            if remove:
                del self._pending[s], self._since[s]
            else:
                self._reported.add(s)
        return out

    def __len__(self) -> int:
        return len(self._pending)
