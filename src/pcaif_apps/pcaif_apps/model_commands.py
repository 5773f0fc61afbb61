"""The ``pcaif`` commands on models: ``train-visual``, ``train-motor``, ``babble``, ``infer``,
``calibrate-recognition`` and ``plot`` (what each runs; their options are in
:func:`pcaif_apps.cli.build_parser`)."""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from pcaif_apps import plots
from pcaif_apps.config_options import config_from, config_over
from pcaif_apps.infer import GradientSettings, arm_writing, run_inference
from pcaif_apps.style_training import StyleTrainingConfig, train_style_visual
from pcaif_apps.training import train_motor, train_visual
from pcaif_model.arm import Arm, ArmConfig
from pcaif_model.babbling import BabblingConfig, babble
from pcaif_model.cause_inference import select_inference_rates
from pcaif_model.data import (
    ALPHABET,
    LetterSplit,
    letter_split,
    load_character_trajectories,
)
from pcaif_model.forward_model import (
    ForwardModelConfig,
    ForwardModelFile,
    LearnedForwardModel,
    save_forward_model,
)
from pcaif_model.jsonio import write_json
from pcaif_model.models import ModelFile, load_model, save_model
from pcaif_model.recognition import InferMethod, calibrate
from pcaif_model.training_config import (
    ALPHABET_VISUAL,
    MotorTrainingConfig,
    VisualTrainingConfig,
)

__all__ = ["MOTOR_OPTIONS", "VISUAL_OPTIONS", "cmd_babble", "cmd_calibrate_recognition", "cmd_infer", "cmd_plot",
           "cmd_train_motor", "cmd_train_visual", "load_split", "split_arguments", "visual_recipe"]

# the options of train-visual and train-motor: config field -> option (default, range, help: the field's)
_COMMON = {"iterations": "--iterations", "n_hidden": "--hidden", "n_factors": "--factors", "tau": "--tau",
           "alpha_h": "--alpha-h", "lr_out": "--lr-out", "lr_rec": "--lr-rec", "halve_every": "--halve-every",
           "schedule": "--schedule", "seed": "--seed"}
VISUAL_OPTIONS = {**_COMMON, "precision": "--precision"}
MOTOR_OPTIONS = {**_COMMON, "alpha_m": "--alpha-m", "threshold": "--threshold", "copies": "--copies",
                 "eval_every": "--eval-every"}


def split_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--data", help="Character Trajectories .mat file (UCI mixoutALL_shifted.mat or the labelled half); "
                   "default: $PCAIF_DATA or the project's shared data")
    p.add_argument("--n-train", type=int, default=20, help="training trajectories per letter (20)")
    p.add_argument("--n-test", type=int, default=20, help="test trajectories per letter (20)")
    p.add_argument("--split-seed", type=int, default=None,
                   help="shuffle each letter's samples with this seed (default: file order, as the notebook)")


def load_split(args: argparse.Namespace, letters: Sequence[str]) -> LetterSplit:
    return letter_split(load_character_trajectories(args.data), letters, args.n_train, args.n_test, args.split_seed)


def visual_recipe(args: argparse.Namespace) -> VisualTrainingConfig:
    """The training recipe: the shipped alphabet model's for the whole alphabet, else the
    notebook's; every option given on the command line overrides it."""
    base = ALPHABET_VISUAL if set(args.letters) == set(ALPHABET) else VisualTrainingConfig()
    return config_over(args, base, VISUAL_OPTIONS)


def _save(args: argparse.Namespace, mf: ModelFile, metrics: dict[str, Any]) -> None:
    """The trained model to ``--out`` (with the command that made it), its metrics to ``--metrics``."""
    mf.info["command"] = " ".join(["pcaif"] + sys.argv[1:])
    save_model(args.out, mf)
    metrics["model"] = str(args.out)
    write_json(args.metrics, metrics)


def cmd_train_visual(args: argparse.Namespace) -> int:
    cfg = visual_recipe(args)
    split = load_split(args, args.letters)
    if args.style_alpha_c is not None:  # one learned cause vector per training trajectory
        mf, metrics = train_style_visual(split, StyleTrainingConfig(cfg, args.style_alpha_c), progress=not args.quiet)
    else:
        mf, metrics = train_visual(split, cfg, progress=not args.quiet)
    mf.recognition = calibrate(mf.model, split.train, split.train_labels)
    metrics["recognition"] = mf.recognition.info
    _save(args, mf, metrics)
    print(f"visual model {args.out}: final MSE {metrics['final_mse']:.4f}, "
          f"{metrics['iterations_per_second']:.1f} it/s")
    return 0


def cmd_train_motor(args: argparse.Namespace) -> int:
    visual = load_model(args.visual, kind="visual")
    cfg = config_from(args, MotorTrainingConfig, MOTOR_OPTIONS)
    split = load_split(args, visual.letters)
    mf, metrics = train_motor(visual, split, cfg, progress=not args.quiet)
    mf.info["visual_model"] = str(args.visual)
    _save(args, mf, metrics)
    print(f"motor model {args.out}: tracking {metrics['tracking_distance']:.3f}, test {metrics['test_distance']:.3f} "
          f"(visual prediction to test: {metrics['visual_test_distance']:.3f}), {metrics['iterations_per_second']:.1f} it/s")
    return 0


def cmd_infer(args: argparse.Namespace) -> int:
    visual = load_model(args.visual, kind="visual")
    method = InferMethod(args.method)
    gradient = GradientSettings(args.alpha_h, args.alpha_c, args.presentations)
    if args.select_rates and (method is not InferMethod.GRADIENT or args.source != "data"):
        raise ValueError("--select-rates chooses the rates of --method gradient on the data set's training split")
    selection = None
    if args.source == "arm":
        if not args.motor:
            raise ValueError("--source arm needs --motor MODEL (the motor network whose writing is recognised)")
        motor = load_model(args.motor, kind="motor")
        trajs, labels = arm_writing(visual, motor, args.letters)
        what = f"what the motor model {args.motor} writes through the arm"
    else:
        split = load_split(args, visual.letters)
        trajs, labels = (split.test, split.test_labels) if args.split == "test" else (split.train, split.train_labels)
        what = f"{len(labels)} {args.split} trajectories"
        if args.select_rates:
            selection = select_inference_rates(visual.model, split.train, split.train_labels, args.presentations)
            gradient = GradientSettings(selection["alpha_h"], selection["alpha_c"], args.presentations)
            print(f"rates chosen on the training split: alpha_h={gradient.alpha_h}, alpha_c={gradient.alpha_c}")
    _, res = run_inference(visual, trajs, labels, method, gradient)
    res.update({"source": args.source, "split": args.split if args.source == "data" else None,
                "rate_selection": selection})
    write_json(args.metrics, res)
    early = ", ".join(f"{float(k):.0%}: {v:.3f}" for k, v in res["accuracy_at"].items())
    print(f"recognition ({method.value}) of {what}, letters {''.join(visual.letters)}: "
          f"accuracy {res['accuracy']:.3f} (after {early} of each trajectory)")
    if args.source == "arm":
        for c, r, prob in zip((visual.letters[i] for i in labels), res["recognized"], res["recognized_prob"]):
            print(f"  wrote {c}: recognised {r} (p = {prob:.2f})")
    return 0


def cmd_calibrate_recognition(args: argparse.Namespace) -> int:
    visual = load_model(args.visual, kind="visual")
    split = load_split(args, visual.letters)
    visual.recognition = calibrate(visual.model, split.train, split.train_labels)
    visual.info["recognition_command"] = " ".join(["pcaif"] + sys.argv[1:])
    out = args.out or args.visual
    save_model(out, visual)
    write_json(args.metrics, visual.recognition.info)
    sel = visual.recognition.info["selected"]
    print(f"{out}: recognition alpha_h={sel['alpha_h']}, shrinkage {sel['shrinkage']}, temperature "
          f"{sel['temperature']:.3g}; cross-fitted training accuracy {sel['accuracy']}")
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    written = plots.plot_models(args.visual, args.motor, out, metrics=args.metrics, data=args.data)
    for w in written:
        print(w)
    return 0


def cmd_babble(args: argparse.Namespace) -> int:
    """Learn a forward model f̂ by motor babbling with the arm of a motor model (or the default arm)."""
    arm_cfg = (load_model(args.motor, kind="motor").arm if args.motor else None) or ArmConfig()
    if args.link_lengths:
        arm_cfg = ArmConfig(link_lengths=tuple(args.link_lengths), base=arm_cfg.base,
                            joint_offsets=arm_cfg.joint_offsets, joint_scale=arm_cfg.joint_scale)
    fcfg = ForwardModelConfig(n_joints=arm_cfg.n_joints, n_hidden=args.hidden, lr=args.lr, seed=args.seed)
    bcfg = BabblingConfig(steps=args.steps, batch=args.batch, spread=args.spread, seed=args.seed,
                          eval_every=max(1, args.steps // 20))
    model = LearnedForwardModel(fcfg)
    t0 = time.perf_counter()

    def progress(step: int, err: float) -> None:
        if not args.quiet:
            print(f"babbling step {step}/{bcfg.steps}: held-out error {err:.4f}", file=sys.stderr, flush=True)

    result = babble(model, Arm(arm_cfg), bcfg, progress)
    info = {"command": " ".join(["pcaif"] + sys.argv[1:]) if Path(sys.argv[0]).name == "pcaif" else None,
            "babbling": result["config"], "held_out_error": result["final_error"],
            "seconds": time.perf_counter() - t0}
    save_forward_model(args.out, ForwardModelFile(model=model, arm=arm_cfg, info=info))
    write_json(args.metrics, {"curve": result["curve"], **info, "forward_model": fcfg.to_dict()})
    print(f"forward model: held-out error {result['final_error']:.4f} after {bcfg.steps} steps, written to {args.out}")
    return 0
