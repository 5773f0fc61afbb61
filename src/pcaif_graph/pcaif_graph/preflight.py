"""What ``pcaif graph run`` checks of its outputs before it starts anything (a usage error: exit
2, nothing started, nothing written): the ``--bag`` folder must not exist (the recorder never
overwrites a bag), the ``--foxglove`` port must be free on ``--foxglove-host``. The parameters are
checked by :func:`pcaif_graph.run_parameters.build_params`, the namespace by
:mod:`pcaif_graph.namespace_guard`."""

from __future__ import annotations

import socket
from pathlib import Path
from typing import Any

__all__ = ["check_outputs", "port_free", "DISCOVERY_WAIT"]

# Seconds of discovery before "no graph here" is believed. A participant with Fast DDS's defaults
# (a node started by hand) announces itself every 3 s, and a runner that starts in between may
# discover it only at its next announcement: with 2 s, 6 of 20 fresh runners missed a hand-started
# arm_sim here (the others saw it after 0.1-0.9 s); with 3.5 s, 20 of 20 saw it, the latest after
# 3.02 s (tests/test_graph_preflight.py runs 20 tries).
DISCOVERY_WAIT = 4.0


def port_free(host: str, port: int) -> None:
    """ValueError naming the address and the reason when nothing may listen on ``host:port`` now
    (another server holds it, a bad address). The bridge binds it later; a port taken in between
    is still reported by the bridge (exit 3)."""
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    except socket.gaierror as exc:
        raise ValueError(f"--foxglove-host {host}: not an address of this machine ({exc.strerror})") from None
    family, kind, proto, _, address = infos[0]
    with socket.socket(family, kind, proto) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as servers do: a closed port in TIME_WAIT is free
        try:
            s.bind(address)
        except OSError as exc:
            raise ValueError(f"--foxglove {port}: cannot serve on {host}:{port}: {exc.strerror} (another live view "
                             "or server uses it? pick another with --foxglove PORT)") from None


def check_outputs(args: Any) -> None:
    if getattr(args, "bag", None) and Path(args.bag).exists():
        raise ValueError(f"--bag {args.bag}: exists already; the recorder never overwrites a bag (give a new folder)")
    if getattr(args, "foxglove", None):
        port_free(args.foxglove_host, args.foxglove)
