"""The ``pcaif`` command: training, inference and figures (the graph and bag commands live in the
ROS packages and are added here when those are installed)."""

from __future__ import annotations

import argparse
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any

from pcaif_apps import plots
from pcaif_apps.config_options import add_config_options, config_from, config_over
from pcaif_apps.experiments import command as experiment_command
from pcaif_apps.experiments.sweep import SweepError
from pcaif_apps.infer import GradientSettings, arm_writing, run_inference
from pcaif_apps.style_training import StyleTrainingConfig, train_style_visual
from pcaif_apps.training import train_motor, train_visual
from pcaif_model.arm import Arm, ArmConfig
from pcaif_model.babbling import BabblingConfig, babble
from pcaif_model.cause_inference import select_inference_rates
from pcaif_model.data import (
    ALPHABET,
    DataError,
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
from pcaif_model.models import ModelFileError, load_model, save_model
from pcaif_model.recognition import InferMethod, calibrate
from pcaif_model.training_config import (
    ALPHABET_VISUAL,
    MotorTrainingConfig,
    VisualTrainingConfig,
)
from pcaif_ros.argtypes import finite_float, letters_argument

__all__ = ["main", "build_parser", "register", "VISUAL_OPTIONS", "MOTOR_OPTIONS"]

# the options of train-visual and train-motor: config field -> option (default, range, help: the field's)
_COMMON = {"iterations": "--iterations", "n_hidden": "--hidden", "n_factors": "--factors", "tau": "--tau",
           "alpha_h": "--alpha-h", "lr_out": "--lr-out", "lr_rec": "--lr-rec", "halve_every": "--halve-every",
           "schedule": "--schedule", "seed": "--seed"}
VISUAL_OPTIONS = {**_COMMON, "precision": "--precision"}
MOTOR_OPTIONS = {**_COMMON, "alpha_m": "--alpha-m", "threshold": "--threshold", "copies": "--copies",
                 "eval_every": "--eval-every"}

# name -> (add_arguments, run): extra subcommands registered by other packages (graph, bag, experiment)
_EXTRA: dict[str, tuple[str, Callable[[argparse.ArgumentParser], None], Callable[[argparse.Namespace], int]]] = {}


def register(name: str, help: str, add_arguments: Callable[..., Any], run: Callable[..., Any]) -> None:
    """Add a subcommand (used by packages that extend ``pcaif``)."""
    _EXTRA[name] = (help, add_arguments, run)


def _split_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--data", help="Character Trajectories .mat file (UCI mixoutALL_shifted.mat or the labelled half); "
                   "default: $PCAIF_DATA or the project's shared data")
    p.add_argument("--n-train", type=int, default=20, help="training trajectories per letter (20)")
    p.add_argument("--n-test", type=int, default=20, help="test trajectories per letter (20)")
    p.add_argument("--split-seed", type=int, default=None,
                   help="shuffle each letter's samples with this seed (default: file order, as the notebook)")


def _load_split(args: argparse.Namespace, letters: Sequence[str]) -> LetterSplit:
    return letter_split(load_character_trajectories(args.data), letters, args.n_train, args.n_test, args.split_seed)


def visual_recipe(args: argparse.Namespace) -> VisualTrainingConfig:
    """The training recipe: the shipped alphabet model's for the whole alphabet, else the
    notebook's; every option given on the command line overrides it."""
    base = ALPHABET_VISUAL if set(args.letters) == set(ALPHABET) else VisualTrainingConfig()
    return config_over(args, base, VISUAL_OPTIONS)


def cmd_train_visual(args: argparse.Namespace) -> int:
    cfg = visual_recipe(args)
    split = _load_split(args, args.letters)
    if args.style_alpha_c is not None:  # one learned cause vector per training trajectory
        mf, metrics = train_style_visual(split, StyleTrainingConfig(cfg, args.style_alpha_c), progress=not args.quiet)
    else:
        mf, metrics = train_visual(split, cfg, progress=not args.quiet)
    mf.info["command"] = " ".join(["pcaif"] + sys.argv[1:])
    mf.recognition = calibrate(mf.model, split.train, split.train_labels)
    metrics["recognition"] = mf.recognition.info
    save_model(args.out, mf)
    metrics["model"] = str(args.out)
    write_json(args.metrics, metrics)
    print(f"visual model {args.out}: final MSE {metrics['final_mse']:.4f}, "
          f"{metrics['iterations_per_second']:.1f} it/s")
    return 0


def cmd_train_motor(args: argparse.Namespace) -> int:
    visual = load_model(args.visual, kind="visual")
    cfg = config_from(args, MotorTrainingConfig, MOTOR_OPTIONS)
    split = _load_split(args, visual.letters)
    mf, metrics = train_motor(visual, split, cfg, progress=not args.quiet)
    mf.info["command"] = " ".join(["pcaif"] + sys.argv[1:])
    mf.info["visual_model"] = str(args.visual)
    save_model(args.out, mf)
    metrics["model"] = str(args.out)
    write_json(args.metrics, metrics)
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
        split = _load_split(args, visual.letters)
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
    split = _load_split(args, visual.letters)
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


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pcaif", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("train-visual", help="train the visual PC-RNN on letters of the data set")
    p.add_argument("--letters", type=letters_argument, default=("a", "b", "c"), help="letters, e.g. a,b,c, or all")
    p.add_argument("--out", required=True, help="model file to write (.npz)")
    p.add_argument("--metrics", help="metrics JSON to write")
    add_config_options(p, VisualTrainingConfig, VISUAL_OPTIONS,
                       recipe="with --letters all the shipped alphabet model's (training_config.ALPHABET_VISUAL)")
    p.add_argument("--style-alpha-c", type=finite_float, default=None,
                   help="learn one cause vector per training trajectory at this rate (causes that capture style, "
                        "what a continuation needs; default: none, the causes are the one-hot letters)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    _split_args(p)
    p.set_defaults(func=cmd_train_visual)

    p = sub.add_parser("train-motor", help="train the motor PC-RNN through the controller, supervised by a visual model")
    p.add_argument("--visual", required=True, help="trained visual model (.npz)")
    p.add_argument("--out", required=True)
    p.add_argument("--metrics")
    add_config_options(p, MotorTrainingConfig, MOTOR_OPTIONS)
    p.add_argument("--quiet", action="store_true")
    _split_args(p)
    p.set_defaults(func=cmd_train_motor)

    p = sub.add_parser("babble", help="learn a forward model f̂ of the arm by motor babbling (smooth random commands)")
    p.add_argument("--out", required=True, help="forward model file to write (.npz)")
    p.add_argument("--metrics", help="JSON of the babbling curve")
    p.add_argument("--motor", help="motor model whose arm is babbled with (default: the default arm)")
    p.add_argument("--link-lengths", type=finite_float, nargs="+", help="another body: the arm's link lengths")
    p.add_argument("--steps", type=int, default=BabblingConfig.steps, help="babbling steps (one SGD step each)")
    p.add_argument("--batch", type=int, default=BabblingConfig.batch, help="parallel babbling streams")
    p.add_argument("--spread", type=finite_float, default=BabblingConfig.spread, help="std of the commands")
    p.add_argument("--hidden", type=int, default=ForwardModelConfig.n_hidden, help="hidden tanh units")
    p.add_argument("--lr", type=finite_float, default=ForwardModelConfig.lr, help="online SGD step")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=cmd_babble)

    p = sub.add_parser("infer", help="recognise letters by hidden-cause inference (data-set trajectories or what the arm writes)")
    p.add_argument("--visual", required=True)
    p.add_argument("--method", choices=[m.value for m in InferMethod], default=InferMethod.HYPOTHESES.value,
                   help="hypotheses: Bayesian model selection over the letters with the model's learned precisions "
                        "(default); gradient: the paper's gradient descent on the causes from uniform")
    p.add_argument("--source", choices=("data", "arm"), default="data",
                   help="data: the data set's trajectories (--split); arm: what the free-running motor model "
                        "(--motor) writes through the arm, no data set needed")
    p.add_argument("--motor", default=None, help="motor model whose writing is recognised (--source arm)")
    p.add_argument("--letters", type=letters_argument, default=None,
                   help="letters the motor model writes (--source arm; default: all it knows)")
    p.add_argument("--split", choices=("test", "train"), default="test")
    p.add_argument("--presentations", type=int, default=GradientSettings.presentations, help="--method gradient")
    p.add_argument("--alpha-h", type=finite_float, default=GradientSettings.alpha_h, help="--method gradient")
    p.add_argument("--alpha-c", type=finite_float, default=GradientSettings.alpha_c, help="--method gradient")
    p.add_argument("--select-rates", action="store_true",
                   help="--method gradient: choose alpha_h, alpha_c on the training split (grid search) first")
    p.add_argument("--metrics")
    _split_args(p)
    p.set_defaults(func=cmd_infer)

    p = sub.add_parser("calibrate-recognition",
                       help="choose a visual model's recognition settings (alpha_h, precisions, temperature) on the "
                            "training split and store them in the model file")
    p.add_argument("--visual", required=True)
    p.add_argument("--out", help="model file to write (default: replace --visual)")
    p.add_argument("--metrics", help="JSON of the search")
    _split_args(p)
    p.set_defaults(func=cmd_calibrate_recognition)

    p = sub.add_parser("plot", help="figures of the visual prediction, the motor trajectories drawn by the arm, training curves")
    p.add_argument("--visual", required=True)
    p.add_argument("--motor", help="trained motor model: adds what the arm writes")
    p.add_argument("--metrics", nargs="*", default=[], help="training metrics JSON files: adds their curves")
    p.add_argument("--data", help="data file, to draw the test letters")
    p.add_argument("--out", required=True, help="folder for the PNG files")
    p.set_defaults(func=cmd_plot)

    p = sub.add_parser("experiment", help=experiment_command.HELP, description=experiment_command.description())
    experiment_command.add_arguments(p)
    p.set_defaults(func=experiment_command.run)

    for name, (help_, add_arguments, run) in _EXTRA.items():
        p = sub.add_parser(name, help=help_)
        add_arguments(p)
        p.set_defaults(func=run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    _load_extensions()
    args = build_parser().parse_args(argv)
    # Ctrl-C interrupts every command, whatever this process inherited: a command started in the
    # background of a script inherits SIGINT ignored (ros2 launch installs its own handler too)
    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, signal.default_int_handler) if main_thread else None
    try:
        return int(args.func(args) or 0)
    except (DataError, ModelFileError, ValueError, FileExistsError, FileNotFoundError, PermissionError, SweepError) as exc:
        print(f"pcaif {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"pcaif {args.command}: interrupted", file=sys.stderr)
        return 130
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)


def _load_extensions() -> None:
    """Subcommands of other packages, found through the ``pcaif.commands`` entry point group."""
    for ep in entry_points(group="pcaif.commands"):
        try:
            ep.load()(register)
        except ImportError as exc:  # e.g. the graph commands without rclpy
            print(f"pcaif: command group {ep.name!r} unavailable: {exc}", file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
