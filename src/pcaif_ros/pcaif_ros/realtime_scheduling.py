"""Real-time scheduling of a node's process, the ros2_control way.

ros2_control's ``controller_manager`` runs its control loop with ``SCHED_FIFO`` at its
``thread_priority`` parameter (default 50), can lock its memory (``lock_memory``) and pin itself
to CPUs (``cpu_affinity``), and warns when the OS refuses. The graph's nodes take the same three
parameters (:class:`pcaif_ros.node_parameters.NodeParameters`) and, with ``clock`` realtime,
:func:`apply_scheduling` applies them to every thread of the process: the executor's and the
middleware's (its receive threads carry the step's inputs), and the threads made later inherit
them. A FIFO thread runs before every normal one on its core, so the body's boundary, the
networks' steps and the controller's command are not queued behind other work on a busy machine.

The OS may refuse (no ``CAP_SYS_NICE`` or an ``RLIMIT_RTPRIO`` below the priority, no
``CAP_IPC_LOCK`` for a memory lock, a CPU not in the process's set): :func:`apply_scheduling`
returns what it applied and what failed and why; the node logs the first as information, the
second as warnings, and runs on with the OS's defaults for those. ``cpu_affinity`` alone applies
in the lockstep too (where ``pcaif graph run`` gives each node one CPU by default).
Linux keeps 5 % of each second for normal threads (``/proc/sys/kernel/sched_rt_runtime_us``), so
a FIFO node that spun would not lock the machine up. No ROS import.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import os
import threading
from collections.abc import Callable
from dataclasses import dataclass

__all__ = ["SchedulingRequest", "SchedulingOutcome", "apply_scheduling", "parse_cpus", "process_threads"]

MCL_CURRENT, MCL_FUTURE = 1, 2  # <sys/mman.h>


@dataclass(frozen=True)
class SchedulingRequest:
    """What a node asks of the OS: ``priority`` 1–99 is SCHED_FIFO at that priority, 0 the OS's
    default scheduler; ``lock_memory``: mlockall(current and future pages); ``cpus``: the CPUs the
    process may run on (empty: all it has)."""

    priority: int = 0
    lock_memory: bool = False
    cpus: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        if not 0 <= self.priority <= 99:
            raise ValueError(f"thread_priority: {self.priority} is outside [0, 99]")
        if any(c < 0 for c in self.cpus):
            raise ValueError(f"cpu_affinity: CPU numbers are ≥ 0, got {list(self.cpus)}")

    @property
    def empty(self) -> bool:
        return self.priority == 0 and not self.lock_memory and not self.cpus


def parse_cpus(text: str) -> tuple[int, ...]:
    """``"0,1"`` or ``"1"`` → the CPU numbers; ``""`` → (); ValueError naming what is wrong."""
    text = text.strip()
    if not text:
        return ()
    out = []
    for raw in text.split(","):
        part = raw.strip()
        if not part.isdigit():
            raise ValueError(f"cpu_affinity: {text!r} is not a comma-separated list of CPU numbers (e.g. '1' or '0,1')")
        out.append(int(part))
    if len(set(out)) != len(out):
        raise ValueError(f"cpu_affinity: {text!r} names a CPU twice")
    return tuple(out)


def process_threads() -> list[int]:
    """The thread ids of this process (Linux: /proc/self/task)."""
    try:
        return sorted(int(t) for t in os.listdir("/proc/self/task"))
    except OSError:
        return [threading.get_native_id()]


def _each_thread(action: Callable[[int], None]) -> None:
    """``action(tid)`` on every thread of the process, listed again until no new one appears (a
    thread started meanwhile by one not yet reached would otherwise keep the old setting; one
    started later by a thread already reached inherits it); a thread that ended meanwhile is
    skipped."""
    done: set[int] = set()
    while True:
        new = [tid for tid in process_threads() if tid not in done]
        if not new:
            return
        for tid in new:
            with contextlib.suppress(ProcessLookupError):
                action(tid)
        done.update(new)


def _why(exc: OSError) -> str:
    return os.strerror(exc.errno) if exc.errno else str(exc)


@dataclass(frozen=True)
class SchedulingOutcome:
    """What :func:`apply_scheduling` did: the settings applied (in words, e.g. 'SCHED_FIFO 50') and
    what the OS refused, one sentence each naming the setting and the reason."""

    applied: tuple[str, ...]
    failed: tuple[str, ...]


def apply_scheduling(req: SchedulingRequest) -> SchedulingOutcome:
    """Apply ``req`` to every thread of this process; nothing is raised for what the OS refuses."""
    applied: list[str] = []
    failed: list[str] = []
    if req.cpus:
        try:
            _each_thread(lambda tid: os.sched_setaffinity(tid, set(req.cpus)))
            applied.append(f"CPUs {','.join(map(str, req.cpus))}")
        except OSError as exc:
            failed.append(f"cpu_affinity {','.join(map(str, req.cpus))} refused by the OS ({_why(exc)}; "
                          f"this process may use CPUs {sorted(os.sched_getaffinity(0))})")
    if req.lock_memory:
        libc = ctypes.CDLL(ctypes.util.find_library("c"), use_errno=True)
        if libc.mlockall(MCL_CURRENT | MCL_FUTURE) == 0:
            applied.append("memory locked")
        else:
            err = ctypes.get_errno()
            failed.append(f"lock_memory refused by the OS (mlockall: {os.strerror(err)}; needs CAP_IPC_LOCK or a "
                          "memlock limit above the process's size, ulimit -l)")
    if req.priority > 0:
        try:
            _each_thread(lambda tid: os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(req.priority)))
            applied.append(f"SCHED_FIFO {req.priority}")
        except OSError as exc:
            failed.append(f"thread_priority {req.priority} (SCHED_FIFO) refused by the OS ({_why(exc)}; needs "
                          f"CAP_SYS_NICE or an rtprio limit ≥ {req.priority}, ulimit -r); the node runs at the "
                          "default priority")
    return SchedulingOutcome(tuple(applied), tuple(failed))
