"""``pcaif experiment NAME``: its arguments, checked, and the run they ask for."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from pcaif_apps.experiments import REGISTRY, Context, run_experiment
from pcaif_apps.experiments.sweep import DEFAULT_CONNECT_TIMEOUT, SweepSpec
from pcaif_ros.argtypes import finite_float

__all__ = ["HELP", "description", "add_arguments", "run"]

HELP = "run a paper experiment in-process: figures (PNG) and numbers (JSON)"


def description() -> str:
    return "Experiments: " + "; ".join(f"{k}: {v[0]}" for k, v in REGISTRY.items()) + "; all: every experiment once."


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("name", help="experiment name, or 'all'")
    p.add_argument("--out", required=True, help="folder for the figures and NAME.json")
    p.add_argument("--quick", action="store_true",
                   help="small sizes for CI; trains small models itself unless --visual/--motor are given")
    p.add_argument("--visual", help="visual model (default, full runs: models/visual_abc.npz)")
    p.add_argument("--motor", help="motor model (default, full runs: models/motor_abc.npz)")
    p.add_argument("--seeds", type=int, help="seeds / repetitions (default: the experiment's, per --quick)")
    p.add_argument("--letter-counts", help="capacity only: comma-separated letter counts, e.g. 1,2,4,8,16")
    p.add_argument("--progress", action="store_true",
                   help="progress bars while training models, and of the runs of a sweep when stderr is no terminal")
    p.add_argument("--data", help="Character Trajectories .mat file (default: $PCAIF_DATA or the shared data)")
    p.add_argument("--model-cache", metavar="DIR",
                   help="--quick: keep the small a, b, c models it trains in DIR and read them back in later runs "
                        "(keyed by the data file, the letters, the recipes and the commit)")
    p.add_argument("--jobs", type=int, default=1,
                   help="local worker processes for the independent runs (seeds, letter counts, gain grids): "
                        "1 (default, reproducible timing) runs them here, 0 uses every core")
    p.add_argument("--dask", metavar="ADDRESS",
                   help="run them on the workers of this Dask distributed scheduler (e.g. tcp://host:8786)")
    p.add_argument("--dask-timeout", type=finite_float, default=DEFAULT_CONNECT_TIMEOUT,
                   help="seconds to reach the --dask scheduler before failing")


def run(args: argparse.Namespace) -> int:
    if args.name != "all" and args.name not in REGISTRY:
        raise ValueError(f"unknown experiment {args.name!r}; choose from {', '.join(list(REGISTRY) + ['all'])}")
    if args.seeds is not None and args.seeds < 1:
        raise ValueError(f"--seeds must be ≥ 1, got {args.seeds}")
    counts = None
    if args.letter_counts:
        try:
            counts = [int(v) for v in args.letter_counts.split(",") if v.strip()]
        except ValueError:
            raise ValueError(f"--letter-counts must be integers separated by commas, got {args.letter_counts!r}") from None
        if not counts or min(counts) < 1 or max(counts) > 20:
            raise ValueError(f"--letter-counts must be between 1 and 20, got {counts}")
    sweep = SweepSpec(jobs=args.jobs, dask=args.dask, connect_timeout=args.dask_timeout)
    ctx = Context(out=Path(args.out), quick=args.quick, visual=args.visual, motor=args.motor, seeds=args.seeds,
                  data=args.data, progress=args.progress, letter_counts=counts, sweep=sweep,
                  model_cache=args.model_cache)
    t0 = time.perf_counter()
    run_experiment(args.name, ctx)
    print(f"experiment {args.name}: {time.perf_counter() - t0:.1f} s, results in {args.out}")
    return 0
