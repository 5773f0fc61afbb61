#!/usr/bin/env python3
"""Benchmark of the experiment sweeps (``pcaif experiment NAME --jobs N``): ``pcaif experiment
capacity`` at quick sizes and at full sizes for one letter count, each with ``--jobs 1`` and
``--jobs 2`` in the same run; the speed-up of the wall time and whether the two give the same
numbers (every number of capacity.json but the timings, compared exactly).

    .venv/bin/python scripts/bench_sweep.py [--full-letters 1] [--no-full] [--seeds 1]
                                            [--jobs 2] [--json FILE] [--out DIR]

The goal on a 2-core machine: a speed-up ≥ 1.7 with the same numbers. The machine may be shared:
the load average before and after each run is recorded beside the times, and the baseline of
the same run is the machine's own parallelism at that moment: a fixed numpy workload (small
matrix products, one BLAS thread, like the training) run alone and then as two processes at
once; its throughput ratio (2.0 on two free cores) bounds what any sweep can reach. Each run
also records the CPU seconds of the pcaif process and its workers, and so the cores it was given
(CPU seconds / wall seconds: 2 for two workers that never waited for a core)."""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
PCAIF = Path(sys.executable).with_name("pcaif")
TIMING = {"wall_seconds", "command", "git", "seconds", "training_seconds_total"}
GOAL = 1.7


def _numbers(path: Path) -> Any:
    def strip(v: Any) -> Any:
        if isinstance(v, dict):
            return {k: strip(x) for k, x in v.items() if k not in TIMING}
        if isinstance(v, list):
            return [strip(x) for x in v]
        return v

    return strip(json.loads(path.read_text()))


def _run(args: list[str], out: Path) -> dict[str, Any]:
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}  # the workers' setting, for the serial run too
    load0 = os.getloadavg()
    ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    proc = subprocess.run([str(PCAIF), "experiment", "capacity", *args, "--out", str(out)], env=env,
                          capture_output=True, text=True)
    wall = time.perf_counter() - t
    ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)  # the pcaif process and its workers (reaped)
    cpu = (ru1.ru_utime - ru0.ru_utime) + (ru1.ru_stime - ru0.ru_stime)
    if proc.returncode != 0:
        raise SystemExit(f"pcaif experiment capacity {' '.join(args)} failed ({proc.returncode}):\n{proc.stderr}")
    return {"args": args, "wall_seconds": wall, "cpu_seconds": cpu, "cores_used": cpu / wall, "load_before": list(load0), "load_after": list(os.getloadavg()),
            "training_seconds_total": json.loads((out / "capacity.json").read_text())["numbers"]["training_seconds_total"]}


_WORK = ("import numpy as np, time; a = np.random.default_rng(0).random((100, 100)); b = a.copy(); "
         "t = time.perf_counter()\nfor _ in range(20000): b = np.tanh(a @ b)\nprint(time.perf_counter() - t)")


def parallelism(copies: int = 2) -> dict[str, Any]:
    """The throughput of ``copies`` concurrent processes of a fixed workload over one alone."""
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}

    def run(n: int) -> float:
        t = time.perf_counter()
        procs = [subprocess.Popen([sys.executable, "-c", _WORK], env=env, stdout=subprocess.PIPE) for _ in range(n)]
        for p in procs:
            p.communicate()
        return time.perf_counter() - t

    alone, together = run(1), run(copies)
    return {"alone_seconds": alone, f"{copies}_at_once_seconds": together, "ratio": copies * alone / together,
            "load": list(os.getloadavg())}


def case(name: str, args: list[str], jobs: int, work: Path) -> dict[str, Any]:
    serial = _run([*args, "--jobs", "1"], work / f"{name}_jobs1")
    parallel = _run([*args, "--jobs", str(jobs)], work / f"{name}_jobs{jobs}")
    a, b = _numbers(work / f"{name}_jobs1" / "capacity.json"), _numbers(work / f"{name}_jobs{jobs}" / "capacity.json")
    speedup = serial["wall_seconds"] / parallel["wall_seconds"]
    runs = len(a["numbers"]["runs"])
    print(f"{name}: {runs} runs, --jobs 1 {serial['wall_seconds']:.1f} s ({serial['cores_used']:.2f} cores used), "
          f"--jobs {jobs} {parallel['wall_seconds']:.1f} s ({parallel['cores_used']:.2f} cores used), "
          f"speed-up {speedup:.2f}x, same numbers: {a == b}", flush=True)
    return {"runs": runs, "jobs1": serial, f"jobs{jobs}": parallel, "speedup": speedup, "same_numbers": a == b,
            "complete": a["numbers"]["complete"] and b["numbers"]["complete"]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--full-letters", type=int, default=1, help="the letter count of the full-size case")
    ap.add_argument("--no-full", action="store_true", help="only the quick case")
    ap.add_argument("--seeds", type=int, default=1, help="seeds of each case")
    ap.add_argument("--jobs", type=int, default=2, help="worker processes of the parallel run")
    ap.add_argument("--json", help="write the results here")
    ap.add_argument("--out", help="folder for the experiments' results (default: a temporary one)")
    a = ap.parse_args()
    work = Path(a.out) if a.out else Path(tempfile.mkdtemp(prefix="bench_sweep_"))
    base = parallelism(a.jobs)
    print(f"baseline: {a.jobs} processes at once do {base['ratio']:.2f}x the work of one (load {base['load'][0]:.1f})",
          flush=True)
    cases = {"quick": case("quick", ["--quick", "--seeds", str(a.seeds)], a.jobs, work)}
    if not a.no_full:
        cases[f"full_{a.full_letters}_letters"] = case(
            f"full_{a.full_letters}_letters", ["--letter-counts", str(a.full_letters), "--seeds", str(a.seeds)], a.jobs, work)
    ok = all(c["same_numbers"] and c["speedup"] >= GOAL for c in cases.values())
    base_after = parallelism(a.jobs)
    out = {"cases": cases, "baseline_before": base, "baseline_after": base_after, "jobs": a.jobs, "cpus": len(os.sched_getaffinity(0)), "goal_speedup": GOAL,
           "meets_goal": ok, "results": str(work)}
    summary = ("bench_sweep: " + "; ".join(f"{k} {c['speedup']:.2f}x ({'same' if c['same_numbers'] else 'DIFFERENT'} "
                                            f"numbers, load {c['jobs1']['load_before'][0]:.1f}->"
                                            f"{c[f'jobs{a.jobs}']['load_after'][0]:.1f})" for k, c in cases.items())
               + f"; the machine's own {a.jobs}-process ratio {base['ratio']:.2f}x before, {base_after['ratio']:.2f}x after"
               + f"; goal ≥ {GOAL}x with the same numbers: {'met' if ok else 'NOT met'}")
    out["summary"] = summary
    if a.json:
        Path(a.json).write_text(json.dumps(out, indent=2) + "\n")
    print(summary)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
