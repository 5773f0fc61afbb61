"""``pcaif babble-body``: learn the MuJoCo arm's dynamics by motor babbling on it and save them
for the controller node (``aif_controller``'s ``forward_model:=dynamics``,
``forward_model_file:=FILE``). The body is the arm node's: the motor model's arm, an MJCF file or
the generated model, servo gains kp / kv, the physics step; the model is learned over one step
period, with each command arriving ``--latency`` s into its step (0 for lockstep; the graph's
tick-to-command latency in real time, docs/graph.md). The babbling is the one ``pcaif write-body``
and ``pcaif experiment dynamics`` use (:func:`pcaif_model.dynamics_file.learn_body_dynamics`,
their 2000 steps × 8 streams, seed 0). ``--latency-aware`` adds the model for a command arriving at
any whole number of physics steps into its step, from the body's effort
(:mod:`pcaif_model.latency_dynamics`; the controller's ``latency_compensation`` in real time)."""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from dataclasses import replace

from pcaif_apps.experiments.dynamics import FULL_BABBLING
from pcaif_apps.experiments.paths import ALPHABET_MOTOR_FILE
from pcaif_model.arm import Arm, ArmConfig
from pcaif_model.dynamics_file import learn_body_dynamics, save_dynamics
from pcaif_model.models import load_model
from pcaif_model.mujoco_body import MujocoBodyConfig
from pcaif_ros.argtypes import finite_float

__all__ = ["register_commands"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    d = MujocoBodyConfig()
    b = FULL_BABBLING.babbling
    p.add_argument("--out", required=True, help="body dynamics file to write (.npz)")
    p.add_argument("--motor", default=str(ALPHABET_MOTOR_FILE), help="motor model whose arm is babbled with "
                   "(default: the shipped 20-letter model)")
    p.add_argument("--mjcf", default="", help="a user's MJCF file (named hinge joints, a 'pen' site; default: "
                   "generated from the arm's links)")
    p.add_argument("--kp", type=finite_float, default=d.kp, help=f"servo stiffness (N·m/rad; default {d.kp:g})")
    p.add_argument("--kv", type=finite_float, default=d.kv, help="servo damping (N·m·s/rad; 0: 2·√(0.1·kp))")
    p.add_argument("--physics-step", type=finite_float, default=d.timestep, help=f"physics step (s; default {d.timestep:g})")
    p.add_argument("--step-period", type=finite_float, default=0.01, help="the step period the model predicts over "
                   "(s; default 0.01)")
    p.add_argument("--latency", type=finite_float, default=0.0, help="each command arrives this long into its step "
                   "(s, whole physics steps; 0: lockstep; real time at 10 ms: 0.003, the graph's p50)")
    p.add_argument("--latency-aware", action="store_true", help="also learn the model for every latency, from the "
                   "joints' effort (the controller's latency_compensation in real time; babbles twice as long)")
    p.add_argument("--steps", type=int, default=b.steps, help=f"babbling steps per stream (default {b.steps})")
    p.add_argument("--batch", type=int, default=b.batch, help=f"babbling streams (default {b.batch}; half fit, half "
                   "measure)")
    p.add_argument("--seed", type=int, default=b.seed, help=f"seed of the babbling commands (default {b.seed})")


def run(args: argparse.Namespace) -> int:
    started = time.perf_counter()
    motor = load_model(args.motor, kind="motor")
    arm = Arm(motor.arm or ArmConfig())
    body = MujocoBodyConfig(kp=args.kp, kv=args.kv, timestep=args.physics_step, mjcf=args.mjcf)
    body.steps_per(args.step_period)  # a whole number of physics steps, or a clear error
    if not 0 <= args.latency < args.step_period:
        raise ValueError(f"--latency must be ≥ 0 and below the step period {args.step_period} s, got {args.latency}")
    config = replace(FULL_BABBLING, babbling=replace(FULL_BABBLING.babbling, steps=args.steps, batch=args.batch,
                                                     seed=args.seed))
    print(f"babble-body: {args.batch} streams × {args.steps} steps on the MuJoCo arm (kp {args.kp:g}, "
          f"{args.step_period * 1000:g} ms a step, commands {args.latency * 1000:g} ms late) ...", flush=True)
    learned = learn_body_dynamics(arm, body, args.step_period, args.latency, config, latency_aware=args.latency_aware)
    learned.info["wall_seconds"] = time.perf_counter() - started
    learned.info["motor"] = str(args.motor)
    path = save_dynamics(args.out, learned)
    i = learned.info
    print(f"babble-body: held-out θ error {i['held_out_rms_theta']:.2e} rad, pen {i['held_out_pen_error']:.4f} "
          f"(the pen moves {i['held_out_pen_step']:.3f} a step)"
          + (f"; every latency ({i['latency_models']} models): θ {i['latency_held_out_rms_theta']:.2e} rad, pen "
             f"{i['latency_held_out_pen_error']:.4f}" if args.latency_aware else "") + f"; wrote {path}")
    return 0


def register_commands(register: Callable[..., None]) -> None:
    register("babble-body", "learn the MuJoCo arm's dynamics by motor babbling and save them for the controller "
             "(aif_controller forward_model:=dynamics)", add_arguments, run)
