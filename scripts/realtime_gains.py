"""The gains of the correction through the body's dynamics for the graph in real time, chosen on
the training letters with a budget of gradient steps per step.

``pcaif experiment dynamics`` chooses α_m with 10 gradient steps a step (in-process, every command
3 ms late: α_m 10, 0.128 from the kinematic writing). In the graph those 10 steps cost the
controller 0.85 ms a step, and on this shared 2-core machine they made the graph miss most of its
deadlines (docs/graph.md). Here the same choice, in-process (LateBody, 3 ms, the graph's p50
latency; the shipped 20-letter models at 10 ms and kp 100; the dynamics babbled as the experiment
babbles them), for 1, 3 and 10 gradient steps a step: α_m minimising the mean distance to the
training letters at each budget. Writes JSON (``--out``, default
docs/figures/realtime/dynamics_gains.json); about a minute.

With ``--latency-aware`` the model is the one for every latency (:mod:`pcaif_model.latency_dynamics`,
``pcaif babble-body --latency-aware``: from the joints' effort, told the latency of each command,
as the controller's ``latency_compensation`` is in real time), and the choice is made on the
letters written with every command 3, 5 and 7 ms late (the graph's arrival times at 10 ms: p50 about
3 ms at a light load, 5 ms at a heavy one) and 2 % of the steps missed at random (SELECTION_MISSES:
the graph's runs at load 2–6 missed 1.4–3 %; a gain chosen without misses is fragile to them), the
mean of the three. Today's model is measured at
the same latencies, with the gains chosen the same way, for comparison. Then, with the chosen
gains, the letters are written again with a fraction of the steps missed at random (MISSES: the
command of a missed step is not used, the body holds the one before all step, as in the graph),
to measure what the graph's missed deadlines cost. Default JSON:
docs/figures/realtime/dynamics_gains_latency.json; about 4 minutes.

    .venv/bin/python scripts/realtime_gains.py
    .venv/bin/python scripts/realtime_gains.py --latency-aware
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from pcaif_apps.experiments.context import Context
from pcaif_apps.experiments.distance import mean_distance
from pcaif_apps.experiments.dynamics import ALPHA_M_GRID, FULL_BABBLING, LetterWriter
from pcaif_apps.experiments.paths import ALPHABET_MOTOR_FILE, ALPHABET_VISUAL_FILE
from pcaif_model.arm import Arm
from pcaif_model.body import KinematicBody
from pcaif_model.body_dynamics import DynamicsForwardModel
from pcaif_model.dynamics_file import learn_body_dynamics
from pcaif_model.jsonio import write_json
from pcaif_model.latency_dynamics import LatencyForwardModel
from pcaif_model.models import load_model
from pcaif_model.mujoco_body import MujocoBody, MujocoBodyConfig
from pcaif_model.plant import LateBody

ROOT = Path(__file__).resolve().parents[1]
BUDGETS = (1, 3, 10)
LATENCY, STEP_PERIOD, KP = 0.003, 0.01, 100.0
AWARE_LATENCIES, AWARE_BUDGETS = (0.003, 0.005, 0.007), (1, 3)
MISSES = (0.0, 0.01, 0.02, 0.05, 0.1)
SELECTION_MISSES = 0.02


class MissingBody(LateBody):
    """A late body whose commands are each lost with probability ``fraction`` (seeded): a missed
    step of the graph, the body holding its last command throughout."""

    def __init__(self, body: MujocoBody, latency: float, fraction: float, seed: int = 5) -> None:
        super().__init__(body, latency)
        self.fraction, self.rng = fraction, np.random.default_rng(seed)

    def advance(self, dt: float) -> Any:
        if self._pending is not None and self.rng.random() < self.fraction:
            self._pending = None
        return super().advance(dt)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", help="JSON to write (default: docs/figures/realtime/dynamics_gains.json, with "
                   "--latency-aware dynamics_gains_latency.json)")
    p.add_argument("--data", help="data set file (default: ../shared/data or $PCAIF_DATA)")
    p.add_argument("--latency-aware", action="store_true", help="the model for every latency (see above)")
    p.add_argument("--latencies", type=float, nargs="+", default=list(AWARE_LATENCIES), metavar="S",
                   help=f"with --latency-aware: the command latencies (s) the choice averages over (default "
                        f"{' '.join(f'{v:g}' for v in AWARE_LATENCIES)})")
    p.add_argument("--budgets", type=int, nargs="+", default=list(AWARE_BUDGETS), metavar="N",
                   help=f"with --latency-aware: the gradient steps a step (default {' '.join(map(str, AWARE_BUDGETS))})")
    p.add_argument("--selection-misses", type=float, default=SELECTION_MISSES, metavar="F",
                   help=f"with --latency-aware: the fraction of the steps missed at random while choosing (default "
                        f"{SELECTION_MISSES:g}; the graph at thread_priority 50 missed none)")
    args = p.parse_args()
    if args.latency_aware:
        if not all(0.0 <= v < STEP_PERIOD for v in args.latencies) or not all(n >= 1 for n in args.budgets) \
                or not 0.0 <= args.selection_misses < 1.0:
            p.error(f"--latencies in [0, {STEP_PERIOD:g}) s, --budgets ≥ 1, --selection-misses in [0, 1)")
        return latency_aware(args.out or str(ROOT / "docs/figures/realtime/dynamics_gains_latency.json"), args.data,
                             tuple(args.latencies), tuple(args.budgets), args.selection_misses)
    args.out = args.out or str(ROOT / "docs/figures/realtime/dynamics_gains.json")
    ctx = Context(out=Path(args.out).parent, data=args.data)
    visual, motor = load_model(ALPHABET_VISUAL_FILE, "visual"), load_model(ALPHABET_MOTOR_FILE, "motor")
    arm, split = Arm(motor.arm), ctx.split(visual.letters)
    writer = LetterWriter(visual, motor, arm, STEP_PERIOD)
    kinematic = writer.run(KinematicBody(arm))["pen"]
    body = MujocoBodyConfig(kp=KP)
    model = DynamicsForwardModel(arm, learn_body_dynamics(arm, body, STEP_PERIOD, LATENCY, FULL_BABBLING).dynamics)
    rows: list[dict[str, Any]] = []
    for iterations in BUDGETS:
        for alpha_m in ALPHA_M_GRID:
            pen = writer.run(LateBody(MujocoBody(arm, body), LATENCY), alpha_m=alpha_m, iterations=iterations,
                             dynamics=model)["pen"]
            ok = bool(np.isfinite(pen).all())
            rows.append({"alpha_m": alpha_m, "iterations": iterations,
                         "train": float(mean_distance(pen, writer.labels, split, which="train")["mean"]) if ok else None,
                         "kinematic": float(np.linalg.norm(pen - kinematic, axis=-1).mean()) if ok else None})
            print(f"{iterations:2d} steps, α_m {alpha_m:g}: train {rows[-1]['train']}", flush=True)
    chosen = {str(n): min((r for r in rows if r["iterations"] == n and r["train"] is not None),
                          key=lambda r: r["train"]) for n in BUDGETS}
    write_json(args.out, {"chosen": chosen, "rows": rows, "latency": LATENCY, "step_period": STEP_PERIOD, "kp": KP,
                          "selection": "per budget of gradient steps, α_m minimising the mean distance to the "
                                       "training letters; 'kinematic': the distance to the kinematic writing"})
    for n, r in chosen.items():
        print(f"{n} steps a step: α_m {r['alpha_m']:g} (train {r['train']:.4f}, {r['kinematic']:.3f} from the kinematic)")
    return 0


def latency_aware(out: str, data: str | None, latencies: tuple[float, ...] = AWARE_LATENCIES,
                  budgets: tuple[int, ...] = AWARE_BUDGETS, selection_misses: float = SELECTION_MISSES) -> int:
    """Today's model (babbled 3 ms late) and the model for every latency, each per budget with α_m
    chosen on the training letters averaged over ``latencies`` with ``selection_misses`` of the
    steps missed; the distances at each latency."""
    ctx = Context(out=Path(out).parent, data=data)
    visual, motor = load_model(ALPHABET_VISUAL_FILE, "visual"), load_model(ALPHABET_MOTOR_FILE, "motor")
    arm, split = Arm(motor.arm), ctx.split(visual.letters)
    writer = LetterWriter(visual, motor, arm, STEP_PERIOD)
    kinematic = writer.run(KinematicBody(arm))["pen"]
    body = MujocoBodyConfig(kp=KP)
    learned = learn_body_dynamics(arm, body, STEP_PERIOD, LATENCY, FULL_BABBLING, latency_aware=True)
    assert learned.latency is not None
    today = DynamicsForwardModel(arm, learned.dynamics)
    rows: list[dict[str, Any]] = []
    for model in ("today", "latency_aware"):
        for iterations in budgets:
            for alpha_m in ALPHA_M_GRID:
                row: dict[str, Any] = {"model": model, "alpha_m": alpha_m, "iterations": iterations, "at": {}}
                for late in latencies:
                    fm = today if model == "today" else LatencyForwardModel(arm, learned.latency, late)
                    pen = writer.run(MissingBody(MujocoBody(arm, body), late, selection_misses), alpha_m=alpha_m,
                                     iterations=iterations, dynamics=fm)["pen"]
                    ok = bool(np.isfinite(pen).all())
                    row["at"][f"{late * 1000:g} ms"] = {
                        "train": float(mean_distance(pen, writer.labels, split, which="train")["mean"]) if ok else None,
                        "kinematic": float(np.linalg.norm(pen - kinematic, axis=-1).mean()) if ok else None}
                trains = [v["train"] for v in row["at"].values()]
                row["train"] = float(np.mean(trains)) if None not in trains else None
                rows.append(row)
                print(f"{model}, {iterations} steps, α_m {alpha_m:g}: train {row['train']}", flush=True)
    open_loop = {f"{late * 1000:g} ms": float(np.linalg.norm(writer.run(LateBody(MujocoBody(arm, body), late))["pen"]
                                                              - kinematic, axis=-1).mean()) for late in latencies}
    chosen = {f"{m}, {n}": min((r for r in rows if r["model"] == m and r["iterations"] == n and r["train"] is not None),
                               key=lambda r: r["train"]) for m in ("today", "latency_aware") for n in budgets}
    missed: dict[str, Any] = {}
    for name, r in chosen.items():
        for late in latencies[:2]:
            for fraction in MISSES:
                fm = today if r["model"] == "today" else LatencyForwardModel(arm, learned.latency, late)
                pen = writer.run(MissingBody(MujocoBody(arm, body), late, fraction), alpha_m=r["alpha_m"],
                                 iterations=r["iterations"], dynamics=fm)["pen"]
                missed.setdefault(name, {}).setdefault(f"{late * 1000:g} ms", {})[f"{fraction:g}"] = float(
                    np.linalg.norm(pen - kinematic, axis=-1).mean()) if np.isfinite(pen).all() else None
        print(f"{name}, steps missed {MISSES}: {missed[name]}", flush=True)
    write_json(out, {"chosen": chosen, "rows": rows, "open_loop_kinematic": open_loop, "missed": missed,
                     "latencies": list(latencies), "step_period": STEP_PERIOD, "kp": KP,
                     "babbling": {k: v for k, v in learned.info.items() if k != "config"},
                     "selection_misses": selection_misses,
                     "selection": "per model and budget of gradient steps, α_m minimising the mean distance to the "
                                  "training letters, averaged over the latencies, with selection_misses of the steps "
                                  "missed at random; 'kinematic': the distance to the kinematic writing; 'missed': "
                                  "with the chosen gains, by the fraction of the steps missed"})
    for name, r in chosen.items():
        print(f"{name} steps a step: α_m {r['alpha_m']:g} (train {r['train']:.4f}); from the kinematic: "
              + ", ".join(f"{k} {v['kinematic']:.3f}" for k, v in r["at"].items()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
