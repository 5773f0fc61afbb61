"""The ``pcaif`` command: its parser, the error handling every subcommand shares, and the
subcommands other packages register (the graph and bag commands live in the ROS packages and are
added here when those are installed). What the model commands run is
:mod:`pcaif_apps.model_commands`."""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from collections.abc import Callable, Sequence
from importlib.metadata import entry_points
from typing import Any

from pcaif_apps.config_options import add_config_options
from pcaif_apps.experiments import command as experiment_command
from pcaif_apps.experiments.sweep import SweepError
from pcaif_apps.infer import GradientSettings
from pcaif_apps.model_commands import (
    MOTOR_OPTIONS,
    VISUAL_OPTIONS,
    cmd_babble,
    cmd_calibrate_recognition,
    cmd_infer,
    cmd_plot,
    cmd_train_motor,
    cmd_train_visual,
    split_arguments,
    visual_recipe,
)
from pcaif_model.babbling import BabblingConfig
from pcaif_model.data import DataError
from pcaif_model.forward_model import ForwardModelConfig
from pcaif_model.models import ModelFileError
from pcaif_model.recognition import InferMethod
from pcaif_model.training_config import MotorTrainingConfig, VisualTrainingConfig
from pcaif_ros.argtypes import finite_float, letters_argument
from pcaif_ros.lifetime import enable_faulthandler

DESCRIPTION = ("The ``pcaif`` command: training, inference and figures (the graph and bag commands live in the\n"
               "ROS packages and are added here when those are installed).")

__all__ = ["main", "build_parser", "register", "VISUAL_OPTIONS", "MOTOR_OPTIONS", "visual_recipe"]

# name -> (add_arguments, run): extra subcommands registered by other packages (graph, bag, experiment)
_EXTRA: dict[str, tuple[str, Callable[[argparse.ArgumentParser], None], Callable[[argparse.Namespace], int]]] = {}


def register(name: str, help: str, add_arguments: Callable[..., Any], run: Callable[..., Any]) -> None:
    """Add a subcommand (used by packages that extend ``pcaif``)."""
    _EXTRA[name] = (help, add_arguments, run)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pcaif", description=DESCRIPTION)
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
    split_arguments(p)
    p.set_defaults(func=cmd_train_visual)

    p = sub.add_parser("train-motor", help="train the motor PC-RNN through the controller, supervised by a visual model")
    p.add_argument("--visual", required=True, help="trained visual model (.npz)")
    p.add_argument("--out", required=True)
    p.add_argument("--metrics")
    add_config_options(p, MotorTrainingConfig, MOTOR_OPTIONS)
    p.add_argument("--quiet", action="store_true")
    split_arguments(p)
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
    split_arguments(p)
    p.set_defaults(func=cmd_infer)

    p = sub.add_parser("calibrate-recognition",
                       help="choose a visual model's recognition settings (alpha_h, precisions, temperature) on the "
                            "training split and store them in the model file")
    p.add_argument("--visual", required=True)
    p.add_argument("--out", help="model file to write (default: replace --visual)")
    p.add_argument("--metrics", help="JSON of the search")
    split_arguments(p)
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
    enable_faulthandler()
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
