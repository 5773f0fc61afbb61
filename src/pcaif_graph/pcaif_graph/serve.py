"""``pcaif graph run --serve --nodes NAMES --run-id ID``: some of the graph's nodes on this host,
kept up (no episodes) for a runner elsewhere, e.g. the two PC-RNNs on one host while ``pcaif graph
run --nodes aif_controller,arm_sim --run-id ID --letters ...`` on another starts the arm, the
controller and the episodes (docs/two_hosts.md). The nodes get the parameters ``pcaif graph run``
would give them (options, ``--params``, the model files of this host). It stops them on SIGINT or
SIGTERM (exit 0), or when one of them dies (exit 3). It does not look for another graph in the
namespace (it has no runner of its own to collide); the runner's side does, expecting these nodes."""

from __future__ import annotations

import argparse
import functools
import os
import signal
import sys
import time
from collections.abc import Callable

from pcaif_graph.cpu_placement import placement_of
from pcaif_graph.processes import GraphProcesses, NodeDied
from pcaif_graph.run_parameters import build_params, split_nodes

__all__ = ["serve_nodes"]


def serve_nodes(args: argparse.Namespace) -> int:
    if args.letters:
        raise ValueError("--serve runs no episodes (the runner on the other host does): drop --letters")
    for opt in ("bag", "metrics", "save_motor", "save_visual"):
        if getattr(args, opt):
            raise ValueError(f"--{opt.replace('_', '-')} belongs to the runner's side, not --serve")
    if not args.run_id:
        raise ValueError("--serve needs --run-id ID, the one the runner elsewhere gives (the nodes act only on its starts)")
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    args.letters = ()
    here, peers = split_nodes(args)
    params = build_params(args)
    say = functools.partial(print, file=sys.stderr, flush=True)  # --quiet silences progress, never an error
    log: Callable[[str], None] = (lambda *a: None) if args.quiet else say
    procs = GraphProcesses(params, namespace=args.namespace, log_dir=args.log_dir, prefer_install=not args.python,
                           nodes=here, run_id=args.run_id, placement=placement_of(args))
    old = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    # SIGINT too: a shell starts background jobs with it ignored, and Python then leaves it so
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, lambda *a: (_ for _ in ()).throw(KeyboardInterrupt()))
    code = 0
    try:
        procs.start()
        log(f"pcaif graph: serving {', '.join(f'{n} from {w}' for n, w in procs.where.items())} in {procs.namespace} "
            f"(ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID', '0')}, run id {procs.run_id}) for a runner with "
            f"{', '.join(peers) or 'no other node'}; logs in {procs.log_dir}; Ctrl-C stops them")
        while True:
            procs.check_alive()
            time.sleep(0.2)
    except NodeDied as exc:
        say(f"pcaif graph: {exc}")
        code = 3
    except KeyboardInterrupt:
        log("pcaif graph: stopping the nodes")
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)
        exits = procs.stop()
        bad = {n: c for n, c in exits.items() if c not in (0, -2, 130)}
        if bad and code == 0:
            say(f"pcaif graph: nodes exited with {bad}")
            code = 3
    return code
