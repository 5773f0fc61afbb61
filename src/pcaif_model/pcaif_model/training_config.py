"""The recipes of offline training: :class:`VisualTrainingConfig` and :class:`MotorTrainingConfig`
(the authors' notebook by default) and the recipes of the shipped 20-letter models. The training
loops that use them are the application's (:mod:`pcaif_apps.training`); the motor node learns
online with the same rates."""

from __future__ import annotations

from dataclasses import dataclass

from pcaif_model.controller import NOTEBOOK_ALPHA_M, ControllerConfig
from pcaif_model.learning import LearningRates
from pcaif_model.parameters import parameter
from pcaif_model.pcrnn_parameters import PCRNNConfig
from pcaif_model.validation import check_positive_int

__all__ = ["VisualTrainingConfig", "MotorTrainingConfig", "PRECISIONS", "SCHEDULES", "ALPHABET_VISUAL",
           "ALPHABET_MOTOR"]

PRECISIONS = ("float64", "float32")  # float32: PyTorch's default, the notebook's precision
SCHEDULES = ("episode", "online")  # learning once per episode (batch), or after every step
BIG = 1_000_000_000
SEED_MAX = 2**31 - 1


@dataclass(frozen=True)
class VisualTrainingConfig:
    """Defaults: the authors' notebook (n = 100, 2,000 iterations, λ_out halved every 1,000,
    float32 as PyTorch computes by default). ``precision``: the float type training computes in;
    float32 is about twice as fast and reaches the same error to about 1e-4 (float64 reproduces
    the shipped models and the experiments' documented numbers); the result is saved as float64."""

    iterations: int = parameter(2000, "training iterations (passes over the training letters)", lo=1, hi=BIG)
    n_hidden: int = parameter(100, "n, hidden state size", lo=1, hi=100_000)
    n_factors: int = parameter(0, "d, factor size (0: n/2)", lo=0, hi=100_000)
    tau: float = parameter(7.0, "τ, time constant of the hidden state", lo=1.0, hi=1e6)
    alpha_h: float = parameter(0.001, "α_h while training", lo=0.0, hi=10.0)
    lr_out: float = parameter(0.1, "λ_out, learning rate of W_out", lo=0.0, hi=100.0)
    lr_rec: float = parameter(3.0, "λ_r, learning rate of W_p, W_f, W_c", lo=0.0, hi=1e6)
    halve_every: int = parameter(1000, "halve λ_out every N iterations", lo=1, hi=BIG)
    seed: int = parameter(0, "seed of the initial weights", lo=0, hi=SEED_MAX)
    schedule: str = parameter("episode", "learning schedule: episode (once per pass) or online (every step)",
                              choices=SCHEDULES)
    precision: str = parameter("float32", "the float type training computes in (float64 reproduces the shipped "
                               "models; the result is saved as float64)", choices=PRECISIONS)

    def __post_init__(self) -> None:
        check_positive_int("iterations", self.iterations)
        check_positive_int("halve_every", self.halve_every)
        if self.precision not in PRECISIONS:
            raise ValueError(f"precision must be one of {', '.join(PRECISIONS)}, got {self.precision!r}")
        LearningRates.uniform(self.lr_out, self.lr_rec)  # validates the rates
        PCRNNConfig(n_hidden=self.n_hidden, n_factors=self.n_factors, tau=self.tau)


@dataclass(frozen=True)
class MotorTrainingConfig:
    """Defaults: the notebook (α_hᵐ = 1e-4, λ_out = 0.3, λ_r = 100, α_m = 5/(2·60) per trajectory,
    10,000 iterations). ``copies`` rows per letter: the visual prediction is the same for every
    copy, so one copy gives the same mean update as the notebook's 20, at a twentieth of the cost."""

    iterations: int = parameter(10000, "training iterations", lo=1, hi=BIG)
    n_hidden: int = parameter(100, "n, hidden state size", lo=1, hi=100_000)
    n_factors: int = parameter(0, "d, factor size (0: n/2)", lo=0, hi=100_000)
    tau: float = parameter(7.0, "τ, time constant of the hidden state", lo=1.0, hi=1e6)
    alpha_h: float = parameter(1e-4, "α_h: posterior gain of the hidden state towards m*", lo=0.0, hi=10.0)
    alpha_m: float = parameter(NOTEBOOK_ALPHA_M, "α_m per trajectory (notebook: 5/(2·60))", lo=0.0, hi=100.0)
    threshold: float = parameter(0.0, "intermittent-control threshold on ‖e‖²/2", lo=0.0, hi=1e6)
    lr_out: float = parameter(0.3, "λ_out, learning rate of W_out", lo=0.0, hi=100.0)
    lr_rec: float = parameter(100.0, "λ_r, learning rate of W_p, W_f, W_c", lo=0.0, hi=1e6)
    seed: int = parameter(0, "seed of the initial weights", lo=0, hi=SEED_MAX)
    copies: int = parameter(1, "rows per letter in the batch (the notebook: 20)", lo=1, hi=100_000)
    eval_every: int = parameter(500, "evaluate the writing every N iterations", lo=1, hi=BIG)
    schedule: str = parameter("episode", "learning schedule: episode (once per pass) or online (every step)",
                              choices=SCHEDULES)
    halve_every: int = parameter(0, "halve λ_out and λ_r every N iterations (0: constant rates, the notebook's)",
                                 lo=0, hi=BIG)

    def __post_init__(self) -> None:
        check_positive_int("iterations", self.iterations)
        check_positive_int("copies", self.copies)
        if int(self.halve_every) != self.halve_every or self.halve_every < 0:
            raise ValueError(f"halve_every must be an integer ≥ 0, got {self.halve_every}")
        check_positive_int("eval_every", self.eval_every)
        LearningRates.uniform(self.lr_out, self.lr_rec)
        ControllerConfig(alpha_m=self.alpha_m, threshold=self.threshold)
        PCRNNConfig(n_hidden=self.n_hidden, n_factors=self.n_factors, tau=self.tau, n_out=3)


# The recipes of the shipped 20-letter models (models/visual_all.npz, models/motor_all.npz), chosen
# on the training split; docs/recognition.md records the search. The motor recipe's recurrent rate
# is 250 times the notebook's: the recurrent rules learn from ε' = α_h·(1 − tanh² h) ⊙ W_out ε, and
# with α_h = 1e-4 and ε = 2·α_m·Jᵀe that signal is so small that, at the notebook's λ_r, the hidden
# dynamics barely change and W_out alone cannot fit 20 letters. λ_out is a third of the notebook's.
ALPHABET_VISUAL = VisualTrainingConfig(iterations=4000, n_hidden=200, halve_every=1000, seed=0)
ALPHABET_MOTOR = MotorTrainingConfig(iterations=20000, n_hidden=200, alpha_m=1.0 / 60.0, lr_out=0.1, lr_rec=25000.0, halve_every=5000,
                                     eval_every=1000, seed=0)
