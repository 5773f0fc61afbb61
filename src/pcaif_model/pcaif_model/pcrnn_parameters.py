"""The sizes (:class:`PCRNNConfig`) and the learnable weights (:class:`PCRNNWeights`) of a PC-RNN
(:mod:`pcaif_model.pcrnn`), with the notebook's initialisation and the checks a loaded model goes
through."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from pcaif_model.validation import check_array, check_finite_scalar, check_positive_int

__all__ = ["PCRNNConfig", "PCRNNWeights"]


@dataclass(frozen=True)
class PCRNNConfig:
    """Sizes and time constant of a PC-RNN.

    n_hidden: n, dimension of the hidden state h.
    n_causes: p, dimension of the hidden causes c (number of letters).
    n_out: k, output dimension (2 for oᵛ, number of joints for m).
    n_factors: d, factor dimension of the gain-field recurrence; 0 means n // 2 (the paper's choice).
    tau: τ, time constant of the leaky hidden-state dynamics (τ ≥ 1; τ = 1 is a plain RNN).
    """

    n_hidden: int = 100
    n_causes: int = 3
    n_out: int = 2
    n_factors: int = 0
    tau: float = 7.0

    def __post_init__(self) -> None:
        check_positive_int("n_hidden", self.n_hidden)
        check_positive_int("n_causes", self.n_causes)
        check_positive_int("n_out", self.n_out)
        if isinstance(self.n_factors, bool) or not isinstance(self.n_factors, (int, np.integer)):
            raise ValueError(f"n_factors (d) must be an integer, got {self.n_factors!r}")
        if self.n_factors < 0:
            raise ValueError(f"n_factors (d) must be > 0 (or 0 for n // 2), got {self.n_factors}")
        if self.n_factors == 0:
            if self.n_hidden < 2:
                raise ValueError("n_factors (d) = n // 2 would be 0: give n_hidden ≥ 2 or an explicit d")
            object.__setattr__(self, "n_factors", self.n_hidden // 2)
        # a Python float: a numpy float64 τ would turn a float32 model's steps into float64
        object.__setattr__(self, "tau", check_finite_scalar("tau", self.tau))
        if self.tau < 1.0:
            raise ValueError(f"tau (τ) must be ≥ 1 (the leak 1 − 1/τ must be in [0, 1)), got {self.tau}")

    @property
    def d(self) -> int:
        """The factor dimension d (n_factors, after 0 was replaced by n // 2)."""
        return int(self.n_factors)

    def to_dict(self) -> dict[str, Any]:
        return {
            "n_hidden": int(self.n_hidden),
            "n_causes": int(self.n_causes),
            "n_out": int(self.n_out),
            "n_factors": int(self.d),
            "tau": float(self.tau),
        }


@dataclass
class PCRNNWeights:
    """The learnable parameters, plus the initial hidden state shared by every trajectory."""

    w_out: np.ndarray  # (n, k)
    w_p: np.ndarray  # (n, d)
    w_f: np.ndarray  # (n, d)
    w_c: np.ndarray  # (p, d)
    h_init: np.ndarray  # (n,)

    NAMES = ("w_out", "w_p", "w_f", "w_c", "h_init")

    def __setattr__(self, name: str, value: Any) -> None:
        # Weights are replaced, never edited in place (read-only arrays): caches keyed on the
        # array object, like the PC-RNN's W_fᵀ/τ, stay valid. A replaced weight keeps its
        # precision (a float64 scalar in an update does not turn a float32 model into float64);
        # a new one is float32 if given so (see PCRNN.astype), float64 otherwise.
        if name in self.NAMES:
            old = self.__dict__.get(name)
            if old is not None:
                dtype = old.dtype
            else:
                dtype = np.float32 if getattr(value, "dtype", None) == np.float32 else np.float64
            arr = np.array(value, dtype=dtype, copy=True)
            arr.flags.writeable = False
        else:
            arr = value
        object.__setattr__(self, name, arr)

    @classmethod
    def initialise(cls, config: PCRNNConfig, rng: np.random.Generator) -> PCRNNWeights:
        """The notebook's initialisation (see docs): W_out ~ N(0,1)·5/n; W_p ~ N(0,1)·0.2/√d;
        W_f a copy of W_p; each of W_p, W_f then + N(0,1)/√d; W_c = d·softmax_d(0.5·N(0,1));
        h_init ~ N(0, 1)."""
        n, p, k, d = config.n_hidden, config.n_causes, config.n_out, config.d
        w_out = rng.standard_normal((n, k)) * 5.0 / n
        w_p = rng.standard_normal((n, d)) * 0.2 / np.sqrt(d)
        w_f = w_p.copy()
        w_p = w_p + rng.standard_normal((n, d)) / np.sqrt(d)
        w_f = w_f + rng.standard_normal((n, d)) / np.sqrt(d)
        logits = 0.5 * rng.standard_normal((p, d))
        e = np.exp(logits - logits.max(axis=1, keepdims=True))
        w_c = d * e / e.sum(axis=1, keepdims=True)
        h_init = rng.standard_normal(n)
        return cls(w_out=w_out, w_p=w_p, w_f=w_f, w_c=w_c, h_init=h_init)

    def check(self, config: PCRNNConfig) -> None:
        """Raise ValueError if a weight has the wrong shape for ``config`` or is not finite."""
        n, p, k, d = config.n_hidden, config.n_causes, config.n_out, config.d
        shapes = {"w_out": (n, k), "w_p": (n, d), "w_f": (n, d), "w_c": (p, d), "h_init": (n,)}
        for name, shape in shapes.items():
            check_array(name, getattr(self, name), shape, self.w_out.dtype)
        dtypes = {str(getattr(self, name).dtype) for name in self.NAMES}
        if len(dtypes) > 1:
            raise ValueError(f"the weights mix precisions ({', '.join(sorted(dtypes))}): give them one dtype")

    def copy(self) -> PCRNNWeights:
        return PCRNNWeights(**{name: getattr(self, name) for name in self.NAMES})

    def astype(self, dtype: np.dtype | type) -> PCRNNWeights:
        """A copy in float32 or float64."""
        return PCRNNWeights(**{name: getattr(self, name).astype(dtype) for name in self.NAMES})

    def as_dict(self) -> dict[str, np.ndarray]:
        return {name: getattr(self, name) for name in self.NAMES}
