"""The real-time rows of ``pcaif experiment dynamics``: the in-process model of the graph in real
time (docs/graph.md#real-time). There, each command reaches the body a few milliseconds into its
step (the tick-to-command latency: p50 2.5–2.8 ms, p90 5.3–5.5 ms at 10 ms a step with the MuJoCo arm on
this 2-core machine), and the body holds the last command until then. Here the same body is
wrapped in :class:`pcaif_model.plant.LateBody` with that latency, and the 20 letters are written
open loop and with the correction through the body's dynamics. The dynamics model is learned by
babbling on the late body, and its gains are chosen on the training letters as in the lockstep
rows. Missed steps are not modelled: a miss holds the last command for a whole step."""

from __future__ import annotations

from typing import Any

import numpy as np

from pcaif_apps.experiments.context import Context
from pcaif_model.body_dynamics import DynamicsConfig, DynamicsForwardModel
from pcaif_model.dynamics_file import learn_body_dynamics
from pcaif_model.mujoco_body import MujocoBody, MujocoBodyConfig
from pcaif_model.plant import LateBody

__all__ = ["LATENCIES", "QUICK_LATENCIES", "realtime_rows"]

LATENCIES = (0.003, 0.005)  # s: the graph's tick-to-command latency at 10 ms, p50 and p90, in whole physics steps
QUICK_LATENCIES = (0.003,)


def realtime_rows(ctx: Context, w: Any, split: Any, dt: float, kp: float, ref: dict[str, np.ndarray],
                  grid: list[tuple[float, int, float]], babbling: DynamicsConfig,
                  scores: Any, train: Any) -> dict[str, Any]:
    """{"<L> ms": {"open_loop": scores, "dynamics": scores, "chosen", "babbling"}} for each latency
    below the step period (``w``: the experiment's LetterWriter; ``scores``/``train``: its
    measures; ``grid``: the dynamics rows' (α_m, iterations, α_hᵐ))."""
    out: dict[str, Any] = {}
    for latency in ctx.size(QUICK_LATENCIES, LATENCIES):
        if latency >= dt:
            continue
        cfg = MujocoBodyConfig(kp=kp)
        body = LateBody(MujocoBody(w.arm, cfg), latency)
        open_loop = w.run(body)["pen"]
        learned = learn_body_dynamics(w.arm, cfg, dt, latency, babbling)
        fm, info = DynamicsForwardModel(w.arm, learned.dynamics), learned.info
        tried = [(g, w.run(body, alpha_m=g[0], iterations=g[1], alpha_h_m=g[2], dynamics=fm)["pen"]) for g in grid]
        best = min(tried, key=lambda r: train(r[1], w.labels, split))
        out[f"{latency * 1000:g} ms"] = {
            "latency": latency, "open_loop": scores(open_loop, ref, w.labels, split, w.visual),
            "dynamics": scores(best[1], ref, w.labels, split, w.visual), "chosen": best[0],
            "babbling": {k: v for k, v in info.items() if k != "config"}}
        row = out[f"{latency * 1000:g} ms"]
        ctx.log(f"dynamics, real time: {dt * 1000:.0f} ms, kp {kp:g}, latency {latency * 1000:g} ms: open loop "
                f"{row['open_loop']['kinematic']:.3f}, dynamics {row['dynamics']['kinematic']:.3f} "
                f"(recognition {row['dynamics']['recognition']:.2f})")
    return out
