"""ROS domain ids for the tests, leased machine-wide: every test process (a pytest-xdist worker, or
another checkout's suite running at the same time on this machine) takes a small pool of ids of
its own, each held by an exclusive lock on a file under the system's temporary folder while the
process lives, and hands them out round-robin. Two processes never share a domain, so their
graphs never see each other's nodes."""

from __future__ import annotations

import fcntl
import itertools
import os
import tempfile
from pathlib import Path
from typing import IO

__all__ = ["domain_id"]

FIRST, LAST = 10, 232  # Fast DDS's ports allow domain ids up to 232
POOL = 4  # ids per process: a graph's processes may still be leaving when the next test starts
LOCKS = Path(tempfile.gettempdir()) / "pcaif-ros-domains"
_held: list[tuple[int, IO[str]]] = []
_turn = itertools.count()


def _lease() -> None:
    LOCKS.mkdir(exist_ok=True)
    span = LAST - FIRST + 1
    start = (os.getpid() * 7) % span
    for k in range(span):
        dom = FIRST + (start + k) % span
        f = open(LOCKS / f"{dom}.lock", "w")  # held open (the lease) for the life of the process  # noqa: SIM115
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.close()
            continue
        _held.append((dom, f))
        if len(_held) == POOL:
            return
    if not _held:
        raise RuntimeError(f"every ROS domain id {FIRST}..{LAST} is leased by another test process ({LOCKS})")


def domain_id() -> int:
    """A ROS domain id that no other process on this machine is using (round-robin over this
    process's pool)."""
    if not _held:
        _lease()
    return _held[next(_turn) % len(_held)][0]
