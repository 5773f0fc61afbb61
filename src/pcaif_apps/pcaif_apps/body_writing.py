"""``pcaif write-body``: the shipped 20-letter models write letters through the MuJoCo arm, in
lockstep in this process, three ways side by side: the kinematic arm (what the architecture
writes without a body), the MuJoCo arm open loop (the motor network's commands as position
set-points) and the MuJoCo arm with the active-inference correction through a model of its
dynamics learned by motor babbling on it first (:mod:`pcaif_model.body_dynamics`). Writes
``write_body.png`` and ``write_body.json`` (the distances to the kinematic writing and the visual
network's recognition of what each arm wrote). Needs no data set; the gains default to the ones
``pcaif experiment dynamics`` chose on the training letters at 10 ms and kp 100."""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from pcaif_apps.experiments.dynamics import FULL_BABBLING, QUICK_GRIDS, LetterWriter
from pcaif_apps.experiments.figures import figure, save_figure
from pcaif_apps.experiments.paths import ALPHABET_MOTOR_FILE, ALPHABET_VISUAL_FILE
from pcaif_model.arm import Arm, ArmConfig
from pcaif_model.body import KinematicBody
from pcaif_model.body_dynamics import DynamicsForwardModel
from pcaif_model.dynamics_file import learn_body_dynamics
from pcaif_model.jsonio import write_json
from pcaif_model.models import calibration_of, load_model
from pcaif_model.mujoco_body import MujocoBody, MujocoBodyConfig
from pcaif_model.recognition import recognize

__all__ = ["register_commands"]

ALPHA_M, ITERATIONS, ALPHA_H_M = QUICK_GRIDS["dynamics"][0]


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--letters", default="a,b,c,d,e,g", help="comma-separated letters of the models (default a,b,c,d,e,g)")
    p.add_argument("--kp", type=float, default=100.0, help="servo stiffness (N·m/rad); kv = 2·√(0.1·kp)")
    p.add_argument("--step-period", type=float, default=0.01, help="seconds of physics per step (default 0.01)")
    p.add_argument("--alpha-m", type=float, default=ALPHA_M, help=f"the correction's gain (default {ALPHA_M})")
    p.add_argument("--iterations", type=int, default=ITERATIONS, help=f"gradient steps per step (default {ITERATIONS})")
    p.add_argument("--alpha-h-m", type=float, default=ALPHA_H_M, help="motor network's posterior gain towards "
                   f"the corrected command (default {ALPHA_H_M})")
    p.add_argument("--visual", default=str(ALPHABET_VISUAL_FILE), help="visual model file (default: shipped 20 letters)")
    p.add_argument("--motor", default=str(ALPHABET_MOTOR_FILE), help="motor model file (default: shipped 20 letters)")
    p.add_argument("--out", default="write_body", help="output folder (default ./write_body)")


def run(args: argparse.Namespace) -> int:
    started = time.perf_counter()
    visual, motor = load_model(args.visual, kind="visual"), load_model(args.motor, kind="motor")
    if visual.letters != motor.letters:
        raise ValueError(f"visual letters {visual.letters} differ from motor letters {motor.letters}")
    letters = [c.strip() for c in args.letters.split(",")]
    unknown = [c for c in letters if c not in motor.letters]
    if unknown or not letters:
        raise ValueError(f"letters {unknown or letters} are not among the models' {', '.join(motor.letters)}")
    labels = np.array([motor.letters.index(c) for c in letters])
    arm = Arm(motor.arm or ArmConfig())
    config = MujocoBodyConfig(kp=args.kp)  # validates kp
    writer = LetterWriter(visual, motor, arm, args.step_period, labels)
    pens = {"kinematic": writer.run(KinematicBody(arm))["pen"], "open_loop": writer.run(MujocoBody(arm, config))["pen"]}
    print(f"write-body: babbling on the MuJoCo arm (kp {args.kp:g}, {args.step_period * 1000:g} ms a step) ...", flush=True)
    learned = learn_body_dynamics(arm, config, args.step_period, config=FULL_BABBLING)
    model, babbling = DynamicsForwardModel(arm, learned.dynamics), learned.info
    pens["corrected"] = writer.run(MujocoBody(arm, config), alpha_m=args.alpha_m, iterations=args.iterations,
                                   alpha_h_m=args.alpha_h_m, dynamics=model)["pen"]
    result: dict[str, Any] = {"letters": letters, "kp": args.kp, "kv": config.damping, "step_period": args.step_period,
                              "gains": {"alpha_m": args.alpha_m, "iterations": args.iterations, "alpha_h_m": args.alpha_h_m},
                              "babbling": {k: v for k, v in babbling.items() if k != "config"}, "writing": {}}
    for name, pen in pens.items():
        beliefs = recognize(visual.model, pen, calibration_of(visual))
        result["writing"][name] = {
            "distance_to_kinematic": float(np.linalg.norm(pen - pens["kinematic"], axis=-1).mean()),
            "recognised": [motor.letters[i] for i in beliefs[:, -1].argmax(-1)],
            "recognition": float(np.mean(beliefs[:, -1].argmax(-1) == labels))}
        w = result["writing"][name]
        print(f"  {name:9s} distance to the kinematic writing {w['distance_to_kinematic']:.3f}, "
              f"recognised {''.join(w['recognised'])}", flush=True)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    fig, axes = figure(3, 1, size=3.6, aspect=0.9)
    for ax, (name, pen) in zip(axes[0], pens.items()):
        for n, traj in enumerate(pen):
            off = np.array([7.0 * (n % 3), -7.0 * (n // 3)])
            ax.plot(traj[:, 0] + off[0], traj[:, 1] + off[1], lw=1.2)
        ax.set_aspect("equal")
        ax.set_xlabel(f"letters {''.join(letters)}, recognised {''.join(result['writing'][name]['recognised'])}",
                      fontsize=8)
        d = result["writing"][name]["distance_to_kinematic"]
        ax.set_title(f"{name.replace('_', ' ')}" + ("" if name == "kinematic" else f" ({d:.2f} from kinematic)"),
                     fontsize=9)
    save_figure(fig, out / "write_body.png")
    result["wall_seconds"] = time.perf_counter() - started
    write_json(out / "write_body.json", result)
    print(f"write-body: {out / 'write_body.png'}, {out / 'write_body.json'}")
    return 0


def register_commands(register: Callable[..., None]) -> None:
    register("write-body", "the shipped models write letters through the MuJoCo arm: kinematic, open loop and "
             "corrected through the arm's learned dynamics, side by side", add_arguments, run)
