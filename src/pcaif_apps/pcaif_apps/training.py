"""Offline training and evaluation, on top of the step protocol of :mod:`pcaif_model.episode`.

- Visual training: the visual PC-RNN with causes clamped to the one-hot label (α_c = 0), the
  data set's trajectories as targets, local rules on the episode schedule.
- Motor training: the visual model runs free (α_h = α_c = 0) and its prediction oᵛ is the only
  supervision; the controller turns it into m*, the motor PC-RNN's target; local rules again.
  No motor targets come from the data, and no gradient is propagated through time.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict
from typing import Any, cast

import numpy as np
from tqdm import tqdm

from pcaif_model.arm import Arm, ArmConfig
from pcaif_model.controller import ActiveInferenceController, ControllerConfig
from pcaif_model.data import LetterSplit
from pcaif_model.episode import EpisodeRunner, PCRNNUnit, ReplayUnit
from pcaif_model.learning import LearningRates, LocalLearner
from pcaif_model.models import ModelFile
from pcaif_model.pcrnn import PCRNN
from pcaif_model.pcrnn_parameters import PCRNNConfig
from pcaif_model.reach import reach_distance
from pcaif_model.training_config import (
    ALPHABET_MOTOR,
    ALPHABET_VISUAL,
    MotorTrainingConfig,
    VisualTrainingConfig,
)

__all__ = [
    "VisualTrainingConfig",
    "MotorTrainingConfig",
    "train_visual",
    "train_motor",
    "predict_visual",
    "free_run_motor",
    "motor_distances",
    "ALPHABET_VISUAL",
    "ALPHABET_MOTOR",
]


def _progress(total: int, desc: str, enabled: bool) -> Any:
    return tqdm(total=total, desc=desc, disable=not enabled, unit="it", mininterval=1.0, dynamic_ncols=True)


def train_visual(
    split: LetterSplit,
    cfg: VisualTrainingConfig = VisualTrainingConfig(),
    progress: bool = True,
    callback: Callable[[int, float], None] | None = None,
) -> tuple[ModelFile, dict[str, Any]]:
    """Train a visual PC-RNN on ``split.train``; returns the model file and metrics."""
    rng = np.random.default_rng(cfg.seed)
    pcfg = PCRNNConfig(n_hidden=cfg.n_hidden, n_causes=len(split.letters), n_out=2, n_factors=cfg.n_factors, tau=cfg.tau)
    # the same initial weights in either precision; the saved model is float64
    model = PCRNN.random(pcfg, rng).astype(np.dtype(cfg.precision))
    rates = LearningRates.uniform(cfg.lr_out, cfg.lr_rec)
    learner = LocalLearner(model, rates, cfg.schedule)  # type: ignore[arg-type]
    unit = PCRNNUnit(model, alpha_h=cfg.alpha_h, alpha_c=0.0, learner=learner)
    causes = model.one_hot(split.train_labels)
    targets = split.train
    # x*ₜ (B, 2), contiguous per step, in the model's precision
    targets_by_step = np.ascontiguousarray(targets.transpose(1, 0, 2), dtype=model.dtype)
    curve: list[tuple[int, float]] = []
    t0 = time.perf_counter()
    with _progress(cfg.iterations, "visual", progress) as bar:
        for it in range(cfg.iterations):
            learner.rates = rates.scaled(out_factor=0.5 ** (it // cfg.halve_every))
            unit.reset(causes)
            sq = 0.0
            for target in targets_by_step:
                unit.predict()
                eps = cast(np.ndarray, unit.correct(target).eps).ravel()  # not None: a target was given
                sq += float(eps @ eps)
            unit.end_episode()
            mse = float(sq) / targets.size
            if not np.isfinite(mse):
                raise FloatingPointError(f"visual training diverged at iteration {it} (MSE {mse})")
            curve.append((it + 1, mse))
            if callback:
                callback(it, mse)
            if it % 50 == 0 or it == cfg.iterations - 1:  # the last shown is the final MSE
                bar.set_postfix(mse=f"{mse:.4f}", refresh=False)
            bar.update(1)
    seconds = time.perf_counter() - t0
    metrics = {
        "final_mse": curve[-1][1],
        "iterations": cfg.iterations,
        "seconds": seconds,
        "iterations_per_second": cfg.iterations / seconds,
        "letters": list(split.letters),
        "batch": int(targets.shape[0]),
        "curve": {"iteration": [c[0] for c in curve], "mse": [c[1] for c in curve]},
        "config": asdict(cfg),
    }
    if model.dtype != np.float64:
        model = model.astype(np.float64)
    mf = ModelFile(model=model, kind="visual", letters=split.letters, preprocessing=split.preprocessing,
                   info={"training": asdict(cfg), "final_mse": metrics["final_mse"]})
    return mf, metrics


def predict_visual(visual: PCRNN, labels: np.ndarray, steps: int) -> np.ndarray:
    """Free-running visual prediction oᵛ (B, T, 2) for class indices ``labels``."""
    unit = PCRNNUnit(visual)
    unit.reset(visual.one_hot(labels))
    out = []
    for _ in range(steps):
        out.append(unit.predict())
        unit.correct(None)
    return np.stack(out, axis=1)


def free_run_motor(motor: PCRNN, labels: np.ndarray, steps: int, arm: Arm) -> tuple[np.ndarray, np.ndarray]:
    """Free-running motor commands m (B, T, J) and what they draw, f(m) (B, T, 2)."""
    unit = PCRNNUnit(motor)
    unit.reset(motor.one_hot(labels))
    ms = []
    for _ in range(steps):
        ms.append(unit.predict())
        unit.correct(None)
    m = np.stack(ms, axis=1)
    return m, arm.forward(m.reshape(-1, m.shape[-1])).reshape(m.shape[0], steps, 2)


def motor_distances(drawn: np.ndarray, o_v: np.ndarray, split: LetterSplit) -> dict[str, Any]:
    """tracking: mean ‖f(m) − oᵛ‖ per letter; test: mean ‖f(m) − test letter‖; visual_test: the
    visual prediction's own distance to the test letters. ``drawn``, ``o_v`` are (p, T, 2),
    one row per letter of ``split``."""
    track = np.linalg.norm(drawn - o_v, axis=-1).mean(axis=1)
    test = np.array([np.linalg.norm(split.test[split.test_labels == i] - drawn[i], axis=-1).mean() for i in range(len(split.letters))])
    vtest = np.array([np.linalg.norm(split.test[split.test_labels == i] - o_v[i], axis=-1).mean() for i in range(len(split.letters))])
    return {
        "tracking_distance": float(track.mean()),
        "test_distance": float(test.mean()) if split.test.size else float("nan"),
        "visual_test_distance": float(vtest.mean()) if split.test.size else float("nan"),
        "per_letter": {
            c: {"tracking_distance": float(track[i]), "test_distance": float(test[i]), "visual_test_distance": float(vtest[i])}
            for i, c in enumerate(split.letters)
        },
    }


def train_motor(
    visual: ModelFile,
    split: LetterSplit,
    cfg: MotorTrainingConfig = MotorTrainingConfig(),
    arm_config: ArmConfig = ArmConfig(),
    progress: bool = True,
) -> tuple[ModelFile, dict[str, Any]]:
    """Train a motor PC-RNN through the controller, supervised only by the visual model."""
    if tuple(split.letters) != tuple(visual.letters):
        raise ValueError(f"the split's letters {split.letters} differ from the visual model's {visual.letters}")
    steps = split.preprocessing.steps
    arm = Arm(arm_config)
    rng = np.random.default_rng(cfg.seed)
    p = len(visual.letters)
    pcfg = PCRNNConfig(n_hidden=cfg.n_hidden, n_causes=p, n_out=arm.n_joints, n_factors=cfg.n_factors, tau=cfg.tau)
    motor = PCRNN.random(pcfg, rng)
    rates = LearningRates.uniform(cfg.lr_out, cfg.lr_rec)
    learner = LocalLearner(motor, rates, cfg.schedule)  # type: ignore[arg-type]
    labels = np.repeat(np.arange(p), cfg.copies)
    # the visual model runs free and does not learn: its prediction is the same every iteration
    o_v_letters = predict_visual(visual.model, np.arange(p), steps)
    runner = EpisodeRunner(
        visual=ReplayUnit(o_v_letters[labels]),
        motor=PCRNNUnit(motor, alpha_h=cfg.alpha_h, learner=learner),
        controller=ActiveInferenceController(arm, ControllerConfig(alpha_m=cfg.alpha_m, threshold=cfg.threshold)),
    )
    causes = motor.one_hot(labels)
    evals: list[dict[str, Any]] = []

    def evaluate(iteration: int) -> dict[str, Any]:
        _, drawn = free_run_motor(motor, np.arange(p), steps, arm)
        d = motor_distances(drawn, o_v_letters, split)
        d["iteration"] = iteration
        evals.append(d)
        return d

    evaluate(0)
    t0 = time.perf_counter()
    train_seconds = 0.0
    with _progress(cfg.iterations, "motor", progress) as bar:
        for it in range(cfg.iterations):
            if cfg.halve_every:
                factor = 0.5 ** (it // cfg.halve_every)
                learner.rates = rates.scaled(out_factor=factor, rec_factor=factor)
            ts = time.perf_counter()
            trace = runner.run(causes, causes, steps, record=False)
            train_seconds += time.perf_counter() - ts
            del trace
            bar.update(1)
            if (it + 1) % cfg.eval_every == 0 or it + 1 == cfg.iterations:
                d = evaluate(it + 1)
                if not np.isfinite(d["tracking_distance"]):
                    raise FloatingPointError(f"motor training diverged at iteration {it + 1}")
                bar.set_postfix(track=f"{d['tracking_distance']:.3f}", test=f"{d['test_distance']:.3f}")
    seconds = time.perf_counter() - t0
    last = evals[-1]
    # how close any writer through this arm could come to oᵛ: the floor of the tracking distance
    floor = reach_distance(arm, o_v_letters.reshape(-1, 2)).reshape(p, steps).mean(axis=1)
    for i, c in enumerate(visual.letters):
        last["per_letter"][c]["tracking_floor"] = float(floor[i])
    metrics = {
        "final_mse": float(np.mean(runner_mse(motor, labels, o_v_letters[labels], steps, arm))),
        "iterations": cfg.iterations,
        "seconds": seconds,
        "iterations_per_second": cfg.iterations / train_seconds,
        "tracking_distance": last["tracking_distance"],
        "tracking_floor": float(floor.mean()),
        "test_distance": last["test_distance"],
        "visual_test_distance": last["visual_test_distance"],
        "per_letter": last["per_letter"],
        "letters": list(visual.letters),
        "batch": int(labels.size),
        "curve": {
            "iteration": [e["iteration"] for e in evals],
            "tracking_distance": [e["tracking_distance"] for e in evals],
            "test_distance": [e["test_distance"] for e in evals],
        },
        "config": asdict(cfg),
    }
    mf = ModelFile(model=motor, kind="motor", letters=visual.letters, preprocessing=visual.preprocessing, arm=arm_config,
                   info={"training": asdict(cfg), "tracking_distance": last["tracking_distance"], "test_distance": last["test_distance"]})
    return mf, metrics


def runner_mse(motor: PCRNN, labels: np.ndarray, o_v: np.ndarray, steps: int, arm: Arm) -> np.ndarray:
    """Mean squared distance, per trajectory, between the free-running motor drawing and oᵛ."""
    _, drawn = free_run_motor(motor, labels, steps, arm)
    return cast(np.ndarray, np.mean((drawn - o_v) ** 2, axis=(1, 2)))
