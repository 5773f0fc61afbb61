"""The graph in real time against the lockstep, and real time with the OS's default scheduler
against SCHED_FIFO (the nodes' ``thread_priority``, ``pcaif graph run --thread-priority``): the
shipped 20-letter models write every letter through the MuJoCo arm at 10 ms and kp 100, open loop
(``--recognize``: α_m = 0) and with the correction through the body's dynamics (3 or 10 gradient
steps a step at α_m 10, chosen on the training letters: docs/figures/realtime/
dynamics_gains_fifo.json; today's model babbled with commands 3 ms late, or the model for every
latency with ``latency_compensation``). Per case: the steps that missed their deadline, the latency
from each step's tick to its command, the writing's distance from the commands' kinematic writing,
and the letters recognised from what the body wrote (and by the visual node live, open loop). The
misses depend on the machine's load, recorded with each case (os.getloadavg before and after);
``--busy`` keeps both cores busy with two spinning processes meanwhile.

    .venv/bin/python scripts/bench_realtime.py --out docs/figures/realtime          # ~6 min here
    .venv/bin/python scripts/bench_realtime.py --out docs/figures/realtime --busy   # realtime_busy.json
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

ROOT = Path(__file__).resolve().parents[1]
DYNAMICS = {"today": ["--latency", "0.003"], "latency_aware": ["--latency", "0.003", "--latency-aware"]}
CORRECTED = ["--set", "arm_sim.control_rate=100", "--set", "aif_controller.forward_model=dynamics",
             "--set", "aif_controller.alpha_m=10", "--set", "motor_pcrnn.alpha_h=0"]  # α_m: dynamics_gains_fifo.json


def corrected(iterations: int, model: str = "today") -> list[str]:
    extra = ["--set", "aif_controller.latency_compensation=true"] if model == "latency_aware" else []
    return [*CORRECTED, "--set", f"aif_controller.iterations={iterations}", "--dynamics", model, *extra]


@dataclass(frozen=True)
class Case:
    """One run of the 20 letters: the clock, the nodes' thread_priority (real time), the extra
    options (open loop: --recognize, α_m = 0)."""

    clock: str
    priority: int
    extra: tuple[str, ...] = ("--recognize",)
    step_period: float = 0.01
    kp: float = 100.0


CASES = {
    "lockstep, open loop": Case("lockstep", 0),
    "open loop, default scheduler": Case("realtime", 0),
    "open loop, FIFO 50": Case("realtime", 50),
    "3 steps, default scheduler": Case("realtime", 0, tuple(corrected(3))),
    "3 steps, FIFO 50": Case("realtime", 50, tuple(corrected(3))),
    "10 steps, default scheduler": Case("realtime", 0, tuple(corrected(10))),
    "10 steps, FIFO 50": Case("realtime", 50, tuple(corrected(10))),
    "10 steps, latency-aware, FIFO 50": Case("realtime", 50, tuple(corrected(10, "latency_aware"))),
}


def babble(tmp: Path) -> dict[str, Path]:
    """The dynamics files of the two models (pcaif babble-body, kp 100, 10 ms; about 2 s each)."""
    files = {}
    for name, args in DYNAMICS.items():
        files[name] = tmp / f"dynamics_{name}.npz"
        cmd = [sys.executable, "-m", "pcaif_apps.cli", "babble-body", "--out", str(files[name]), "--kp", "100",
               "--step-period", "0.01", *args]
        subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, timeout=600)
    return files


def run_case(name: str, case: Case, letters: str, tmp: Path, dynamics: dict[str, Path]) -> dict:
    out = tmp / f"{len(list(tmp.glob('*.json')))}.json"
    extra = list(case.extra)
    if "--dynamics" in extra:
        i = extra.index("--dynamics")
        extra[i:i + 2] = ["--set", f"aif_controller.forward_model_file={dynamics[extra[i + 1]]}"]
    cmd = [sys.executable, "-m", "pcaif_apps.cli", "graph", "run", "--letters", letters, "--clock", case.clock,
           "--step-period", str(case.step_period), "--set", "arm_sim.body=mujoco", "--set", f"arm_sim.kp={case.kp}",
           "--thread-priority", str(case.priority), *extra, "--metrics", str(out), "--quiet"]
    load0, t0 = os.getloadavg()[0], time.monotonic()
    p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=900)
    if p.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({p.returncode}):\n{p.stdout}{p.stderr}")
    m = json.loads(out.read_text())
    return {"case": name, "clock": case.clock, "thread_priority": case.priority, "step_period": case.step_period,
            "kp": case.kp, "options": [a for a in cmd[cmd.index("--step-period"):] if not a.startswith(str(tmp))],
            "wall_s": time.monotonic() - t0, "load_before": load0, "load_after": os.getloadavg()[0],
            "steps": m["steps"], "deadline_misses": m["deadline_misses"],
            "steps_missed_fraction": m["steps_missed_fraction"], "late_commands": m["late_commands"],
            "latency_ms": m["latency_ms"], "writing_error": m.get("writing_error"),
            "recognition_visual_node": m.get("recognition_accuracy"),
            "recognition_of_the_pen": m.get("pen_recognition_accuracy"), "pen_recognition": m.get("pen_recognition")}


def figure(runs: list[dict], path: Path, busy: bool) -> None:
    names = [r["case"] for r in runs]
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    x = range(len(names))
    axes[0].bar(x, [100 * (r["steps_missed_fraction"] or 0.0) for r in runs], color="tab:red")
    axes[0].set_ylabel("steps missed (%)")
    errors = [r["writing_error"] for r in runs]
    top = min(max(errors), 1.5) * 1.15
    axes[1].bar(x, [min(e, top) for e in errors], color="tab:blue")
    for i, e in enumerate(errors):  # the value of each bar (a bar beyond the axis is cut, its value says how far)
        axes[1].text(i, min(e, top), f"{e:.3f}", ha="center", va="bottom", fontsize=6)
    axes[1].set_ylim(0, top * 1.08)
    axes[1].axhline(0.15, color="grey", lw=0.8, ls=":")
    axes[1].set_ylabel("distance to the kinematic writing (goal 0.15)")
    w = 0.4
    axes[2].bar([i - w / 2 for i in x], [r["recognition_visual_node"] or 0.0 for r in runs], w,
                label="visual node (open loop only)")
    axes[2].bar([i + w / 2 for i in x], [r["recognition_of_the_pen"] or 0.0 for r in runs], w, label="the pen")
    axes[2].axhline(0.95, color="grey", lw=0.8, ls=":")
    axes[2].set_ylabel("letters recognised")
    axes[2].legend(fontsize=7)
    for ax in axes:
        ax.set_xticks(list(x))
        ax.set_xticklabels([n.replace(", ", ",\n") for n in names], fontsize=6, rotation=60, ha="right")
        ax.grid(alpha=0.3, axis="y")
    fig.suptitle("the 20 letters through the graph with the MuJoCo arm at 10 ms, kp 100: lockstep, real time with the "
                 "OS's default scheduler and with SCHED_FIFO 50" + (" (both cores kept busy)" if busy else ""),
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="folder for realtime.json and realtime.png")
    ap.add_argument("--letters", default="all")
    ap.add_argument("--repeats", type=int, default=1, help="runs of each case, one case after the other (default 1)")
    ap.add_argument("--busy", action="store_true", help="keep both cores busy (two spinning processes at nice 0) "
                    "during the runs: the machine under load")
    ap.add_argument("--plot-only", action="store_true", help="draw the figure again from the JSON in --out")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    name = "realtime_busy" if args.busy else "realtime"
    if args.plot_only:
        figure(json.loads((out / f"{name}.json").read_text())["runs"], out / f"{name}.png", args.busy)
        return 0
    runs = []
    spinners = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2 if args.busy else 0)]
    try:
        with tempfile.TemporaryDirectory() as tmp:
            dynamics = babble(Path(tmp))
            for _ in range(args.repeats):
                for case_name, case in CASES.items():
                    r = run_case(case_name, case, args.letters, Path(tmp), dynamics)
                    runs.append(r)
                    print(f"{case_name}: {r['deadline_misses']['arm_sim']} of {r['steps']} steps missed, latency p50 "
                          f"{r['latency_ms'].get('p50', float('nan')):.2f} ms; writing {r['writing_error']:.3f}; "
                          f"the pen recognised {r['recognition_of_the_pen']:.2f}; load {r['load_before']:.1f}",
                          flush=True)
    finally:
        for sp in spinners:
            sp.terminate()
            sp.wait()
    (out / f"{name}.json").write_text(json.dumps({"runs": runs, "letters": args.letters, "busy": args.busy,
                                                  "command": "scripts/bench_realtime.py"
                                                             + (" --busy" if args.busy else "")}, indent=1))
    figure(runs, out / f"{name}.png", args.busy)
    print(f"wrote {out / f'{name}.json'} and {out / f'{name}.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
