"""``pcaif graph run``: the node parameters (:mod:`pcaif_graph.run_parameters`) and outputs
(:mod:`pcaif_graph.preflight`) checked, the graph started with its episode server, one goal of the
``write`` action per letter, the metrics of the run (exit status: see :mod:`pcaif_graph.cli`)."""

from __future__ import annotations

import argparse
import functools
import math
import os
import signal
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from pcaif_graph.client import GraphClient
from pcaif_graph.cpu_placement import placement_of
from pcaif_graph.episode_result import EpisodeResult
from pcaif_graph.liveview import start_bridge
from pcaif_graph.namespace_guard import (
    NAMESPACE_IN_USE,
    NamespaceInUse,
    refuse_if_in_use,
)
from pcaif_graph.preflight import check_outputs
from pcaif_graph.processes import GraphError, GraphProcesses, NodeDied, stale_install
from pcaif_graph.recording import start_recorder
from pcaif_graph.run_parameters import build_params, read_model, split_nodes
from pcaif_graph.timing_metrics import WRITING_KEYS, deadline_metrics, writing_metrics
from pcaif_graph.writer import LetterWriter, start_episode_server
from pcaif_interfaces.action import WriteLetter
from pcaif_model.arm import Arm, ArmConfig
from pcaif_model.jsonio import write_json
from pcaif_model.recognition import first_right_step
from pcaif_ros import topics
from pcaif_ros.status import StatusEvent

__all__ = ["build_params", "summarise", "run_graph", "split_nodes"]


def _percentiles(values: Sequence[float]) -> dict[str, float]:
    if not len(values):
        return {}
    a = np.asarray(values, dtype=float) / 1000.0
    return {"p50": float(np.percentile(a, 50)), "p90": float(np.percentile(a, 90)),
            "p99": float(np.percentile(a, 99)), "max": float(a.max()), "mean": float(a.mean())}


def recognition(results: Sequence[EpisodeResult], letters: tuple[str, ...]) -> dict[str, Any]:
    """From each episode's visual causes (the listened ``c_v``): the letter recognised at the last
    step, its probability, the first step from which the answer stayed right; the accuracy."""
    per = []
    for r in results:
        c = r.signals.get("c_v")
        if not r.ok or c is None or not len(c):
            per.append({"episode": r.episode, "letter": r.letter, "recognized": None})
            continue
        label = letters.index(r.letter) if r.letter in letters else -1
        k = int(np.argmax(c[-1]))
        per.append({"episode": r.episode, "letter": r.letter, "recognized": letters[k],
                    "recognized_prob": float(c[-1, k]),
                    "first_right_step": int(first_right_step(c[None], np.array([label]))[0])})
    done = [p for p in per if p["recognized"] is not None]
    return {"recognition_accuracy": float(np.mean([p["recognized"] == p["letter"] for p in done])) if done else None,
            "recognition": per}


def _goal_result(result: WriteLetter.Result | None) -> dict[str, Any] | None:
    """The write action's result as JSON (NaN: None), None for an episode that was no goal."""
    if result is None:
        return None
    out = {k: getattr(result, k) for k in result.get_fields_and_field_types()}
    return {k: None if isinstance(v, float) and not math.isfinite(v) else v for k, v in out.items()}


def summarise(results: Sequence[EpisodeResult], wall_total: float,
              extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
    ok = [r for r in results if r.ok]
    steps = sum(r.steps for r in ok)
    busy = sum(r.wall_s for r in ok)
    lat = [x for r in ok for x in r.latency_us]
    per_letter: dict[str, list[float]] = {}
    for r in ok:
        err = r.tracking_error()
        if err is not None:
            per_letter.setdefault(r.letter, []).append(err)
    rejected = 0
    for r in results:
        for ev in r.events:
            if ev.event is StatusEvent.REJECTED:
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
             "pen_error": r.pen_error(), "lost": r.lost, "lost_by_topic": r.lost_by_topic, "error": r.reason or None, "goal_result": _goal_result(r.result)}
            for r in results
        ],
    }
    out.update(extra or {})
    return out


def run_graph(args: argparse.Namespace) -> int:

    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    check_outputs(args)
    params = build_params(args)
    visual_letters = read_model(params["visual_pcrnn"]["model"], "visual").letters
    recognizing = False
    realtime = params["arm_sim"].get("clock") == "realtime"
    writing = realtime or params["arm_sim"].get("body") == "mujoco"  # a body that may lag its commands
    # --quiet silences the progress lines (log), never a warning or an error (say)
    say = functools.partial(print, file=sys.stderr, flush=True)
    log: Callable[[str], None] = (lambda *a: None) if args.quiet else say

    stale = [] if args.python else stale_install()
    if stale:
        say(f"pcaif graph: warning: ros_ws/install is older than src/ for {', '.join(stale)}: the nodes run the "
            "code of the last build (scripts/build_ws.sh rebuilds; --python runs src/)")
    here, peers = split_nodes(args)
    procs = GraphProcesses(params, namespace=args.namespace, log_dir=args.log_dir, prefer_install=not args.python,
                           nodes=here, run_id=args.run_id, placement=placement_of(args))
    results = []
    code = 0
    client = None
    t_start = time.monotonic()
    interrupted = False
    old = signal.getsignal(signal.SIGTERM)  # SIGTERM interrupts the run as SIGINT does (pcaif_apps.cli.main)
    signal.signal(signal.SIGTERM, lambda *a: (_ for _ in ()).throw(KeyboardInterrupt()))
    recorder_code = None
    try:
        listen = {"none": (), "metrics": ("pen", "goal"),
                  "all": tuple(t.key for t in topics.step_topics())}[args.listen]
        recognizing = params["visual_pcrnn"].get("mode") == "infer"
        if writing:  # what the body wrote against the command's kinematic writing
            listen = (*listen, *(k for k in WRITING_KEYS if k not in listen))
        if recognizing and "c_v" not in listen:
            listen = (*listen, "c_v")
        client = GraphClient(args.namespace, listen=listen, run_id=procs.run_id)
        procs.hold(refuse_if_in_use(client, args.discovery_wait, peers))
        procs.start()
        log(f"pcaif graph: nodes starting ({', '.join(f'{n} from {w}' for n, w in procs.where.items())}); "
            f"logs in {procs.log_dir}" + (f"; waiting for {', '.join(peers)} (run id {procs.run_id})" if peers else ""))
        try:
            client.wait_for_graph(procs, args.startup_timeout)
        except NodeDied:
            raise
        except GraphError as exc:
            if not peers:
                raise
            raise GraphError(f"{exc} (the nodes started elsewhere, {', '.join(peers)}: do they run with --run-id "
                             f"{procs.run_id}, this ROS_DOMAIN_ID and namespace, and does discovery reach them? "
                             "docs/two_hosts.md)") from None
        start_episode_server(procs, client, "".join(read_model(params["motor_pcrnn"]["model"], "motor").letters),
                             not args.python)
        client.writer = LetterWriter(client)
        client.writer.wait_ready(procs, args.startup_timeout)
        client.steps = int(params["arm_sim"].get("steps", client.steps))
        if args.foxglove:
            url = start_bridge(procs, client, args.namespace, args.foxglove, args.foxglove_host, not args.python)
            log(f"pcaif graph: live view on {url} (Foxglove: Open connection → Foxglove WebSocket; layout "
                "docs/foxglove/pcaif.json)")
        if args.bag:
            start_recorder(procs, client, args.bag, args.namespace, not args.python)
            log(f"pcaif graph: recording to {args.bag}")
        for i, letter in enumerate(args.letters):
            r = client.run_episode(letter, i, procs, timeout=args.episode_timeout)
            results.append(r)
            if r.ok:
                seen = ""
                if recognizing and r.result is not None:
                    seen = f", recognised '{r.result.recognized}' (p = {r.result.recognized_prob:.2f})"
                log(f"episode {i} '{letter}': {r.steps} steps in {r.wall_s * 1000:.0f} ms "
                    f"({r.steps / r.wall_s:.0f} steps/s), tracking error {r.tracking_error():.4f}{seen}")
            else:
                say(f"episode {i} '{letter}' FAILED: {r.reason}")
                code = max(code, 1)
                if procs.dead():
                    code = 3
                    break
    except NamespaceInUse as exc:
        say(f"pcaif graph: refusing to start: {exc}")
        code = NAMESPACE_IN_USE
    except NodeDied as exc:
        say(f"pcaif graph: {exc}")
        code = 3
    except GraphError as exc:
        say(f"pcaif graph: {exc}")
        code = 3
    except KeyboardInterrupt:
        say("pcaif graph: interrupted, stopping the nodes")
        interrupted = True
        code = 130
    finally:
        if client is not None:
            client.close()  # (its process puts back the handlers it found: the SIGTERM one above)
        signal.signal(signal.SIGTERM, old)
        exits = procs.stop()  # the nodes, then the recorder (it finalises the bag); then the lease
        bad = {n: c for n, c in exits.items() if c not in (0, -2, 130) and n != "pcaif_recorder"}
        if bad and code == 0:
            say(f"pcaif graph: nodes exited with {bad}")
            code = 3
        recorder_code = exits.get("pcaif_recorder")
        if recorder_code not in (None, 0) and not interrupted:
            say(f"pcaif graph: the recorder exited with status {recorder_code}; its log ends:\n"
                f"{procs.log_tail('pcaif_recorder')}")
            code = max(code, 3)
    metrics = summarise(results, time.monotonic() - t_start, {
        "letters": list(args.letters), "exit_code": code, "interrupted": interrupted,
        "node_exit_codes": exits, "nodes_started_from": procs.where, "params": params,
        "bag": args.bag, "recorder_exit_code": recorder_code, "run_id": procs.run_id,
        "cpu_affinity": procs.cpu_affinity})
    metrics.update(deadline_metrics(results, "realtime" if realtime else "lockstep"))
    if writing:
        motor = read_model(params["motor_pcrnn"]["model"], "motor")
        metrics.update(writing_metrics(results, read_model(params["visual_pcrnn"]["model"], "visual"),
                                       Arm(motor.arm or ArmConfig())))
    if writing and metrics["steps"]:
        log(f"pcaif graph: {'real time, ' if realtime else ''}{metrics['deadline_misses']['arm_sim']} of "
            f"{metrics['steps']} steps missed their deadline; the writing "
            f"{metrics.get('writing_error', float('nan')):.3f} from the commands' kinematic writing; the pen "
            f"recognised as its letter {metrics.get('pen_recognition_accuracy', float('nan')):.0%}")
    if recognizing:
        metrics.update(recognition(results, visual_letters))
        if metrics["recognition_accuracy"] is not None:
            right = sum(p["recognized"] == p["letter"] for p in metrics["recognition"])
            log(f"pcaif graph: the visual network recognised {right} of {len(metrics['recognition'])} letters "
                f"from what the arm wrote ({metrics['recognition_accuracy']:.0%})")
    write_json(args.metrics, metrics)
    if results and not args.quiet:
        log(f"pcaif graph: {metrics['episodes_ok']}/{metrics['episodes']} episodes, {metrics['steps']} steps, "
            f"{metrics['steps_per_second']:.0f} steps/s, latency p50 {metrics['latency_ms'].get('p50', float('nan')):.2f} ms, "
            f"lost {metrics['lost_messages']}")
    return code
