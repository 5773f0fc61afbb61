#!/usr/bin/env python3
"""Benchmark: how long a full 20-letter training of both models takes here (the recipes of the
shipped models/visual_all.npz and motor_all.npz, ``pcaif_apps.training.ALPHABET_VISUAL`` and
``ALPHABET_MOTOR``), against the goal of 30 minutes for both.

Each training is run for a slice of its iterations (the time per iteration is constant: the batch
and the network do not change), timed in wall-clock and process CPU seconds, and extrapolated to
the full recipe; the notebook-size visual training (3 letters, n = 100) is timed in the same run
as the reference, so the ratio says how much of a slow run is the machine's load. The load
average before and after is printed.

    .venv/bin/python scripts/bench_alphabet.py [--visual-iterations 60] [--motor-iterations 400] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

from pcaif_apps.training import (
    ALPHABET_MOTOR,
    ALPHABET_VISUAL,
    VisualTrainingConfig,
    train_motor,
    train_visual,
)
from pcaif_model.data import ALPHABET, letter_split, load_character_trajectories
from pcaif_model.models import load_model

ROOT = Path(__file__).resolve().parents[1]

GOAL_MINUTES = 30.0


def timed(fn) -> tuple[float, float]:
    w, c = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - w, time.process_time() - c


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--visual-iterations", type=int, default=60)
    ap.add_argument("--motor-iterations", type=int, default=400)
    ap.add_argument("--data", help="data set file (default: $PCAIF_DATA or the shared data)")
    ap.add_argument("--json", help="write the numbers here")
    args = ap.parse_args()
    load0 = os.getloadavg()
    ds = load_character_trajectories(args.data)
    alphabet = letter_split(ds, tuple(ALPHABET))
    abc = letter_split(ds, ("a", "b", "c"))
    visual = load_model(ROOT / "models" / "visual_all.npz", kind="visual")
    out: dict = {"recipes": {"visual": ALPHABET_VISUAL.__dict__, "motor": ALPHABET_MOTOR.__dict__}}
    ref_cfg = VisualTrainingConfig(iterations=args.visual_iterations)
    w, c = timed(lambda: train_visual(abc, ref_cfg, progress=False))
    out["notebook_visual_it_per_s"] = args.visual_iterations / w
    v_cfg = replace(ALPHABET_VISUAL, iterations=args.visual_iterations)
    w, c = timed(lambda: train_visual(alphabet, v_cfg, progress=False))
    out["visual"] = {"it_per_s": args.visual_iterations / w, "cpu_it_per_s": args.visual_iterations / c,
                     "full_minutes": ALPHABET_VISUAL.iterations * w / args.visual_iterations / 60}
    m_cfg = replace(ALPHABET_MOTOR, iterations=args.motor_iterations, eval_every=args.motor_iterations)
    w, c = timed(lambda: train_motor(visual, alphabet, m_cfg, progress=False))
    out["motor"] = {"it_per_s": args.motor_iterations / w, "cpu_it_per_s": args.motor_iterations / c,
                    "full_minutes": ALPHABET_MOTOR.iterations * w / args.motor_iterations / 60}
    total = out["visual"]["full_minutes"] + out["motor"]["full_minutes"]
    out.update({"full_minutes_both": total, "goal_minutes": GOAL_MINUTES, "load_average": [load0, os.getloadavg()],
                "openblas_threads": os.environ.get("OPENBLAS_NUM_THREADS")})
    print(f"notebook-size visual training (3 letters, n=100): {out['notebook_visual_it_per_s']:.1f} it/s (reference)")
    for k in ("visual", "motor"):
        r = out[k]
        print(f"20-letter {k}: {r['it_per_s']:.2f} it/s ({r['cpu_it_per_s']:.2f} per CPU-second) -> "
              f"{r['full_minutes']:.1f} min for the recipe's iterations")
    print(f"both: {total:.1f} min (goal {GOAL_MINUTES:.0f}); load average {load0[0]:.1f} -> {os.getloadavg()[0]:.1f}")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2, default=str) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
