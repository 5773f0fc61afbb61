#!/usr/bin/env python3
"""Benchmark of offline training: iterations/s of visual and motor training at the notebook's size
(batch 60, n = 100, T = 60), beside the machine's matmul throughput measured in the same run (in
the training's precision), the FLOPs an iteration needs, and the resulting fraction of the
machine's limit. Visual training is timed in float64 and in float32 (PyTorch's default, so the
notebook's precision; ``pcaif train-visual --precision``); motor training in float64.

    .venv/bin/python scripts/bench_training.py [--visual-iterations 200] [--motor-iterations 100]
                                               [--repeats 3] [--json FILE]

The machine is shared, so one run's wall-clock speed mostly measures the load of the moment: each
training is repeated (visual and motor alternately) and the median and best wall-clock it/s are
reported, with the iterations per CPU-second of this process (less sensitive to other processes
taking turns on the cores) and the load average before and after.

The authors' notebook (PyTorch CPU) on this machine: 13.0 visual it/s (2 threads), 3.4–3.9 motor
it/s; the project's goal is ≥ 10× both.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from pcaif_apps.training import (
    MotorTrainingConfig,
    VisualTrainingConfig,
    train_motor,
    train_visual,
)
from pcaif_model.data import letter_split, load_character_trajectories
from pcaif_model.models import load_model

ROOT = Path(__file__).resolve().parents[1]

NOTEBOOK = {"visual": 13.0, "motor": 3.65}  # it/s, midpoint of 3.4–3.9 for motor


def matmul_gflops(n: int, repeat: int = 20, dtype=np.float64) -> float:
    rng = np.random.default_rng(0)
    a, b = rng.random((n, n)).astype(dtype), rng.random((n, n)).astype(dtype)
    a @ b
    t = time.perf_counter()
    for _ in range(repeat):
        a @ b
    return 2 * n**3 * repeat / (time.perf_counter() - t) / 1e9


def small_matmul_gflops(rows: int, inner: int, cols: int, repeat: int = 20000, dtype=np.float64) -> float:
    rng = np.random.default_rng(0)
    a, b = rng.random((rows, inner)).astype(dtype), rng.random((inner, cols)).astype(dtype)
    a @ b
    t = time.perf_counter()
    for _ in range(repeat):
        a @ b
    return 2 * rows * inner * cols * repeat / (time.perf_counter() - t) / 1e9


def flops_per_iteration(B: int, n: int, d: int, k: int, p: int, T: int, arm_joints: int = 0) -> float:
    """Multiply-adds ×2 of one training iteration: prior (W_p, W_f, W_out), posterior (W_outᵀ),
    the four local rules and W_fᵀε' (per step), and for the motor model the arm's Jacobian step."""
    prior = 2 * B * (n * d + d * n + n * k)
    posterior = 2 * B * k * n
    rules = 2 * B * (n * k + n * d + n * d + n * d + p * d)
    ctrl = 2 * B * (2 * arm_joints * 2) if arm_joints else 0
    return float(T * (prior + posterior + rules + ctrl))


def timed(run) -> tuple[dict, float]:
    """Run ``run()`` (a training), return its metrics and the CPU seconds this process spent."""
    cpu = time.process_time()
    _, metrics = run()
    return metrics, time.process_time() - cpu


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--visual-iterations", type=int, default=200)
    ap.add_argument("--motor-iterations", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=3, help="trainings of each kind (median and best reported)")
    ap.add_argument("--data", default=None)
    ap.add_argument("--visual-model", default=str(ROOT / "models" / "visual_abc.npz"))
    ap.add_argument("--json", help="write the numbers here")
    args = ap.parse_args()

    load_before = os.getloadavg()[0]
    big = {dt: matmul_gflops(1024, dtype=dt) for dt in ("float64", "float32")}
    small = {dt: small_matmul_gflops(60, 100, 50, dtype=dt) for dt in ("float64", "float32")}
    split = letter_split(load_character_trajectories(args.data), ("a", "b", "c"))
    visual_model = load_model(args.visual_model, kind="visual")
    B, n, d, T = 60, 100, 50, 60

    def visual(precision):
        return lambda: train_visual(split, VisualTrainingConfig(iterations=args.visual_iterations,
                                                                precision=precision), progress=False)

    runs = {
        "visual": (args.visual_iterations, visual("float64")),
        "visual32": (args.visual_iterations, visual("float32")),
        "motor": (args.motor_iterations, lambda: train_motor(
            visual_model, split, MotorTrainingConfig(iterations=args.motor_iterations, copies=20, eval_every=10**9),
            progress=False)),
    }
    wall: dict[str, list[float]] = {name: [] for name in runs}
    cpu: dict[str, list[float]] = {name: [] for name in runs}
    for _ in range(args.repeats):
        for name, (iterations, run) in runs.items():
            m, cpu_seconds = timed(run)
            assert m["batch"] == B
            wall[name].append(m["iterations_per_second"])
            cpu[name].append(iterations / cpu_seconds)
    load_after = os.getloadavg()[0]

    rows = []
    for name, base, k, joints, dt in (("visual", "visual", 2, 0, "float64"), ("visual32", "visual", 2, 0, "float32"),
                                      ("motor", "motor", 3, 3, "float64")):
        flops = flops_per_iteration(B, n, d, k, 3, T, joints)
        ips = statistics.median(wall[name])
        rows.append({
            "training": name,
            "precision": dt,
            "iterations_per_second": ips,
            "iterations_per_second_runs": wall[name],
            "iterations_per_second_best": max(wall[name]),
            "iterations_per_cpu_second": statistics.median(cpu[name]),
            "notebook_iterations_per_second": NOTEBOOK[base],
            "speedup_vs_notebook": ips / NOTEBOOK[base],
            "speedup_vs_notebook_best": max(wall[name]) / NOTEBOOK[base],
            "mflop_per_iteration": flops / 1e6,
            "gflops_achieved": ips * flops / 1e9,
            "fraction_of_peak_matmul": ips * flops / 1e9 / big[dt],
            "fraction_of_small_matmul": ips * flops / 1e9 / small[dt],
            "limit_iterations_per_second_at_peak": big[dt] * 1e9 / flops,
            "limit_iterations_per_second_at_small": small[dt] * 1e9 / flops,
        })
    for dt in big:
        print(f"{dt} matmul throughput: {big[dt]:.1f} GFLOP/s (1024³), {small[dt]:.1f} GFLOP/s at the step's size "
              "(60×100 · 100×50)")
    print(f"load average {load_before:.2f} before, {load_after:.2f} after (2 cores); "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}; "
          f"{args.repeats} runs of each training, it/s is their median")
    print(f"{'training':8} {'float':>7} {'it/s':>8} {'best':>7} {'it/cpu-s':>9} {'notebook':>9} {'speed-up':>9} {'best':>7} "
          f"{'MFLOP/it':>9} {'GFLOP/s':>8} {'of peak':>8} {'of small':>9}")
    for r in rows:
        print(f"{r['training']:8} {r['precision']:>7} {r['iterations_per_second']:8.1f} {r['iterations_per_second_best']:7.1f} "
              f"{r['iterations_per_cpu_second']:9.1f} {r['notebook_iterations_per_second']:9.1f} "
              f"{r['speedup_vs_notebook']:8.1f}× {r['speedup_vs_notebook_best']:6.1f}× {r['mflop_per_iteration']:9.1f} "
              f"{r['gflops_achieved']:8.2f} {r['fraction_of_peak_matmul']:7.1%} {r['fraction_of_small_matmul']:8.1%}")
    print("batch 60, n = 100, d = 50, T = 60; motor training with 20 copies per letter, as the notebook. "
          "The training commands' default motor batch is one copy per letter (same mean update), 20× cheaper. "
          "it/cpu-s: iterations per CPU-second of this process (for motor, including two free-run evaluations).")
    if args.json:
        Path(args.json).write_text(json.dumps({
            "matmul_gflops": big, "small_matmul_gflops": small, "load_average": [load_before, load_after],
            "repeats": args.repeats, "results": rows}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
