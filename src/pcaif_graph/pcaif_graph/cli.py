"""``pcaif graph``: run the four-node graph (``run``), print the topic table (``topics``).

``pcaif graph experiment perturbation|impairment`` runs a paper experiment in-process, through the
graph (recorded to a bag) and from the bag, and checks they give the same numbers
(:mod:`pcaif_graph.experiment`).

``pcaif graph run --letters a,b,c`` starts visual_pcrnn, motor_pcrnn, aif_controller and arm_sim as
separate processes (from ros_ws/install when built, else ``python -m``), waits until every topic
between them is matched, runs one episode per letter in order, writes the metrics JSON, and stops
the nodes with SIGINT. Exit status: 0 all episodes done; 1 an episode failed (timeout, abort) but
the graph stayed up; 3 a node died or refused to start; 2 bad arguments; 130 interrupted.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import time
from pathlib import Path

import numpy as np

from pcaif_core.cli import letters_argument

__all__ = ["register_commands", "build_params", "run_graph"]


def register_commands(register) -> None:
    register("graph", "run the ROS 2 node graph (four processes), print its topic table", add_arguments, run)


def add_arguments(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="graph_command", required=True)
    r = sub.add_parser("run", help="run episodes through the four-node graph")
    r.add_argument("--letters", type=letters_argument, required=True, help="letters to write in order, e.g. a,b,c (repeats allowed)")
    r.add_argument("--visual", help="visual model (.npz); default models/visual_abc.npz")
    r.add_argument("--motor", help="motor model (.npz); default models/motor_abc.npz")
    r.add_argument("--params", help="ROS params file (sections per node name, or /**) applied before the options")
    r.add_argument("--learn", choices=("none", "motor", "visual", "both"), default="none",
                   help="online learning in the graph: motor node, visual node (mode learn), or both")
    r.add_argument("--schedule", choices=("online", "episode"), help="learning schedule (default: the nodes' online)")
    r.add_argument("--save-motor", help="write the motor model learned in the graph here on shutdown")
    r.add_argument("--save-visual", help="write the visual model learned in the graph here on shutdown")
    r.add_argument("--steps", type=int, help="T, steps per episode (arm_sim steps; default 60)")
    r.add_argument("--set", action="append", default=[], metavar="NODE.PARAM=VALUE",
                   help="any node parameter, e.g. aif_controller.alpha_m=0.1 (YAML value), repeatable")
    r.add_argument("--metrics", help="metrics JSON to write")
    r.add_argument("--bag", help="record the run into this rosbag2 directory (the pcaif_bag recorder)")
    r.add_argument("--namespace", default="/pcaif", help="namespace of the graph's nodes and topics (/pcaif)")
    r.add_argument("--episode-timeout", type=float, default=60.0, help="seconds an episode may take at most")
    r.add_argument("--startup-timeout", type=float, default=60.0, help="seconds for the nodes to come up")
    r.add_argument("--python", action="store_true", help="start the nodes with python -m even when built")
    r.add_argument("--log-dir", help="folder for the nodes' logs and the generated params file")
    r.add_argument("--listen", choices=("none", "metrics", "all"), default="metrics",
                   help="topics the runner subscribes to, to count lost messages: metrics (arm/pen, "
                        "controller/goal: also gives the pen error), all (every per-step topic), none (fastest)")
    r.add_argument("--quiet", action="store_true")
    e = sub.add_parser("experiment", help="run a paper experiment in-process, through the graph (recorded to a bag) "
                       "and from the bag, and check the three give the same numbers")
    from pcaif_graph.experiment import GRAPH_EXPERIMENTS

    e.add_argument("name", choices=GRAPH_EXPERIMENTS, help="the experiment (fig. 8 / fig. 12)")
    e.add_argument("--out", required=True, help="output folder: inprocess/, graph/ (with the bag), from_bag/, "
                   "NAME_graph_check.json")
    e.add_argument("--quick", action="store_true", help="small sizes (CI), same code path")
    e.add_argument("--bag", help="the bag to record (default OUT/graph/bag)")
    e.add_argument("--visual", help="visual model (.npz); default: shipped (full) or trained here (--quick)")
    e.add_argument("--motor", help="motor model (.npz)")
    e.add_argument("--seeds", type=int, help="seeds / repetitions (default: the experiment's)")
    e.add_argument("--data", help="data set file (default: ../shared/data or $PCAIF_DATA)")
    e.add_argument("--tolerance", type=float, default=1e-9, help="largest accepted |difference| of any number")
    e.add_argument("--python", action="store_true", help="start the nodes with python -m even when built")
    t = sub.add_parser("topics", help="print the topic table (markdown)")
    t.add_argument("--namespace", default="", help="resolve names under this namespace")


def run(args) -> int:
    if args.graph_command == "topics":
        from pcaif_ros import topics

        if args.namespace:
            for name, type_ in topics.graph_topics(args.namespace, include_teacher=True):
                print(f"{name}\t{type_}")
        else:
            print(topics.markdown_table())
        return 0
    if args.graph_command == "experiment":
        return run_graph_experiment(args)
    return run_graph(args)


def run_graph_experiment(args) -> int:
    """``pcaif graph experiment NAME``: exit 0 when the graph, the bag and the in-process run give
    the same numbers (within --tolerance), 1 when they differ."""
    from pcaif_core.experiments import Context

    from pcaif_graph.experiment import run_experiment_through_graph

    if args.seeds is not None and args.seeds < 1:
        raise ValueError(f"--seeds must be ≥ 1, got {args.seeds}")

    def context(out: Path) -> Context:
        return Context(out=out, quick=args.quick, visual=args.visual, motor=args.motor, seeds=args.seeds,
                       data=args.data)

    log = lambda s: print(f"pcaif graph experiment: {s}", file=sys.stderr, flush=True)  # noqa: E731
    report = run_experiment_through_graph(args.name, context, Path(args.out), bag=Path(args.bag) if args.bag else None,
                                          tolerance=args.tolerance, prefer_install=not args.python, log=log)
    g, b = report["graph_vs_inprocess"], report["bag_vs_graph"]
    print(f"{args.name}: {report['graph_episodes']} episodes through the graph in {report['graph_seconds']:.0f} s; "
          f"max |graph − in-process| = {g['max_abs_difference']:.3e} over {g['leaves']} numbers, "
          f"max |bag − graph| = {b['max_abs_difference']:.3e}; "
          + ("they agree" if report["agree"] else f"they DIFFER (mismatched: {g['mismatched'] + b['mismatched']})")
          + f"; bag {report['bag']}")
    return 0 if report["agree"] else 1


def _yaml_value(text: str):
    import yaml

    return yaml.safe_load(text)


def build_params(args) -> dict[str, dict]:
    """Per-node parameters: the --params file, then the options (options win)."""
    from pcaif_core.models import load_model

    from pcaif_graph.launcher import NODES, merge_user_params
    from pcaif_ros.paths import default_model

    per = merge_user_params(args.params, list(NODES))
    for kind, opt, node in (("visual", args.visual, "visual_pcrnn"), ("motor", args.motor, "motor_pcrnn")):
        if opt:
            per[node]["model"] = str(Path(opt).resolve())
        elif not per[node].get("model"):
            per[node]["model"] = str(default_model(kind))
        path = per[node]["model"]
        load_model(path, kind=kind)  # a clear error now, not a node refusing to start later
    motor = load_model(per["motor_pcrnn"]["model"], kind="motor")
    if motor.arm is not None:
        for node in ("aif_controller", "arm_sim"):
            for k, v in motor.arm.to_dict().items():
                per[node].setdefault(k, [float(x) for x in v] if isinstance(v, (list, tuple)) else float(v))
    if args.learn in ("motor", "both"):
        per["motor_pcrnn"]["learn"] = True
    if args.learn in ("visual", "both"):
        per["visual_pcrnn"]["mode"] = "learn"
    if args.schedule:
        for n in ("motor_pcrnn", "visual_pcrnn"):
            per[n]["schedule"] = args.schedule
    if args.save_motor:
        per["motor_pcrnn"]["save_model"] = str(Path(args.save_motor).resolve())
    if args.save_visual:
        per["visual_pcrnn"]["save_model"] = str(Path(args.save_visual).resolve())
    if args.steps is not None:
        if args.steps <= 0:
            raise ValueError(f"--steps must be > 0, got {args.steps}")
        per["arm_sim"]["steps"] = int(args.steps)
    for item in args.set:
        key, sep, value = item.partition("=")
        node, dot, name = key.partition(".")
        if not sep or not dot or node not in per:
            raise ValueError(f"--set wants NODE.PARAM=VALUE with NODE one of {', '.join(per)}, got {item!r}")
        per[node][name] = _yaml_value(value)
    return per


def _percentiles(values) -> dict:
    if not len(values):
        return {}
    a = np.asarray(values, dtype=float) / 1000.0
    return {"p50": float(np.percentile(a, 50)), "p90": float(np.percentile(a, 90)),
            "p99": float(np.percentile(a, 99)), "max": float(a.max()), "mean": float(a.mean())}


def summarise(results, wall_total: float, extra: dict | None = None) -> dict:
    ok = [r for r in results if r.ok]
    steps = sum(r.steps for r in ok)
    busy = sum(r.wall_s for r in ok)
    lat = [x for r in ok for x in r.latency_us]
    per_letter: dict[str, list[float]] = {}
    for r in ok:
        if r.tracking_error() is not None:
            per_letter.setdefault(r.letter, []).append(r.tracking_error())
    rejected = 0
    for r in results:
        for ev in r.events:
            if ev.get("event") == "rejected":
                rejected += 1
    out = {
        "episodes": len(results),
        "episodes_ok": len(ok),
        "steps": steps,
        "steps_per_second": steps / busy if busy else 0.0,
        "wall_seconds": wall_total,
        "latency_ms": _percentiles(lat),
        "tracking_error": {k: float(np.mean(v)) for k, v in per_letter.items()},
        "tracking_error_curve": [r.tracking_error() for r in results],
        "pen_error_curve": [r.pen_error() for r in results],
        "lost_messages": sum(r.lost for r in ok),
        "lost_messages_checked_on": sorted(next((r.signals for r in ok), {})),
        "rejected_messages": rejected,
        "per_episode": [
            {"episode": r.episode, "letter": r.letter, "ok": r.ok, "steps": r.steps, "wall_s": r.wall_s,
             "steps_per_second": r.steps / r.wall_s if r.wall_s else 0.0, "tracking_error": r.tracking_error(),
             "pen_error": r.pen_error(), "lost": r.lost, "error": r.reason or None}
            for r in results
        ],
    }
    out.update(extra or {})
    return out


def run_graph(args) -> int:
    from pcaif_core.cli import write_json

    from pcaif_graph.launcher import GraphClient, GraphError, GraphProcesses, NodeDied, start_recorder

    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    params = build_params(args)
    log = (lambda *a: None) if args.quiet else (lambda *a: print(*a, file=sys.stderr, flush=True))
    from pcaif_graph.launcher import stale_install

    stale = [] if args.python else stale_install()
    if stale:
        log(f"pcaif graph: warning: ros_ws/install is older than src/ for {', '.join(stale)}: the nodes run the "
            "code of the last build (scripts/build_ws.sh rebuilds; --python runs src/)")
    procs = GraphProcesses(params, namespace=args.namespace, log_dir=args.log_dir, prefer_install=not args.python)
    results = []
    code = 0
    client = None
    t_start = time.monotonic()
    interrupted = False
    old = signal.getsignal(signal.SIGTERM)
    signal.signal(signal.SIGTERM, lambda *a: (_ for _ in ()).throw(KeyboardInterrupt()))
    recorder_code = None
    try:
        procs.start()
        log(f"pcaif graph: nodes starting ({', '.join(f'{n} from {w}' for n, w in procs.where.items())}); "
            f"logs in {procs.log_dir}")
        from pcaif_ros import topics as _topics

        listen = {"none": (), "metrics": ("pen", "goal"),
                  "all": tuple(t.key for t in _topics.step_topics())}[args.listen]
        client = GraphClient(args.namespace, listen=listen)
        client.wait_for_graph(procs, args.startup_timeout)
        if args.bag:
            start_recorder(procs, client, args.bag, args.namespace, not args.python)
            log(f"pcaif graph: recording to {args.bag}")
        for i, letter in enumerate(args.letters):
            r = client.run_episode(letter, i, procs, timeout=args.episode_timeout)
            results.append(r)
            if r.ok:
                log(f"episode {i} '{letter}': {r.steps} steps in {r.wall_s * 1000:.0f} ms "
                    f"({r.steps / r.wall_s:.0f} steps/s), tracking error {r.tracking_error():.4f}")
            else:
                log(f"episode {i} '{letter}' FAILED: {r.reason}")
                code = max(code, 1)
                if procs.dead():
                    code = 3
                    break
        if args.bag and "pcaif_recorder" in procs.procs:
            client.spin_for(0.5)
            recorder_code = procs.stop_one("pcaif_recorder", timeout=30.0)
            if recorder_code != 0:
                log(f"pcaif graph: the recorder exited with status {recorder_code}; its log ends:\n"
                    f"{procs.log_tail('pcaif_recorder')}")
                code = max(code, 3)
    except NodeDied as exc:
        log(f"pcaif graph: {exc}")
        code = 3
    except GraphError as exc:
        log(f"pcaif graph: {exc}")
        code = 3
    except KeyboardInterrupt:
        log("pcaif graph: interrupted, stopping the nodes")
        interrupted = True
        code = 130
    finally:
        signal.signal(signal.SIGTERM, old)
        if client is not None:
            client.close()
        exits = procs.stop()
        bad = {n: c for n, c in exits.items() if c not in (0, -2, 130) and n != "pcaif_recorder"}
        if bad and code == 0:
            log(f"pcaif graph: nodes exited with {bad}")
            code = 3
    metrics = summarise(results, time.monotonic() - t_start, {
        "letters": list(args.letters), "exit_code": code, "interrupted": interrupted,
        "node_exit_codes": exits, "nodes_started_from": procs.where, "params": params,
        "bag": args.bag, "recorder_exit_code": recorder_code})
    write_json(args.metrics, metrics)
    if results and not args.quiet:
        log(f"pcaif graph: {metrics['episodes_ok']}/{metrics['episodes']} episodes, {metrics['steps']} steps, "
            f"{metrics['steps_per_second']:.0f} steps/s, latency p50 {metrics['latency_ms'].get('p50', float('nan')):.2f} ms, "
            f"lost {metrics['lost_messages']}")
    return code
