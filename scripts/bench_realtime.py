"""The graph in real time against the lockstep, the shipped 20-letter models writing every letter
through the MuJoCo arm (``pcaif graph run --recognize --set arm_sim.body=mujoco``): per case the
steps that missed their deadline, the latency from each step's tick to its command, the writing's
distance from the commands' kinematic writing, and the letters recognised (the visual node live,
and the runner from what the body wrote). The misses depend on the machine's load, recorded with
each case (os.getloadavg before and after).

    .venv/bin/python scripts/bench_realtime.py --out docs/figures/realtime      # ~4 min here
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

ROOT = Path(__file__).resolve().parents[1]
CASES = {  # name: (clock, step period s, kp)
    "lockstep 10 ms kp 100": ("lockstep", 0.01, 100.0),
    "real time 10 ms kp 100": ("realtime", 0.01, 100.0),
    "real time 20 ms kp 100": ("realtime", 0.02, 100.0),
    "real time 10 ms kp 500": ("realtime", 0.01, 500.0),
}


def run_case(clock: str, dt: float, kp: float, letters: str, tmp: Path) -> dict:
    out = tmp / f"{clock}_{dt}_{kp}.json"
    cmd = [sys.executable, "-m", "pcaif_apps.cli", "graph", "run", "--letters", letters, "--recognize", "--clock", clock,
           "--step-period", str(dt), "--set", "arm_sim.body=mujoco", "--set", f"arm_sim.kp={kp}", "--metrics", str(out),
           "--quiet"]
    load0, t0 = os.getloadavg()[0], time.monotonic()
    p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=900)
    if p.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({p.returncode}):\n{p.stdout}{p.stderr}")
    m = json.loads(out.read_text())
    return {"clock": clock, "step_period": dt, "kp": kp, "wall_s": time.monotonic() - t0,
            "load_before": load0, "load_after": os.getloadavg()[0], "steps": m["steps"],
            "deadline_misses": m["deadline_misses"], "steps_missed_fraction": m["steps_missed_fraction"],
            "late_commands": m["late_commands"], "latency_ms": m["latency_ms"], "writing_error": m.get("writing_error"),
            "recognition_visual_node": m.get("recognition_accuracy"),
            "recognition_of_the_pen": m.get("pen_recognition_accuracy"),
            "pen_recognition": m.get("pen_recognition")}


def figure(rows: dict, path: Path) -> None:
    names = list(rows)
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
    x = range(len(names))
    axes[0].bar(x, [100 * (rows[n]["steps_missed_fraction"] or 0.0) for n in names], color="tab:red")
    axes[0].set_ylabel("steps missed (%)")
    axes[1].bar(x, [rows[n]["writing_error"] for n in names], color="tab:blue")
    axes[1].set_ylabel("distance to the kinematic writing")
    w = 0.4
    axes[2].bar([i - w / 2 for i in x], [rows[n]["recognition_visual_node"] for n in names], w, label="visual node")
    axes[2].bar([i + w / 2 for i in x], [rows[n]["recognition_of_the_pen"] for n in names], w, label="the pen")
    axes[2].axhline(0.95, color="grey", lw=0.8, ls=":")
    axes[2].set_ylabel("letters recognised")
    axes[2].legend(fontsize=7)
    for ax in axes:
        ax.set_xticks(list(x))
        ax.set_xticklabels([n.replace(" kp", "\nkp") for n in names], fontsize=7)
        ax.grid(alpha=0.3, axis="y")
    fig.suptitle("the 20 letters through the graph with the MuJoCo arm: lockstep and real time", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="folder for realtime.json and realtime.png")
    ap.add_argument("--letters", default="all")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, (clock, dt, kp) in CASES.items():
            rows[name] = run_case(clock, dt, kp, args.letters, Path(tmp))
            r = rows[name]
            print(f"{name}: {r['deadline_misses']['arm_sim']} of {r['steps']} steps missed, latency p50 "
                  f"{r['latency_ms'].get('p50', float('nan')):.2f} ms; writing {r['writing_error']:.3f}; recognised "
                  f"{r['recognition_visual_node']:.2f} (visual node), {r['recognition_of_the_pen']:.2f} (the pen); "
                  f"load {r['load_before']:.1f}", flush=True)
    (out / "realtime.json").write_text(json.dumps({"cases": rows, "letters": args.letters,
                                                   "command": "scripts/bench_realtime.py"}, indent=1))
    figure(rows, out / "realtime.png")
    print(f"wrote {out / 'realtime.json'} and {out / 'realtime.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
