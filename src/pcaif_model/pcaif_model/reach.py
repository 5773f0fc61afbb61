"""How close an arm can come to given points: the floor of any writer's tracking error through it
(an analysis of the body, used by training reports and tests; scipy's k-d tree is loaded when it runs)."""

from __future__ import annotations

from typing import cast

import numpy as np

from pcaif_model.arm import Arm
from pcaif_model.validation import check_array, check_positive_int

__all__ = ["reach_distance"]


def reach_distance(arm: Arm, points: np.ndarray, grid_points: int = 200_000, steps: int = 2000) -> np.ndarray:
    """Distance from each point (N, 2) to the nearest pen position ``arm`` can reach with its
    bounded joints (θ = offset + s·u, u ∈ [−1, 1]): the nearest posture of a grid over u, then
    projected gradient descent on ‖f − point‖² from it. No writer through this arm can come
    closer to those points: the floor of its tracking error."""
    # lazy, as data.py's .mat reader: scipy loads in 0.4 s, and every pcaif command imports this module
    from scipy.spatial import cKDTree

    points = check_array("points", points, (None, 2))
    check_positive_int("grid_points", grid_points)
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 0:
        raise ValueError(f"steps must be an integer ≥ 0, got {steps!r}")
    cfg, n = arm.config, arm.n_joints
    offsets, lengths, base, scale = (np.asarray(cfg.joint_offsets), np.asarray(cfg.link_lengths), np.asarray(cfg.base),
                                     cfg.joint_scale)

    def pen(u: np.ndarray) -> np.ndarray:
        return arm.pen(offsets + scale * u)

    axis = np.linspace(-1.0, 1.0, max(3, int(round(grid_points ** (1.0 / n)))))
    grid = np.stack(np.meshgrid(*([axis] * n), indexing="ij"), axis=-1).reshape(-1, n)
    best, nearest = cKDTree(pen(grid)).query(points)
    u = prev = grid[nearest]
    # step: 1 / a bound on the curvature of ½‖f − point‖² in u: with the links' tail sums Tᵢ,
    # ‖∂f/∂u‖² ≤ s²·ΣTᵢ² and ‖∂²f/∂u²‖ ≤ s²·ΣTᵢ, times the largest residual ‖point − base‖ + ΣL
    tails = np.cumsum(lengths[::-1])[::-1]
    r_max = np.linalg.norm(points - base, axis=1) + float(np.sum(lengths))
    step = 1.0 / (scale**2 * (float(np.sum(tails**2)) + r_max * float(np.sum(tails))))[:, None]
    for k in range(steps):  # accelerated projected gradient (Nesterov's momentum, FISTA-style)
        y = np.clip(u + (k / (k + 3.0)) * (u - prev), -1.0, 1.0)
        pos, jac_theta = arm.pen_and_jacobian(offsets + scale * y)
        jac = jac_theta * scale  # ∂f/∂u = s·∂f/∂θ
        prev, u = u, np.clip(y - step * np.einsum("bij,bi->bj", jac, pos - points), -1.0, 1.0)
        best = np.minimum(best, np.linalg.norm(pen(u) - points, axis=1))
    return cast(np.ndarray, best)
