"""The controller's own parameters (gains, threshold, transformation, weighting and the precision
estimator; declared in :mod:`aif_controller_node.parameters`) turned into a
:class:`~pcaif_model.controller.ControllerConfig` at start-up and on every change between episodes."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from aif_controller_node.parameters import AIFControllerParameters
from pcaif_model.controller import ControllerConfig
from pcaif_model.precision import PrecisionConfig, Weighting
from pcaif_ros.params import Params

__all__ = ["CONTROLLER_PARAMS", "declare_controller", "controller_config"]

# the parameters that make the ControllerConfig (all may be set between episodes)
CONTROLLER_PARAMS = ("alpha_m", "threshold", "iterations", "scale", "rotation", "weighting", "precision_tau",
                     "precision_prior_variance", "precision_prior_weight")


def controller_config(v: Mapping[str, Any]) -> ControllerConfig:
    """The configuration from the values of :data:`CONTROLLER_PARAMS`; ValueError naming a bad one."""
    precision = PrecisionConfig(tau=float(v["precision_tau"]), prior_variance=float(v["precision_prior_variance"]),
                                prior_weight=float(v["precision_prior_weight"]))
    return ControllerConfig(alpha_m=float(v["alpha_m"]), threshold=float(v["threshold"]),
                            iterations=int(v["iterations"]), scale=float(v["scale"]), rotation=float(v["rotation"]),
                            weighting=Weighting.parse(v["weighting"]), precision=precision)


def declare_controller(P: Params, values: AIFControllerParameters) -> ControllerConfig | None:
    """The configuration of the node's :data:`CONTROLLER_PARAMS`; None with the reason collected
    in ``P``."""
    try:
        return controller_config({n: getattr(values, n) for n in CONTROLLER_PARAMS})
    except ValueError as exc:
        P.fail("controller", str(exc))
        return None
