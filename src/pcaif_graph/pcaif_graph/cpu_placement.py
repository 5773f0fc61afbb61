"""Which CPUs each node's process runs on: ``pcaif graph run --cpu-affinity`` and the
``placement`` of :class:`~pcaif_graph.processes.GraphProcesses`, given to the nodes as their
``cpu_affinity`` parameter.

In the lockstep every message wakes two threads of its reader's process, the middleware's receive
thread and then the executor's. A process whose threads share one CPU hands the message over on
that CPU. When the kernel places each thread where it likes, the handover often crosses CPUs,
and sometimes the whole graph settles into a slow placement.

Measured on this 2-CPU machine (docs/graph.md, "Speed"):
- pinned by hand the same way, ``scripts/bench_graph.py --episodes 100`` alternating: unpinned
  383–1,009 steps/s over nine runs, spread 932–1,251 over ten;
- ``bench_graph.py --cpu-affinity none|spread`` alternating five times on a slower hour: medians
  819 and 846.
The median moves little; the slow placements (383 and 637 unpinned, 800 at worst spread) go.

``SPREAD`` gives each node one CPU, round robin over the CPUs this process may use, in the order
of :data:`SPREAD_ORDER`. With two CPUs, the controller shares one with the visual network and the
arm shares the other with the motor network, the best of the three pairings measured: the arm and
the motor node get m*ₜ first, the visual node its target after it. With four CPUs or more, every
node gets a CPU of its own. A part of a graph split over hosts (``--nodes``) deals its own nodes
the same way, and the round robin starts at the CPU of index ROS_DOMAIN_ID (modulo the CPUs), so
graphs in two domains on one machine mirror each other instead of stacking up.

By default the spread applies to the lockstep only. In real time the CPUs belong to the real-time
set-up, with ``thread_priority`` and ``lock_memory``, and are chosen per node, as for ros2_control's
controller_manager. A node's own ``cpu_affinity`` (from ``--set`` or ``--params``) is always kept.
No ROS import.
"""

from __future__ import annotations

import enum
import os
from collections.abc import Mapping, Sequence
from typing import Any

__all__ = ["Placement", "SPREAD_ORDER", "spread", "place", "placement_of"]

SPREAD_ORDER = ("aif_controller", "arm_sim", "visual_pcrnn", "motor_pcrnn")


class Placement(enum.Enum):
    """How the runner pins the nodes' processes: ``SPREAD`` one CPU each (see the module), ``NONE``
    wherever the kernel puts them."""

    SPREAD = "spread"
    NONE = "none"


def spread(cpus: list[int], names: Sequence[str] = SPREAD_ORDER, first: int = 0) -> dict[str, int]:
    """Each of the nodes ``names`` (those this process starts) on one CPU, round robin over
    ``cpus`` (sorted) in the order of :data:`SPREAD_ORDER`, from the CPU at index ``first``
    (modulo their number): graphs in different ROS domains start at different CPUs, so two on one
    machine do not stack their controllers on the same CPU."""
    if not cpus:
        raise ValueError("spread: no CPU to place the nodes on")
    ordered = sorted(cpus)
    here = [name for name in SPREAD_ORDER if name in names]
    return {name: ordered[(first + k) % len(ordered)] for k, name in enumerate(here)}


def place(params: Mapping[str, Mapping[str, Any]], placement: Placement | None,
          cpus: list[int] | None = None, names: Sequence[str] = SPREAD_ORDER,
          first: int = 0) -> dict[str, dict[str, Any]]:
    """``params`` (per node) with ``cpu_affinity`` filled in by ``placement`` for every node of
    ``names`` that has none of its own (:func:`spread`, from ``first``). ``None`` means ``SPREAD``
    for the nodes whose clock is the lockstep and nothing for the real-time ones. ``cpus``: those
    to spread over (default: the CPUs this process may use); with one CPU there is nothing to
    spread, and the parameters come back unchanged."""
    out = {name: dict(values) for name, values in params.items()}
    if placement is Placement.NONE:
        return out
    available = sorted(os.sched_getaffinity(0)) if cpus is None else sorted(cpus)
    if len(available) < 2:
        return out
    slots = spread(available, names, first)
    for name, values in out.items():
        if name not in slots or str(values.get("cpu_affinity", "") or "").strip():
            continue
        if placement is None and values.get("clock", "lockstep") != "lockstep":
            continue
        values["cpu_affinity"] = str(slots[name])
    return out


def placement_of(args: Any) -> Placement | None:
    """The placement ``pcaif graph run --cpu-affinity`` asks for (None: by each node's clock)."""
    value = getattr(args, "cpu_affinity", None)
    return Placement(value) if value else None
