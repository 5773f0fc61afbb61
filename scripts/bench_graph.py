#!/usr/bin/env python3
"""Benchmark of the four-process graph beside the in-process core, in the same run.

Reports graph steps/s and per-step latency percentiles (measured by the arm: from m*ₜ₋₁ to m*ₜ,
i.e. one full lockstep round), lost messages (what the runner's subscriptions did not receive,
plus what the nodes rejected or found stale), the in-process EpisodeRunner step time with the same
models (batch 1) and where the time of a graph step goes: CPU time per step of each node process
(from /proc, user + system) against the wall time per step (the rest is waiting on the transport).

    .venv/bin/python scripts/bench_graph.py --episodes 20 [--visual F --motor F] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from pcaif_ros.status import StatusEvent

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


def cpu_times(pid: int) -> tuple[float, float]:
    """(user, system) CPU time of a process (s), all its threads (the DDS ones too)."""
    with open(f"/proc/{pid}/stat") as fh:
        fields = fh.read().rsplit(")", 1)[1].split()
    tick = os.sysconf("SC_CLK_TCK")
    return int(fields[11]) / tick, int(fields[12]) / tick


def machine_times() -> dict[str, float]:
    """The machine's CPU time by kind since boot (s): busy, idle and steal (taken by the host)."""
    with open("/proc/stat") as fh:
        v = [int(x) for x in fh.readline().split()[1:]]
    tick = os.sysconf("SC_CLK_TCK")
    return {"busy": (v[0] + v[1] + v[2] + v[5] + v[6]) / tick, "idle": (v[3] + v[4]) / tick, "steal": v[7] / tick}


def in_process_step_time(vpath: str, mpath: str, letters, steps: int, repeats: int = 5) -> float:
    from pcaif_model.arm import Arm, ArmConfig
    from pcaif_model.controller import ActiveInferenceController
    from pcaif_model.episode import EpisodeRunner, PCRNNUnit
    from pcaif_model.models import load_model

    v, m = load_model(vpath, "visual"), load_model(mpath, "motor")
    runner = EpisodeRunner(PCRNNUnit(v.model), PCRNNUnit(m.model, alpha_h=1e-4),
                           ActiveInferenceController(Arm(m.arm or ArmConfig())))
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        for i, letter in enumerate(letters):
            runner.run(v.model.one_hot([v.label(letter)]), m.model.one_hot([m.label(letter)]), steps=steps,
                       episodes=[i], record=True)
        best = min(best, (time.perf_counter() - t0) / (len(letters) * steps))
    return best


def main(argv=None) -> int:
    from pcaif_graph.client import GraphClient
    from pcaif_graph.cpu_placement import Placement
    from pcaif_graph.processes import GraphProcesses
    from pcaif_model.paths import default_model

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--visual", default=str(default_model("visual")))
    p.add_argument("--motor", default=str(default_model("motor")))
    p.add_argument("--episodes", type=int, default=20)
    p.add_argument("--letters", default="abc")
    p.add_argument("--steps", type=int, default=60)
    p.add_argument("--no-markers", action="store_true", help="do not publish the Marker line strips")
    p.add_argument("--python", action="store_true", help="nodes with python -m instead of the install space")
    p.add_argument("--domain-id", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "73")))
    p.add_argument("--listen", action="store_true",
                   help="subscribe to every per-step topic and count every message that did not arrive "
                        "(costs a delivery per topic and step)")
    p.add_argument("--no-param-services", action="store_true",
                   help="start the nodes without parameter services (parameter_services:=false)")
    p.add_argument("--cpu-affinity", choices=[m.value for m in Placement], default=Placement.SPREAD.value,
                   help="where the nodes' processes run (pcaif graph run --cpu-affinity; default spread, the "
                        "lockstep's default there)")
    p.add_argument("--profile", help="folder: profile each node's spin with cProfile (<node>.prof)")
    p.add_argument("--json", help="write the results here")
    a = p.parse_args(argv)
    letters = [a.letters[i % len(a.letters)] for i in range(a.episodes)]
    params = {"visual_pcrnn": {"model": a.visual, "publish_markers": not a.no_markers},
              "motor_pcrnn": {"model": a.motor}, "aif_controller": {},
              "arm_sim": {"steps": a.steps, "publish_markers": not a.no_markers}}
    inproc = in_process_step_time(a.visual, a.motor, letters[:3], a.steps)
    env = dict(os.environ)
    for node in params.values():
        if a.no_param_services:
            node["parameter_services"] = False
        if a.profile:
            node["profile_dir"] = str(Path(a.profile).resolve())
    if a.profile:
        Path(a.profile).mkdir(parents=True, exist_ok=True)
    procs = GraphProcesses(params, log_dir=Path(tempfile.mkdtemp(prefix="pcaif_bench_")), domain_id=a.domain_id,
                           prefer_install=not a.python, env=env, placement=Placement(a.cpu_affinity))
    procs.start()
    from pcaif_ros import topics

    listen = tuple(t.key for t in topics.step_topics()) if a.listen else ()
    client = GraphClient(domain_id=a.domain_id, listen=listen, run_id=procs.run_id)
    results = []
    try:
        client.wait_for_graph(procs, 60)
        client.run_episode(letters[0], 0, procs)  # warm-up (first-call costs), not counted
        cpu0 = {n: cpu_times(pr.pid) for n, pr in procs.procs.items()}
        me0, mach0 = os.times(), machine_times()
        t0 = time.perf_counter()
        for i, letter in enumerate(letters, start=1):
            results.append(client.run_episode(letter, i, procs))
        wall = time.perf_counter() - t0
        me1, mach1 = os.times(), machine_times()
        split = {n: tuple(b - a for a, b in zip(cpu0[n], cpu_times(pr.pid))) for n, pr in procs.procs.items()}
        split["runner (this process)"] = (me1.user - me0.user, me1.system - me0.system)
        cpu = {n: u + s for n, (u, s) in split.items()}
        machine = {k: mach1[k] - mach0[k] for k in mach0}
    finally:
        client.close()
        procs.stop()
    ok = [r for r in results if r.ok]
    steps = sum(r.steps for r in ok)
    busy = sum(r.wall_s for r in ok)
    lat = np.array([x for r in ok for x in r.latency_us]) / 1000.0
    stale = rejected = 0
    for r in results:
        for ev in r.events:
            if ev.event is StatusEvent.DONE:
                rejected += sum(ev.get("rejected", {}).values())
                stale += sum(ev.get("stale", {}).values())
    out = {
        "episodes": len(results), "episodes_ok": len(ok), "steps": steps,
        "graph_steps_per_second": steps / busy if busy else 0.0,
        "graph_steps_per_second_incl_episode_start": steps / wall if wall else 0.0,
        "latency_ms": {q: float(np.percentile(lat, int(q[1:]))) for q in ("p50", "p90", "p99")} | {"max": float(lat.max())},
        "in_process_step_ms": inproc * 1000.0,
        "lost_messages": sum(r.lost for r in ok), "lost_checked_topics": len(listen), "rejected_messages": rejected, "stale_messages": stale,
        "cpu_ms_per_step": {n: 1000.0 * c / steps for n, c in cpu.items()},
        "system_cpu_ms_per_step": {n: 1000.0 * s / steps for n, (_, s) in split.items()},
        "machine_seconds": machine, "steal_fraction": machine["steal"] / max(1e-9, sum(machine.values())),
        "wall_ms_per_step": 1000.0 * busy / steps if steps else None,
        "markers": not a.no_markers, "parameter_services": not a.no_param_services,
        "cpu_affinity": procs.cpu_affinity,
    }
    print(f"graph: {out['graph_steps_per_second']:.0f} steps/s over {steps} steps ({len(ok)}/{len(results)} episodes), "
          f"{out['graph_steps_per_second_incl_episode_start']:.0f} steps/s including episode starts")
    print("per-step latency (ms): " + ", ".join(f"{k} {v:.3f}" for k, v in out["latency_ms"].items()))
    print(f"in-process EpisodeRunner (batch 1, same models): {out['in_process_step_ms']:.3f} ms/step "
          f"({1000 / out['in_process_step_ms']:.0f} steps/s)")
    for r in results:
        if not r.ok:
            print(f"episode {r.episode} '{r.letter}' FAILED: {r.reason}")
    print(f"lost messages: {out['lost_messages']} (checked on {len(listen)} topics"
          f"{'' if listen else '; every episode completing means no lockstep message was lost'}), "
          f"rejected: {rejected}, stale: {stale}")
    print(f"where a graph step's {out['wall_ms_per_step']:.3f} ms go (CPU ms per step per process; "
          f"{len(os.sched_getaffinity(0))} CPUs shared):")
    for n, c in out["cpu_ms_per_step"].items():
        where = procs.cpu_affinity.get(n)
        on = "" if where is None else f", on CPU {where}" if where else ", on any CPU"
        print(f"  {n:24s} {c:.3f}  (of which in the kernel {out['system_cpu_ms_per_step'][n]:.3f}{on})")
    total = sum(out["cpu_ms_per_step"].values())
    print(f"  {'total CPU':24s} {total:.3f}  (= {total / out['wall_ms_per_step']:.2f} cores busy on average)")
    print(f"machine while running: {machine['busy']:.1f} s busy, {machine['idle']:.1f} s idle, {machine['steal']:.1f} s "
          f"stolen by the host ({out['steal_fraction']:.0%}: a virtual machine's cores are shared)")
    if a.json:
        Path(a.json).write_text(json.dumps(out, indent=2) + "\n")
    return 0 if len(ok) == len(results) and out["lost_messages"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
