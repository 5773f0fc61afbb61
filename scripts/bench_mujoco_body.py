#!/usr/bin/env python3
"""The MuJoCo body beside the kinematic body, in the same run: the open-loop table of the issue
(the shipped 20-letter motor network's free-running joint angles as position set-points: mean pen
distance per step from what the kinematic arm writes, canvas units, per step period and kp) and
the speed of both bodies (physics steps/s of the MuJoCo arm; protocol steps/s of each body).

    .venv/bin/python scripts/bench_mujoco_body.py [--kps 5,20,100,500] [--periods 0.01,0.05] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from pcaif_apps.experiments.paths import ALPHABET_MOTOR_FILE
from pcaif_apps.experiments.runner import free_causes_run
from pcaif_model.arm import Arm, ArmConfig
from pcaif_model.body import Body, KinematicBody
from pcaif_model.models import load_model
from pcaif_model.mujoco_body import MujocoBody, MujocoBodyConfig


def drive(body: Body, theta: np.ndarray, dt: float) -> tuple[np.ndarray, float]:
    """The pen (B, T, 2) after each set-point of theta (B, T, J), and the seconds it took."""
    body.reset(theta.shape[0])
    t0 = time.perf_counter()
    pens = []
    for t in range(theta.shape[1]):
        body.command(theta[:, t])
        pens.append(body.advance(dt).pen)
    return np.stack(pens, axis=1), time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kps", default="5,20,100,500")
    ap.add_argument("--periods", default="0.01,0.05")
    ap.add_argument("--motor", default=str(ALPHABET_MOTOR_FILE))
    ap.add_argument("--json", help="write the numbers here")
    args = ap.parse_args()
    kps = [float(v) for v in args.kps.split(",")]
    periods = [float(v) for v in args.periods.split(",")]
    motor = load_model(args.motor, kind="motor")
    arm = Arm(motor.arm or ArmConfig())
    m = free_causes_run(motor.model, motor.model.one_hot(np.arange(len(motor.letters))), 60)
    theta = arm.joint_map.to_theta(m)
    kin, kin_s = drive(KinematicBody(arm), theta, periods[0])
    steps = theta.shape[0] * theta.shape[1]
    out: dict = {"letters": list(motor.letters), "kinematic_steps_per_s": steps / kin_s, "table": {}, "speed": {}}
    print(f"kinematic body: {steps / kin_s:,.0f} protocol steps/s (batch {theta.shape[0]})")
    print("step period | " + " | ".join(f"kp {kp:g}" for kp in kps))
    for dt in periods:
        row = []
        for kp in kps:
            body = MujocoBody(arm, MujocoBodyConfig(kp=kp))
            pen, secs = drive(body, theta, dt)
            row.append(float(np.linalg.norm(pen - kin, axis=-1).mean()))
            physics = steps * round(dt / body.config.timestep)
            out["speed"][f"{dt:g} s, kp {kp:g}"] = {"physics_steps_per_s": physics / secs,
                                                     "protocol_steps_per_s": steps / secs}
        out["table"][f"{dt:g}"] = dict(zip([f"{kp:g}" for kp in kps], row))
        print(f"{dt * 1000:g} ms | " + " | ".join(f"{v:.2f}" for v in row))
    rates = [v["physics_steps_per_s"] for v in out["speed"].values()]
    print(f"MuJoCo body: {min(rates):,.0f}–{max(rates):,.0f} physics steps/s "
          f"(1 ms each); kinematic / MuJoCo protocol steps at {periods[0] * 1000:g} ms: "
          f"{out['kinematic_steps_per_s'] / out['speed'][f'{periods[0]:g} s, kp {kps[0]:g}']['protocol_steps_per_s']:.1f}×")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
