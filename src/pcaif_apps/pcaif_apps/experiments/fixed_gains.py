"""The strongest fixed-gain alternative to precision weighting: for each condition of the
precision experiment, the fixed gains (α_m, α_hᵐ, α_hᵛ) with the lowest error on the *training*
letters, searched over a grid fine enough that the optimum lies inside it.

Candidates (every one a fixed, unweighted setting):

- ``neither``: (0, 0, 0);
- ``visual_to_motor``: (α_m, α_hᵐ, 0) over :data:`~pcaif_apps.experiments.gains.ALPHA_M_GRID` ×
  :data:`~pcaif_apps.experiments.gains.ALPHA_H_M_GRID`;
- ``motor_to_visual``: (0, 0, α_hᵛ) over :data:`ALPHA_H_V_FINE`;
- ``both_fixed``: the control gains chosen for the perturbation experiment with α_hᵛ over
  :data:`ALPHA_H_V_FINE`.

The training cases are the precision experiment's tuning cases (impairment and noise seeds
disjoint from the evaluation's). The choice, its grid and whether it sits on an edge of an axis
of its family are recorded.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from pcaif_apps.experiments.gains import ALPHA_H_M_GRID, ALPHA_M_GRID

__all__ = ["ALPHA_H_V_FINE", "candidates", "search", "QUICK_ALPHA_H_V"]

# 0.05 … 1.5, about 15 % apart where the impaired optimum lies
ALPHA_H_V_FINE = (0.05, 0.08, 0.1, 0.12, 0.14, 0.17, 0.2, 0.24, 0.28, 0.33, 0.4, 0.5, 0.7, 1.0, 1.5)
QUICK_ALPHA_H_V = (0.05, 0.1, 0.17, 0.24, 0.33, 0.5, 1.0, 1.5)

Gains = tuple[float, float, float]  # (α_m, α_hᵐ, α_hᵛ)


def candidates(control: tuple[float, float], alpha_h_v: tuple[float, ...] = ALPHA_H_V_FINE,
               alpha_m: tuple[float, ...] = ALPHA_M_GRID, alpha_h_m: tuple[float, ...] = ALPHA_H_M_GRID) -> list[dict[str, Any]]:
    """Every fixed-gain candidate: family name and gains."""
    out: list[dict[str, Any]] = [{"family": "neither", "gains": (0.0, 0.0, 0.0)}]
    out += [{"family": "visual_to_motor", "gains": (am, ahm, 0.0)} for am in alpha_m for ahm in alpha_h_m]
    out += [{"family": "motor_to_visual", "gains": (0.0, 0.0, ahv)} for ahv in alpha_h_v]
    out += [{"family": "both_fixed", "gains": (control[0], control[1], ahv)} for ahv in alpha_h_v]
    return out


def _on_edge(best: dict[str, Any], grid: list[dict[str, Any]]) -> bool:
    """Whether a varied gain of the chosen candidate is the smallest or largest of its family's axis."""
    family = [g["gains"] for g in grid if g["family"] == best["family"]]
    for axis in range(3):
        values = sorted({g[axis] for g in family})
        if len(values) > 1 and best["gains"][axis] in (values[0], values[-1]):
            return True
    return False


def search(conditions: tuple[str, ...], cands: list[dict[str, Any]],
           train_error: Callable[[str, Gains], float]) -> dict[str, Any]:
    """For each condition, the candidate of the lowest ``train_error(condition, gains)``."""
    out: dict[str, Any] = {}
    for c in conditions:
        grid = [{"family": k["family"], "gains": tuple(float(v) for v in k["gains"]),
                 "train_error": float(train_error(c, k["gains"]))} for k in cands]
        finite = [g for g in grid if np.isfinite(g["train_error"])]
        best = min(finite, key=lambda g: g["train_error"])
        out[c] = {"family": best["family"], "gains": list(best["gains"]), "train_error": best["train_error"],
                  "on_grid_edge": _on_edge(best, grid), "grid": [{**g, "gains": list(g["gains"])} for g in grid]}
    return out
