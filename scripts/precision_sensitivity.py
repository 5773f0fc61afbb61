#!/usr/bin/env python3
"""Sensitivity of the precision experiment's claim to the estimator's τ and prior Σ₀.

``pcaif experiment precision`` chooses (τ, Σ₀) on the training letters. This script evaluates the
precision-weighted setting on the *test* letters for every point of that grid, against the fixed-
gain errors of the full run's JSON, to show how much the claim depends on the choice. It selects
nothing.

    .venv/bin/python scripts/precision_sensitivity.py [--json docs/figures/precision/precision.json]
        [--out docs/figures/precision/sensitivity.json]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

from pcaif_apps.experiments import precision as P
from pcaif_apps.experiments.context import Context
from pcaif_model.jsonio import write_json
from pcaif_model.precision import PrecisionConfig

FIGURES = Path(__file__).resolve().parents[1] / "docs" / "figures" / "precision"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", default=str(FIGURES / "precision.json"), help="the full run's result")
    ap.add_argument("--out", default=str(FIGURES / "sensitivity.json"))
    args = ap.parse_args(argv)
    full = json.loads(Path(args.json).read_text())
    n = full["numbers"]
    if full.get("quick"):
        raise SystemExit(f"{args.json} is a --quick run; give the full run's JSON")
    ctx = Context(out=Path(tempfile.mkdtemp()), log=lambda s: None)
    visual, motor, _ = ctx.models()
    split, arm = ctx.split(visual.letters), ctx.arm(motor)
    gains = n["gains"]
    labels = np.repeat(np.arange(len(visual.letters)), n["episodes_per_letter"])
    cases = {c: P._cases(visual.model, c, tuple(n["conditions"][c]["values"]), n["impaired_models_per_sigma"], 0,
                         n["noise_seeds"]) for c in P.CONDITIONS}
    rows = []
    for g in n["precision_config_grid"]:
        pc = PrecisionConfig(tau=g["tau"], prior_variance=g["prior_variance"], prior_weight=n["precision_config"]["prior_weight"])
        row: dict = {"tau": g["tau"], "prior_factor": g["prior_factor"], "train_ratio_to_best_fixed": g["ratio_to_best_fixed"]}
        for c, signal in P.CONDITIONS.items():
            per: dict[float, list[float]] = {}
            for s2, vm, pert in cases[c]:
                tr = ctx.run(vm, motor.model, arm, labels, P._settings(gains, "precision", pert, pc))
                per.setdefault(s2, []).append(P._error(tr[signal], labels, split, "test"))
            errors = dict(n["mean_errors"][c])
            errors["precision"] = float(np.mean([np.mean(v) for v in per.values()]))
            row[c] = {"error": errors["precision"], **P._claim(errors)}
        rows.append(row)
        print(f"tau {g['tau']:g}, prior x{g['prior_factor']:g}: " + ", ".join(
            f"{c} {row[c]['precision_vs_best']:+.3f} vs best" for c in P.CONDITIONS), file=sys.stderr, flush=True)
    holds = {c: sum(bool(r[c]["within_10pc_of_best"] and r[c]["25pc_better_than_worst"]) for r in rows) for c in P.CONDITIONS}
    write_json(Path(args.out), {"grid": rows, "claim_holds_at": holds, "grid_points": len(rows), "from": args.json})
    print(json.dumps({"claim_holds_at": holds, "grid_points": len(rows)}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
