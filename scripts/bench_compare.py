#!/usr/bin/env python3
"""The lockstep graph's throughput of this checkout against another (a baseline commit) in the
same run on the same machine: each checkout's own ``scripts/bench_graph.py`` with its own
``.venv``, alternating (baseline first in odd rounds, candidate first in even ones), ``--rounds`` times; the ratio of the medians (and of each round's pair:
on a shared machine the load changes between rounds, alternation makes both see the same).

    git worktree add /tmp/bb51074 bb51074 && (cd /tmp/bb51074 && scripts/setup.sh)
    .venv/bin/python scripts/bench_compare.py --baseline /tmp/bb51074 --rounds 3 [--floor] [--json out.json] [-- BENCH ARGS]

``--floor`` adds to every round this checkout's ``scripts/bench_floor.py``, with the graph's
messages and with pre-serialised bytes: four processes that only pass the graph's messages on, the
rate no implementation of the nodes in rclpy reaches here, as a ratio to the baseline's graph.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def bench(checkout: Path, args: list[str], domain_id: int) -> dict:
    """One run of ``checkout``'s benchmark; its JSON results."""
    with tempfile.NamedTemporaryFile(suffix=".json") as out:
        cmd = [str(checkout / ".venv" / "bin" / "python"), str(checkout / "scripts" / "bench_graph.py"),
               "--domain-id", str(domain_id), "--json", out.name, *args]
        env = dict(os.environ, OPENBLAS_NUM_THREADS="1", ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
        proc = subprocess.run(cmd, cwd=checkout, env=env, capture_output=True, text=True, timeout=1800)
        if proc.returncode != 0:
            raise SystemExit(f"{checkout}: bench_graph.py failed ({proc.returncode}):\n{proc.stdout[-2000:]}"
                             f"{proc.stderr[-2000:]}")
        return json.loads(Path(out.name).read_text())


def floor(checkout: Path, raw: bool, domain_id: int) -> dict:
    """One run of ``checkout``'s floor benchmark (:mod:`bench_floor`); its JSON results."""
    with tempfile.NamedTemporaryFile(suffix=".json") as out:
        cmd = [str(checkout / ".venv" / "bin" / "python"), str(checkout / "scripts" / "bench_floor.py"),
               "--steps", "6000", "--domain-id", str(domain_id), "--json", out.name] + (["--raw"] if raw else [])
        proc = subprocess.run(cmd, cwd=checkout, capture_output=True, text=True, timeout=600)
        if proc.returncode != 0:
            raise SystemExit(f"bench_floor.py failed ({proc.returncode}):\n{proc.stderr[-2000:]}")
        return json.loads(Path(out.name).read_text())


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--baseline", required=True, type=Path, help="a checkout set up with scripts/setup.sh")
    p.add_argument("--candidate", type=Path, default=ROOT, help="the checkout measured against it (this one)")
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--domain-id", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "73")))
    p.add_argument("--floor", action="store_true", help="add the floor (bench_floor.py) to every round")
    p.add_argument("--json", help="write the results here")
    p.add_argument("bench_args", nargs="*", help="passed to bench_graph.py (after --), default --episodes 20")
    a = p.parse_args(argv)
    args = a.bench_args or ["--episodes", "20"]
    for c in (a.baseline, a.candidate):
        if not (c / ".venv" / "bin" / "python").exists() or not (c / "scripts" / "bench_graph.py").exists():
            p.error(f"{c}: no .venv/bin/python or scripts/bench_graph.py (run its scripts/setup.sh)")
    runs: dict[str, list[dict]] = {"baseline": [], "candidate": []}
    floors: dict[str, list[float]] = {"messages": [], "raw": []}
    order = (("baseline", a.baseline), ("candidate", a.candidate))
    for r in range(a.rounds):
        if a.floor:
            for kind in ("messages", "raw"):
                floors[kind].append(floor(a.candidate, kind == "raw", a.domain_id)["steps_per_second"])
                print(f"round {r + 1}/{a.rounds} floor ({kind}): {floors[kind][-1]:.0f} steps/s", flush=True)
        for name, checkout in order if r % 2 == 0 else order[::-1]:  # ABBA: a trend in the load hits both
            res = bench(checkout, args, a.domain_id)
            runs[name].append(res)
            cpu = sum(v for k, v in res["cpu_ms_per_step"].items() if not k.startswith("runner"))
            print(f"round {r + 1}/{a.rounds} {name:9s}: {res['graph_steps_per_second']:.0f} steps/s, "
                  f"{cpu:.2f} ms CPU per step in the four nodes, steal {res['steal_fraction']:.0%}", flush=True)
    rate = {n: [x["graph_steps_per_second"] for x in v] for n, v in runs.items()}
    med = {n: statistics.median(v) for n, v in rate.items()}
    pairs = [c / b for b, c in zip(rate["baseline"], rate["candidate"])]
    cpu = {n: statistics.median(sum(v for k, v in x["cpu_ms_per_step"].items() if not k.startswith("runner"))
                                for x in runs[n]) for n in runs}
    out = {"baseline": str(a.baseline), "candidate": str(a.candidate), "bench_args": args, "steps_per_second": rate,
           "median_steps_per_second": med, "ratio_of_medians": med["candidate"] / med["baseline"],
           "ratio_per_round": pairs, "median_node_cpu_ms_per_step": cpu,
           "cpu_ms_per_step_by_node": {n: [x["cpu_ms_per_step"] for x in v] for n, v in runs.items()}}
    if a.floor:
        out["floor_steps_per_second"] = floors
        out["floor_ratio_to_baseline"] = {k: statistics.median(v) / med["baseline"] for k, v in floors.items()}
        print("floor: " + ", ".join(f"{k} {statistics.median(v):.0f} steps/s = {out['floor_ratio_to_baseline'][k]:.2f}× "
                                    "the baseline's graph" for k, v in floors.items()))
    print(f"median: baseline {med['baseline']:.0f}, candidate {med['candidate']:.0f} steps/s: "
          f"ratio {out['ratio_of_medians']:.2f} (per round {', '.join(f'{x:.2f}' for x in pairs)}); node CPU per step "
          f"{cpu['baseline']:.2f} → {cpu['candidate']:.2f} ms")
    if a.json:
        Path(a.json).write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
