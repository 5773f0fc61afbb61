"""``pcaif bag plot``: what the arm wrote (pen) against the visual prediction, one panel per
episode, and the error topics over time, from a graph bag."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from pcaif_bag.bagio import Bag
from pcaif_bag.errors import BagError
from pcaif_bag.inspection import episode_series

__all__ = ["plot_bag"]


def plot_bag(path: str | Path, out: str | Path, namespace: str | None = None) -> Path:
    """What the arm wrote (pen) against the visual prediction (oᵛ, and the controller's goal T(oᵛ)
    when recorded), one panel per episode, and the error topics over time."""
    import matplotlib  # lazy: matplotlib only for plots

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # lazy: matplotlib only for plots

    keys = ("pen", "o_v", "goal", "teacher", "error_sq", "eps_v", "eps_m")
    with Bag(path) as bag:
        eps = episode_series(bag, keys, namespace)
    traj = [e for e in eps if any(k in e and e[k].size for k in ("pen", "o_v", "teacher"))]
    if not traj:
        raise BagError(f"{path}: no pen, visual prediction or teacher trajectory to plot")
    n = len(traj)
    cols = min(n, 6)
    rows_traj = math.ceil(n / cols)
    err_keys = [k for k in ("error_sq", "eps_v", "eps_m") if any(k in e and e[k].size for e in eps)]
    fig = plt.figure(figsize=(2.6 * cols, 2.6 * rows_traj + (2.4 if err_keys else 0)), constrained_layout=True)
    gs = fig.add_gridspec(rows_traj + (1 if err_keys else 0), cols)
    # (label, color, line style, width, marker): oᵛ and the goal often overlap; a wide pale band
    # under a thin dotted line with points keeps both visible
    styles = {"o_v": ("oᵛ visual prediction", "tab:blue", "-", 4.0, "", 0.35),
              "goal": ("T(oᵛ) goal", "darkgreen", ":", 1.4, "o", 1.0),
              "teacher": ("demonstration", "tab:gray", "-", 1.5, "", 1.0),
              "pen": ("pen (what the arm wrote)", "tab:red", "-", 1.5, "", 1.0)}
    for i, e in enumerate(traj):
        ax = fig.add_subplot(gs[i // cols, i % cols])
        for k in ("teacher", "o_v", "goal", "pen"):
            if k in e and e[k].size:
                label, color, ls, lw, marker, alpha = styles[k]
                ax.plot(e[k][:, 0], e[k][:, 1], ls=ls, color=color, lw=lw, marker=marker, ms=2.5, markevery=4,
                        alpha=alpha, label=label if i == 0 else None)
        ax.set_title(f"{e.get('letter')} (episode {e.get('episode')})", fontsize=9)
        ax.set_aspect("equal", adjustable="datalim")
        ax.tick_params(labelsize=7)
        ax.set_xlabel("x (canvas units)", fontsize=7)
        if i % cols == 0:
            ax.set_ylabel("y (canvas units)", fontsize=7)
    if traj:
        fig.legend(loc="outside upper center", ncol=4, fontsize=8)
    if err_keys:
        ax = fig.add_subplot(gs[rows_traj, :])
        offset = 0
        labels = {"error_sq": "‖e‖² sensory error", "eps_v": "‖εᵛ‖ visual error", "eps_m": "‖εᵐ‖ motor error"}
        colors = {"error_sq": "tab:purple", "eps_v": "tab:blue", "eps_m": "tab:orange"}
        for j, e in enumerate(eps):
            T = max((e[k].shape[0] for k in err_keys if k in e), default=0)
            for k in err_keys:
                if k in e and e[k].size:
                    v = e[k][:, 0] if k == "error_sq" else np.linalg.norm(e[k], axis=1)
                    ax.plot(offset + np.arange(len(v)), v, color=colors[k], lw=1, label=labels[k] if j == 0 else None)
            if j:
                ax.axvline(offset - 0.5, color="0.8", lw=0.8)
            ax.text(offset + T / 2, 1.0, str(e.get("letter")), transform=ax.get_xaxis_transform(),
                    ha="center", va="bottom", fontsize=8)
            offset += T
        ax.set_yscale("log")
        ax.set_xlabel("step (episodes one after the other)")
        ax.set_ylabel("error (log scale)")
        ax.legend(fontsize=8, loc="upper right")
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
