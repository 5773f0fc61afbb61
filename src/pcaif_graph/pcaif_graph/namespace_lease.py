"""This machine's lease of a graph's namespace in its ROS domain. A runner (``pcaif graph run``,
``pcaif graph experiment``) holds an exclusive lock on a file named for the ROS domain id and the
namespace, under the system's temporary folder, until its graph has stopped; the operating system
lets go of it when the process ends, however it ends. A second runner on this machine is therefore
refused at once and for certain, whatever DDS discovery has seen by then (on a loaded machine it
can take longer than the guard's wait). Graphs on other hosts and nodes started by hand hold no
lease: discovery finds those (:mod:`pcaif_graph.namespace_guard`)."""

from __future__ import annotations

import fcntl
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import IO

__all__ = ["LEASES", "NamespaceLease", "lease_namespace"]

LEASES = Path(tempfile.gettempdir()) / "pcaif-graph-namespaces"


@dataclass
class NamespaceLease:
    """A held lease; :meth:`release` lets go of it (closing the process does too)."""

    path: Path
    file: IO[str] | None

    def release(self) -> None:
        if self.file is not None:
            self.file.close()  # closing the descriptor releases the lock
            self.file = None


def _path(domain_id: int, namespace: str) -> Path:
    name = namespace.strip("/").replace("/", "~") or "~"  # "/" is the root namespace
    return LEASES / f"domain{domain_id}-{name}.lock"


def lease_namespace(domain_id: int, namespace: str, holder: str = "pcaif graph run") -> NamespaceLease | str:
    """The lease of ``namespace`` in ROS domain ``domain_id`` for ``holder`` (the command, as the
    next one is told), or, when another process holds it, who that is ("pcaif graph run, pid N")."""
    LEASES.mkdir(parents=True, exist_ok=True)
    path = _path(domain_id, namespace)
    f = open(path, "a+")  # held open (the lease) while the runner lives  # noqa: SIM115
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        f.seek(0)
        holder = f.read().strip() or "a runner that is starting"
        f.close()
        return f"{holder} on this machine holds it"
    f.seek(0)
    f.truncate()
    f.write(f"{holder}, pid {os.getpid()}\n")
    f.flush()
    return NamespaceLease(path, f)
