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

    .venv/bin/python scripts/realtime_gains.py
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
from pcaif_model.models import load_model
from pcaif_model.mujoco_body import MujocoBody, MujocoBodyConfig
from pcaif_model.plant import LateBody

ROOT = Path(__file__).resolve().parents[1]
BUDGETS = (1, 3, 10)
LATENCY, STEP_PERIOD, KP = 0.003, 0.01, 100.0


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default=str(ROOT / "docs/figures/realtime/dynamics_gains.json"))
    p.add_argument("--data", help="data set file (default: ../shared/data or $PCAIF_DATA)")
    args = p.parse_args()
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


if __name__ == "__main__":
    raise SystemExit(main())
