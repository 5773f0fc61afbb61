"""A body with dynamics: the shipped 20-letter models writing through the MuJoCo arm
(:mod:`pcaif_model.mujoco_body`), in lockstep, one step period of physics per step.

Per step period (10, 20, 50 ms) and servo stiffness kp (kv = 2·√(0.1·kp)), each way of writing
the 20 letters once (the motor network's causes one-hot, the visual network free-running):

- ``kinematic``: the kinematic arm, open loop: *the kinematic writing*, the reference;
- ``open_loop``: the MuJoCo arm executing the motor network's free-running commands;
- ``early``: open loop with every set-point sent k steps early (the free-running commands
  shifted, k ∈ 0..8): the best simple alternative, needs the whole trajectory beforehand;
- ``measured``: today's correction on the measured pen, eₜ = yₜ₋₁ − T(oᵛₜ)
  (:mod:`pcaif_model.sensing`), gain α_m from a grid;
- ``dynamics``: the correction on the predicted consequence of the command being sent, through a
  linear model of the body's dynamics learned by motor babbling on the body
  (:mod:`pcaif_model.body_dynamics`); α_m, iterations and α_hᵐ (the motor network's posterior
  towards the corrected commands) from a grid.

Every gain and k is chosen on the *training* letters (mean distance to the training
trajectories); the errors reported: mean pen distance to the kinematic writing, to the visual
prediction and to the test letters, and the visual network's recognition of what was written
(accuracy of its belief after the last step, shipped calibration). The quick size runs one cell
(10 ms, kp 100) with the full run's chosen gains as one-point grids.

Each cell also has real-time rows (``realtime``): the same writing with every command reaching the
body 3 or 5 ms into its step, the graph's latency in real time
(:mod:`pcaif_apps.experiments.dynamics_realtime`).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from pcaif_apps.experiments.context import Context
from pcaif_apps.experiments.distance import mean_distance
from pcaif_apps.experiments.dynamics_realtime import realtime_rows
from pcaif_apps.experiments.figures import figure, save_figure
from pcaif_apps.experiments.paths import ALPHABET_MOTOR_FILE, ALPHABET_VISUAL_FILE
from pcaif_model.arm import Arm, ArmConfig
from pcaif_model.babbling import BabblingConfig
from pcaif_model.body import Body, KinematicBody
from pcaif_model.body_dynamics import DynamicsConfig, DynamicsForwardModel
from pcaif_model.controller import ActiveInferenceController, ControllerConfig
from pcaif_model.dynamics_file import learn_body_dynamics
from pcaif_model.episode import ArmSimulator, EpisodeRunner, PCRNNUnit
from pcaif_model.models import ModelFile, calibration_of, load_model
from pcaif_model.mujoco_body import MujocoBody, MujocoBodyConfig
from pcaif_model.recognition import recognize
from pcaif_model.sensing import (
    SensingConfig,
    SensorConfig,
    SensoryChannel,
    SensorySource,
)

STEP_PERIODS = (0.01, 0.02, 0.05)
KPS = (20.0, 100.0, 500.0)
EARLY_K = tuple(range(9))
MEASURED_ALPHA = (1 / 240, 1 / 60, 1 / 24, 1 / 12, 1 / 6, 1 / 3, 2 / 3, 4 / 3, 8 / 3)
ALPHA_M_GRID = (0.001, 0.003, 0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0, 300.0)
DYNAMICS_GRID = [(a, 10, ahm) for a in ALPHA_M_GRID for ahm in (0.0, 0.1)]  # (α_m, iterations, α_hᵐ)
# the quick size: the full run's choices at 10 ms, kp 100 (docs/figures/dynamics.json)
QUICK_GRIDS: dict[str, Any] = {"early": (5,), "measured": (2 / 3,), "dynamics": [(10.0, 10, 0.0)]}
FULL_BABBLING = DynamicsConfig(babbling=BabblingConfig(steps=2000, batch=8, seed=0))
QUICK_BABBLING = DynamicsConfig(babbling=BabblingConfig(steps=1500, batch=8, seed=0))
GOAL_KINEMATIC = 0.15  # corrected writing within this of the kinematic writing (10 ms, kp 100)
GOAL_RECOGNITION = 0.95
METHODS = ("kinematic", "open_loop", "early", "measured", "dynamics")


class LetterWriter:
    """Writes letters (``labels``, default every letter once) with one body through the step
    protocol (the in-process runner), one step period ``dt`` of the body per step."""

    def __init__(self, visual: ModelFile, motor: ModelFile, arm: Arm, dt: float,
                 labels: np.ndarray | None = None) -> None:
        self.visual, self.motor, self.arm, self.dt = visual, motor, arm, dt
        self.labels = np.arange(len(motor.letters)) if labels is None else np.asarray(labels, dtype=int)

    def run(self, body: Body, alpha_m: float = 0.0, iterations: int = 1, alpha_h_m: float = 0.0,
            dynamics: DynamicsForwardModel | None = None, measured: bool = False) -> dict[str, np.ndarray]:
        sensing = SensoryChannel(self.arm, SensingConfig(SensorySource.MEASURED, False, 0), SensorConfig()) \
            if measured else None
        model = dynamics if dynamics is not None else sensing.forward_model if sensing is not None else self.arm
        runner = EpisodeRunner(PCRNNUnit(self.visual.model), PCRNNUnit(self.motor.model, alpha_h=alpha_h_m),
                               ActiveInferenceController(model, ControllerConfig(alpha_m=alpha_m, iterations=iterations)),
                               plant=ArmSimulator(self.arm, body=body, step_period=self.dt), sensing=sensing,
                               dynamics=dynamics)
        tr = runner.run(self.visual.model.one_hot(self.labels), self.motor.model.one_hot(self.labels), 60)
        return {"pen": tr["pen"], "o_v": tr["o_v"], "m": tr["m"]}

    def early(self, body: Body, m: np.ndarray, k: int) -> np.ndarray:
        """The free-running commands m (B, T, J) sent k steps early (the last held)."""
        plant = ArmSimulator(self.arm, body=body, step_period=self.dt)
        plant.begin(list(self.labels), m.shape[1])
        idx = np.minimum(np.arange(m.shape[1]) + k, m.shape[1] - 1)
        return np.stack([plant.execute(m[:, i])[1] for i in idx], axis=1)


def _train(pen: np.ndarray, labels: np.ndarray, split: Any) -> float:
    return float(mean_distance(pen, labels, split, which="train")["mean"]) if np.isfinite(pen).all() else float("inf")


def _scores(pen: np.ndarray, ref: dict[str, np.ndarray], labels: np.ndarray, split: Any, visual: ModelFile
            ) -> dict[str, Any]:
    if not np.isfinite(pen).all():
        return {"kinematic": float("inf"), "visual": float("inf"), "test": float("inf"), "train": float("inf"),
                "recognition": 0.0}
    beliefs = recognize(visual.model, pen, calibration_of(visual))
    return {"kinematic": float(np.linalg.norm(pen - ref["pen"], axis=-1).mean()),
            "visual": float(np.linalg.norm(pen - ref["o_v"], axis=-1).mean()),
            "test": mean_distance(pen, labels, split)["mean"], "train": mean_distance(pen, labels, split, which="train")["mean"],
            "recognition": float(np.mean(beliefs[:, -1].argmax(-1) == labels))}


def _cell(ctx: Context, w: LetterWriter, split: Any, dt: float, kp: float, ref: dict[str, np.ndarray]
          ) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """One step period and stiffness: every method's scores, choices, the babbling; the pens."""
    grids: dict[str, Any] = QUICK_GRIDS if ctx.quick else {"early": EARLY_K, "measured": MEASURED_ALPHA, "dynamics": DYNAMICS_GRID}
    cfg = MujocoBodyConfig(kp=kp)
    body = MujocoBody(w.arm, cfg)
    pens: dict[str, np.ndarray] = {"open_loop": w.run(body)["pen"]}
    tried: dict[str, list[tuple[Any, np.ndarray]]] = {
        "early": [(k, w.early(body, ref["m"], k)) for k in grids["early"]],
        "measured": [(a, w.run(body, alpha_m=a, measured=True)["pen"]) for a in grids["measured"]]}
    t0 = time.perf_counter()
    learned = learn_body_dynamics(w.arm, cfg, dt, config=ctx.size(QUICK_BABBLING, FULL_BABBLING))
    info = {**learned.info, "seconds": time.perf_counter() - t0}
    fm = DynamicsForwardModel(w.arm, learned.dynamics)
    tried["dynamics"] = [(g, w.run(body, alpha_m=g[0], iterations=g[1], alpha_h_m=g[2], dynamics=fm)["pen"])
                         for g in grids["dynamics"]]
    out: dict[str, Any] = {"open_loop": _scores(pens["open_loop"], ref, w.labels, split, w.visual)}
    choices: dict[str, Any] = {}
    for name, rows in tried.items():
        scored = [(setting, _train(pen, w.labels, split), pen) for setting, pen in rows]
        best = min(scored, key=lambda r: r[1])
        out[name], pens[name] = _scores(best[2], ref, w.labels, split, w.visual), best[2]
        choices[name] = {"chosen": best[0], "grid": [{"setting": r[0], "train": r[1],
                                                      "kinematic": float(np.linalg.norm(r[2] - ref["pen"], axis=-1).mean())}
                                                     for r in scored]}
    out["clamped"] = body.clamped
    realtime = realtime_rows(ctx, w, split, dt, kp, ref, grids["dynamics"], ctx.size(QUICK_BABBLING, FULL_BABBLING),
                             _scores, _train)
    ctx.log(f"dynamics: {dt * 1000:.0f} ms, kp {kp:g}: " + ", ".join(
        f"{m} {out[m]['kinematic']:.3f}" for m in METHODS[1:]) + f" (recognition {out['dynamics']['recognition']:.2f})")
    return {"scores": out, "choices": choices, "babbling": info, "kv": cfg.damping, "realtime": realtime}, pens


def run(ctx: Context) -> dict[str, Any]:
    started = time.perf_counter()
    visual = load_model(ctx.visual or ALPHABET_VISUAL_FILE, kind="visual")
    motor = load_model(ctx.motor or ALPHABET_MOTOR_FILE, kind="motor")
    if visual.letters != motor.letters:
        raise ValueError(f"visual letters {visual.letters} differ from motor letters {motor.letters}")
    split = ctx.split(visual.letters)
    arm = Arm(motor.arm or ArmConfig())
    periods, kps = ctx.size((0.01,), STEP_PERIODS), ctx.size((100.0,), KPS)
    cells: dict[str, dict[str, Any]] = {}
    examples: dict[str, np.ndarray] = {}
    for dt in periods:
        w = LetterWriter(visual, motor, arm, dt)
        ref = w.run(KinematicBody(arm))
        kin = _scores(ref["pen"], ref, w.labels, split, visual)
        for kp in kps:
            cell, pens = _cell(ctx, w, split, dt, kp, ref)
            cell["scores"]["kinematic"] = kin
            cells[f"{dt * 1000:g} ms, kp {kp:g}"] = {"step_period": dt, "kp": kp, **cell}
            if dt == 0.01 and kp == 100.0:
                examples = {"kinematic": ref["pen"], **pens}
    head = cells["10 ms, kp 100"]["scores"]
    claims = {"dynamics_within_goal_of_kinematic": head["dynamics"]["kinematic"] <= GOAL_KINEMATIC,
              "recognition_at_least_goal": head["dynamics"]["recognition"] >= GOAL_RECOGNITION,
              "dynamics_beats_early": head["dynamics"]["kinematic"] < head["early"]["kinematic"],
              "dynamics_beats_measured": head["dynamics"]["kinematic"] < head["measured"]["kinematic"],
              "open_loop_at_least_half": head["open_loop"]["kinematic"] >= 0.5}
    rt = cells["10 ms, kp 100"]["realtime"]["3 ms"]  # the graph's p50 latency in real time
    claims.update({"realtime_dynamics_within_goal_of_kinematic": rt["dynamics"]["kinematic"] <= GOAL_KINEMATIC,
                   "realtime_recognition_at_least_goal": rt["dynamics"]["recognition"] >= GOAL_RECOGNITION,
                   "realtime_dynamics_beats_realtime_open_loop": rt["dynamics"]["kinematic"] < rt["open_loop"]["kinematic"]})
    figures = _figure(ctx, cells, periods, kps, examples, visual.letters)
    numbers = {"cells": cells, "claims": claims, "goals": {"kinematic": GOAL_KINEMATIC, "recognition": GOAL_RECOGNITION},
               "methods": list(METHODS), "step_periods": list(periods), "kps": list(kps),
               "selection": "every gain and k minimises the mean distance to the training letters",
               "body": {"links_m": [v * MujocoBodyConfig().unit for v in arm.config.link_lengths],
                        "masses_kg": list(MujocoBodyConfig().link_masses), "timestep": MujocoBodyConfig().timestep,
                        "integrator": MujocoBodyConfig().integrator, "kv": "2·sqrt(0.1·kp)"}}
    prov = {"visual": str(ctx.visual or ALPHABET_VISUAL_FILE), "motor": str(ctx.motor or ALPHABET_MOTOR_FILE),
            "letters": list(visual.letters)}
    ctx.write_result("dynamics", {"numbers": numbers, "figures": figures, "models": prov}, started)
    return numbers


def _figure(ctx: Context, cells: dict[str, Any], periods: tuple[float, ...], kps: tuple[float, ...],
            examples: dict[str, np.ndarray], letters: tuple[str, ...]) -> list[str]:
    fig, axes = figure(len(kps) + 1, 1, size=3.2)
    styles = {"open_loop": "ko-", "early": "s--", "measured": "^--", "dynamics": "o-"}
    for c, kp in enumerate(kps):
        ax = axes[0, c]
        for method, style in styles.items():
            vals = [cells[f"{dt * 1000:g} ms, kp {kp:g}"]["scores"][method]["kinematic"] for dt in periods]
            ax.plot([dt * 1000 for dt in periods], vals, style, ms=4, label=method.replace("_", " "))
        for method, style in (("open_loop", "kx:"), ("dynamics", "x:")):  # real time: commands 3 ms late
            vals = [cells[f"{dt * 1000:g} ms, kp {kp:g}"]["realtime"].get("3 ms", {}).get(method, {}).get(
                "kinematic", np.nan) for dt in periods]
            ax.plot([dt * 1000 for dt in periods], vals, style, ms=5, label=f"{method.replace('_', ' ')}, real time")
        ax.axhline(GOAL_KINEMATIC, color="grey", lw=0.8, ls=":")
        ax.set_yscale("log")
        ax.set_title(f"MuJoCo arm, kp {kp:g}", fontsize=9)
        ax.set_xlabel("step period (ms)")
        ax.set_ylabel("distance to the kinematic writing")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6)
    ax = axes[0, -1]
    shown = [i for i, c in enumerate(letters) if c in "abcdeg"][:6]
    for n, i in enumerate(shown):
        off = np.array([7.0 * (n % 3), -7.0 * (n // 3)])
        for name, style in (("kinematic", "k-"), ("open_loop", "r:"), ("dynamics", "b--")):
            if name in examples:
                pts = examples[name][i] + off
                ax.plot(pts[:, 0], pts[:, 1], style, lw=1, label=name.replace("_", " ") if n == 0 else None)
    ax.set_aspect("equal")
    ax.set_title("10 ms, kp 100: kinematic, open loop, corrected", fontsize=9)
    ax.legend(fontsize=6)
    return [save_figure(fig, ctx.path("fig_dynamics.png"))]
