#!/usr/bin/env python3
"""Benchmark of offline training: iterations/s of visual and motor training at the notebook's size
(batch 60, n = 100, T = 60), beside the machine's float64 matmul throughput measured in the same
run, the FLOPs an iteration needs, and the resulting fraction of the machine's limit.

    .venv/bin/python scripts/bench_training.py [--visual-iterations 200] [--motor-iterations 100] [--json FILE]

The authors' notebook (PyTorch CPU) on this machine: 13.0 visual it/s (2 threads), 3.4–3.9 motor
it/s; the project's goal is ≥ 10× both.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src" / "pcaif_core"))

from pcaif_core.data import letter_split, load_character_trajectories  # noqa: E402
from pcaif_core.models import load_model  # noqa: E402
from pcaif_core.training import MotorTrainingConfig, VisualTrainingConfig, train_motor, train_visual  # noqa: E402

NOTEBOOK = {"visual": 13.0, "motor": 3.65}  # it/s, midpoint of 3.4–3.9 for motor


def matmul_gflops(n: int, repeat: int = 20) -> float:
    rng = np.random.default_rng(0)
    a, b = rng.random((n, n)), rng.random((n, n))
    a @ b
    t = time.perf_counter()
    for _ in range(repeat):
        a @ b
    return 2 * n**3 * repeat / (time.perf_counter() - t) / 1e9


def small_matmul_gflops(rows: int, inner: int, cols: int, repeat: int = 20000) -> float:
    rng = np.random.default_rng(0)
    a, b = rng.random((rows, inner)), rng.random((inner, cols))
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


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--visual-iterations", type=int, default=200)
    ap.add_argument("--motor-iterations", type=int, default=100)
    ap.add_argument("--data", default=None)
    ap.add_argument("--visual-model", default=str(ROOT / "models" / "visual_abc.npz"))
    ap.add_argument("--json", help="write the numbers here")
    args = ap.parse_args()

    big = matmul_gflops(1024)
    small = small_matmul_gflops(60, 100, 50)
    split = letter_split(load_character_trajectories(args.data), ("a", "b", "c"))
    B, n, d, T = 60, 100, 50, 60

    _, mv = train_visual(split, VisualTrainingConfig(iterations=args.visual_iterations), progress=False)
    visual_model = load_model(args.visual_model, kind="visual")
    _, mm = train_motor(visual_model, split, MotorTrainingConfig(iterations=args.motor_iterations, copies=20,
                                                                 eval_every=10**9), progress=False)
    assert mv["batch"] == B and mm["batch"] == B

    rows = []
    for name, m, k, joints in (("visual", mv, 2, 0), ("motor", mm, 3, 3)):
        flops = flops_per_iteration(B, n, d, k, 3, T, joints)
        ips = m["iterations_per_second"]
        rows.append({
            "training": name,
            "iterations_per_second": ips,
            "notebook_iterations_per_second": NOTEBOOK[name],
            "speedup_vs_notebook": ips / NOTEBOOK[name],
            "mflop_per_iteration": flops / 1e6,
            "gflops_achieved": ips * flops / 1e9,
            "fraction_of_peak_matmul": ips * flops / 1e9 / big,
            "fraction_of_small_matmul": ips * flops / 1e9 / small,
            "limit_iterations_per_second_at_peak": big * 1e9 / flops,
        })
    print(f"float64 matmul throughput: {big:.1f} GFLOP/s (1024³), {small:.1f} GFLOP/s at the step's size (60×100 · 100×50)")
    print(f"{'training':8} {'it/s':>8} {'notebook':>9} {'speed-up':>9} {'MFLOP/it':>9} {'GFLOP/s':>8} {'of peak':>8} {'of small':>9}")
    for r in rows:
        print(f"{r['training']:8} {r['iterations_per_second']:8.1f} {r['notebook_iterations_per_second']:9.1f} "
              f"{r['speedup_vs_notebook']:8.1f}× {r['mflop_per_iteration']:9.1f} {r['gflops_achieved']:8.2f} "
              f"{r['fraction_of_peak_matmul']:7.1%} {r['fraction_of_small_matmul']:8.1%}")
    print("batch 60, n = 100, d = 50, T = 60; motor training with 20 copies per letter, as the notebook. "
          "The training commands' default motor batch is one copy per letter (same mean update), 20× cheaper.")
    if args.json:
        Path(args.json).write_text(json.dumps({"matmul_gflops": big, "small_matmul_gflops": small, "results": rows}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
