"""The controller's own parameters (gains, threshold, transformation, weighting and the precision
estimator): declared once with their descriptions, and turned into a
:class:`~pcaif_model.controller.ControllerConfig` at start-up and on every change between episodes."""

from __future__ import annotations

import math
from typing import Any, Mapping, Optional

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


def declare_controller(P: Params) -> Optional[ControllerConfig]:
    """Declare :data:`CONTROLLER_PARAMS` (defaults: the in-process runner's ``ControllerConfig()``);
    the configuration, or None with the reason collected in ``P``."""
    D = ControllerConfig()
    DP = D.precision
    v = {
        "alpha_m": P.float("alpha_m", D.alpha_m, 0.0, 100.0, "α_m: gain of the visual→motor pathway, gradient "
                           "step on ‖f(m) − T(oᵛ)‖² per trajectory (0: no control)", dynamic=True),
        "threshold": P.float("threshold", D.threshold, 0.0, 1e6, "intermittent control: correct only where "
                             "‖e‖²/2 > threshold", dynamic=True),
        "iterations": P.int("iterations", D.iterations, 1, 1000, "gradient steps per time step", dynamic=True),
        "scale": P.float("scale", D.scale, 0.0, 100.0, "s: scaling of the visual prediction about (0, 0)",
                         open_low=True, dynamic=True),
        "rotation": P.float("rotation", D.rotation, -math.pi, math.pi, "θ: rotation of the visual prediction "
                            "about (0, 0) (rad)", dynamic=True),
        "weighting": P.str("weighting", D.weighting.value, "how the two pathways are weighted: 'fixed' (the gains "
                           "as given) or 'precision' (both on, each correction scaled by the trust its learned "
                           "precisions give it)", choices=[w.value for w in Weighting], dynamic=True),
        "precision_tau": P.float("precision_tau", DP.tau, 1.0, 1e6, "τ: memory of the precision estimator in "
                                 "steps (γ = 1 − 1/τ)", dynamic=True),
        "precision_prior_variance": P.float("precision_prior_variance", DP.prior_variance, 0.0, 1e6, "Σ₀: prior "
                                            "variance of every error component of the precision estimator (pen "
                                            "units²)", open_low=True, dynamic=True),
        "precision_prior_weight": P.float("precision_prior_weight", DP.prior_weight, 0.0, 1e6, "ν₀: weight of the "
                                          "precision prior in pseudo-observations", open_low=True, dynamic=True),
    }
    try:
        return controller_config(v)
    except ValueError as exc:
        P.fail("controller", str(exc))
        return None
