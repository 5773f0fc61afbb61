"""The paper's experiments, in-process through the core: ``pcaif experiment NAME [--quick] --out DIR``.

Each experiment is a module with a ``run(ctx)`` that writes PNG figures like the paper's and
``NAME.json`` (the numbers behind them, the gains used, the models, the wall time) into
``ctx.out``. ``--quick`` and the full setting share one code path; only sizes differ.
"""

from __future__ import annotations

import importlib
import time
from collections.abc import Callable
from typing import Any

from pcaif_apps.experiments.context import Context

__all__ = ["REGISTRY", "ORDER", "RUNNER_EXPERIMENTS", "run_experiment", "Context"]


def _lazy(module: str, func: str = "run") -> Callable[[Context], dict[str, Any]]:
    def runner(ctx: Context) -> dict[str, Any]:
        result: dict[str, Any] = getattr(importlib.import_module(f"pcaif_apps.experiments.{module}"), func)(ctx)
        return result

    return runner


def _appendix(ctx: Context) -> dict[str, Any]:
    """Figs. 13-16: the example grids, written by the four experiments they belong to."""
    return {name: REGISTRY[name][1](ctx) for name in ("perturbation", "scaling", "rotation", "impairment")}


# name -> (paper figure and description, runner)
REGISTRY: dict[str, tuple[str, Callable[[Context], dict[str, Any]]]] = {
    "heatmaps": ("fig. 2: visual predictions as Gaussian heatmaps", _lazy("heatmaps")),
    "inference": ("fig. 3: hidden-cause inference, accuracy on the test split (3, 4, 8 letters)", _lazy("inference")),
    "sandbox": ("fig. 4: 2-D motor sandbox: control, learning, hidden-state perturbation", _lazy("sandbox")),
    "motor": ("fig. 5: motor trajectories and visual predictions after training", _lazy("motor")),
    "capacity": ("fig. 6: test error vs number of letters: ours, MTRNN n=50/100, RNN+FM", _lazy("capacity")),
    "intermittent": ("fig. 7: intermittent control per threshold", _lazy("intermittent")),
    "perturbation": ("fig. 8 (+13): motor-output noise, with and without control", _lazy("perturbation")),
    "scaling": ("fig. 9 (+14): scaled visual prediction, with and without control", _lazy("transforms", "run_scaling")),
    "rotation": ("fig. 10 (+15): rotated visual prediction, with and without control", _lazy("transforms", "run_rotation")),
    "recognition": ("the whole alphabet: recognition accuracy vs letters and fraction seen, variants, DTW / Euclidean 1-NN",
                    _lazy("recognition")),
    "recognition-splits": ("only the default, the template and DTW on the file-order split and shuffled splits "
                           "(part of recognition: a visual model trained on each)", _lazy("recognition", "run_splits")),
    "recognition-transform": ("recognition with a style cause (size, slant) inferred inside each letter hypothesis: "
                              "template and network hypotheses with and without it", _lazy("recognition_transform")),
    "recognition-styles": ("recognition by one hypothesis per style (every training trajectory's fitted causes, size and "
                           "slant inferred inside) against the default and the template, on the file-order split and "
                           "shuffled splits", _lazy("recognition_styles")),
    "impairment": ("fig. 12 (+16): impaired visual RNN, with and without motor→visual correction", _lazy("impairment")),
    "precision": ("both pathways at once, weighted by learned precisions, vs the paper's fixed gains",
                  _lazy("precision")),
    "body": ("a learned forward model (motor babbling) and a change of body: writing with f̂ vs f, "
             "adaptation after the links change", _lazy("body")),
    "sensing": ("control through the measured pen: writing error vs sensor delay and noise, forward model, "
                "measured pen, measured pen with delay compensation", _lazy("sensing")),
    "dynamics": ("a body with dynamics (MuJoCo): writing error vs step period and servo stiffness, open loop, "
                 "set-points sent early, today's correction on the measured pen, the correction through a learned "
                 "model of the body's dynamics", _lazy("dynamics")),
    "style": ("causes that capture style: a test letter continued from its first half, and recognised, "
              "by a mixture of the styles fitted to each training letter on the network, and other variants, against prototypes and a no-network conditional; "
              "the motor network writing the continuation through the arm", _lazy("style")),
    "appendix": ("figs. 13-16: example grids (runs perturbation, scaling, rotation, impairment)", _appendix),
}
# the experiments whose evaluation episodes go through ``ctx.run`` (in-process, the graph, a bag)
RUNNER_EXPERIMENTS = ("perturbation", "impairment", "precision")
ORDER = ("heatmaps", "inference", "sandbox", "motor", "intermittent", "perturbation", "scaling", "rotation",
         "impairment", "precision", "recognition", "capacity", "body", "sensing", "dynamics", "style")  # `all`: every figure once (the appendix grids come with their experiments)


def run_experiment(name: str, ctx: Context) -> dict[str, Any]:
    if name == "all":
        out = {}
        for n in ORDER:
            t0 = time.perf_counter()
            out[n] = REGISTRY[n][1](ctx)
            ctx.log(f"experiment {n}: done in {time.perf_counter() - t0:.1f} s")
        return out
    if name not in REGISTRY:
        raise ValueError(f"unknown experiment {name!r}; choose from {', '.join(list(REGISTRY) + ['all'])}")
    return REGISTRY[name][1](ctx)
