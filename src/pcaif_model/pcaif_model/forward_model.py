"""The forward model the controller uses: the arm's analytic f, or a learned f̂ with its Jacobian.

Whatever maps motor commands to the visual plane for the controller is a :class:`ForwardModel`:
``forward_and_jacobian(m)`` gives f(m) (B, 2) and ∂f/∂m (B, 2, J). :class:`pcaif_model.arm.Arm` is
one (the analytic f); :class:`LearnedForwardModel` is the other, learned from what the arm did:

    f̂(m) = W₂ tanh(W₁ m + b₁) + b₂,        ∂f̂/∂m = W₂ diag(1 − tanh²(W₁ m + b₁)) W₁

a one-hidden-layer network trained by online stochastic gradient descent on ½‖f̂(uₜ) − yₜ‖² for
every executed command uₜ and the pen yₜ the arm reports (motor babbling first,
:mod:`pcaif_model.babbling`, then while writing, so it follows a change of the body). An MLP
rather than a PC network with local rules: the controller needs the exact Jacobian of f̂, which
one backward pass of a two-layer network gives in closed form; a feed-forward PC network relaxed
to equilibrium computes the same weight gradient (Whittington & Bogacz 2017) at the cost of an
inner relaxation loop per step.

Model files (``.npz``): the four arrays and a JSON ``meta`` entry (magic, format version, the
config, the arm the model was babbled on, training info), written atomically and validated on
load (shapes, finiteness, version) by :func:`load_forward_model`.
"""

from __future__ import annotations

import enum
import os
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from pcaif_model.arm import ArmConfig
from pcaif_model.npzfile import FileFormat, read_npz, write_npz
from pcaif_model.validation import check_array, check_finite_scalar, check_positive_int

__all__ = [
    "ADAPTATION_LR",
    "ForwardModel",
    "ForwardModelKind",
    "ForwardModelConfig",
    "LearnedForwardModel",
    "ForwardModelFile",
    "ForwardModelFileError",
    "save_forward_model",
    "load_forward_model",
]

FORMAT_VERSION = 1
MAGIC = "pcaif-forward-model"
FORMAT = FileFormat("forward model", MAGIC, FORMAT_VERSION,
                    other_hint="a PC-RNN model file? those are read with pcaif_model.models.load_model")
ARRAYS = ("w1", "b1", "w2", "b2")
# the online learning rate of f̂ while writing: the body experiment's choice on the training letters
# (grid 0.005, 0.01, 0.02, 0.05 with the shipped models; see docs/figures/body/body.json)
ADAPTATION_LR = 0.01


class ForwardModel(Protocol):
    """f and ∂f/∂m for motor commands m (B, J): the controller's model of the arm."""

    @property
    def n_joints(self) -> int: ...

    def forward_and_jacobian(self, m: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...


class ForwardModelKind(str, enum.Enum):
    """Which forward model the controller uses: the arm's kinematics, the learned network, or the
    arm's kinematics through the body's learned dynamics (:mod:`pcaif_model.body_dynamics`)."""

    ANALYTIC = "analytic"
    LEARNED = "learned"
    DYNAMICS = "dynamics"

    @classmethod
    def parse(cls, value: Any) -> ForwardModelKind:
        try:
            return cls(value)
        except ValueError:
            raise ValueError(f"forward_model must be one of {', '.join(k.value for k in cls)}, got {value!r}") from None


@dataclass(frozen=True)
class ForwardModelConfig:
    """n_joints: J, the inputs; n_hidden: tanh units; lr: step of the online SGD on ½‖f̂(u) − y‖²
    (mean over the batch; 0: frozen); init_scale: std of W₁ at initialisation (W₂ is scaled by
    1/√n_hidden); seed: of the initial weights."""

    n_joints: int = 3
    n_hidden: int = 64
    lr: float = 0.05
    init_scale: float = 1.0
    seed: int = 0

    def __post_init__(self) -> None:
        check_positive_int("n_joints", self.n_joints)
        check_positive_int("n_hidden", self.n_hidden)
        lr = check_finite_scalar("forward model lr", self.lr)
        if lr < 0:
            raise ValueError(f"forward model lr must be ≥ 0, got {lr}")
        scale = check_finite_scalar("init_scale", self.init_scale)
        if scale <= 0:
            raise ValueError(f"init_scale must be > 0, got {scale}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise ValueError(f"forward model seed must be an integer ≥ 0, got {self.seed!r}")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


class LearnedForwardModel:
    """f̂ and its Jacobian; :meth:`learn` takes one SGD step from observed (command, pen) pairs."""

    def __init__(self, config: ForwardModelConfig | None = None,
                 weights: dict[str, np.ndarray] | None = None) -> None:
        config = ForwardModelConfig() if config is None else config
        self.config = config
        j, h = config.n_joints, config.n_hidden
        shapes = {"w1": (h, j), "b1": (h,), "w2": (2, h), "b2": (2,)}
        if weights is None:
            rng = np.random.default_rng(config.seed)
            weights = {"w1": rng.standard_normal((h, j)) * config.init_scale,
                       "b1": rng.standard_normal(h) * config.init_scale,
                       "w2": rng.standard_normal((2, h)) / np.sqrt(h), "b2": np.zeros(2)}
        missing = [k for k in ARRAYS if k not in weights]
        if missing:
            raise ValueError(f"forward model weights lack {missing}")
        self.w = {k: check_array(f"forward model {k}", weights[k], shapes[k]).copy() for k in ARRAYS}
        self.updates = 0

    @property
    def n_joints(self) -> int:
        return self.config.n_joints

    def copy(self, lr: float | None = None) -> LearnedForwardModel:
        """An independent copy (with another online learning rate ``lr``, if given)."""
        config = self.config if lr is None else replace(self.config, lr=lr)
        out = LearnedForwardModel(config, self.w)
        out.updates = self.updates
        return out

    def forward(self, m: np.ndarray) -> np.ndarray:
        return self.forward_and_jacobian(m)[0]

    def forward_and_jacobian(self, m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """f̂(m) (B, 2) and ∂f̂/∂m (B, 2, J)."""
        m = check_array("motor command m", m, (None, self.n_joints))
        h = np.tanh(m @ self.w["w1"].T + self.w["b1"])
        y = h @ self.w["w2"].T + self.w["b2"]
        jac = np.einsum("oh,bh,hj->boj", self.w["w2"], 1.0 - h**2, self.w["w1"])
        return y, jac

    def learn(self, u: np.ndarray, pen: np.ndarray, lr: float | None = None) -> float:
        """One SGD step on the mean over the batch of ½‖f̂(uᵦ) − penᵦ‖²; returns that loss
        (before the step). ``lr`` overrides the config's."""
        u = check_array("executed command u", u, (None, self.n_joints))
        pen = check_array("observed pen", pen, (u.shape[0], 2))
        rate = self.config.lr if lr is None else check_finite_scalar("lr", lr)
        with np.errstate(over="ignore", invalid="ignore"):  # a diverged model is refused below
            h = np.tanh(u @ self.w["w1"].T + self.w["b1"])
            err = h @ self.w["w2"].T + self.w["b2"] - pen  # (B, 2)
            loss = float(0.5 * np.mean(np.sum(err**2, axis=1)))
        if not np.isfinite(loss):
            raise ValueError(f"the forward model diverged (loss {loss}): lower its learning rate (lr = {rate})")
        if rate > 0:
            n = u.shape[0]
            dh = (err @ self.w["w2"]) * (1.0 - h**2)  # (B, H)
            self.w["w2"] -= rate * (err.T @ h) / n
            self.w["b2"] -= rate * err.mean(axis=0)
            self.w["w1"] -= rate * (dh.T @ u) / n
            self.w["b1"] -= rate * dh.mean(axis=0)
            self.updates += 1
        return loss


class ForwardModelFileError(ValueError):
    """A forward-model file is missing, corrupt, of another format version or inconsistent."""


@dataclass
class ForwardModelFile:
    """A learned forward model, the arm it was babbled on and how it was trained."""

    model: LearnedForwardModel
    arm: ArmConfig
    info: dict[str, Any] = field(default_factory=dict[str, Any])


def save_forward_model(path: str | os.PathLike[str], ff: ForwardModelFile) -> Path:
    path = Path(path)
    if ff.model.n_joints != ff.arm.n_joints:
        raise ValueError(f"a forward model of {ff.model.n_joints} joints for an arm of {ff.arm.n_joints}")
    meta = {"magic": MAGIC, "format_version": FORMAT_VERSION, "config": ff.model.config.to_dict(),
            "arm": ff.arm.to_dict(), "info": ff.info}
    return write_npz(path, meta, {"w1": ff.model.w["w1"], "b1": ff.model.w["b1"], "w2": ff.model.w["w2"],
                                  "b2": ff.model.w["b2"]})


def load_forward_model(path: str | os.PathLike[str]) -> ForwardModelFile:
    """Read and validate a forward-model file (a clear :class:`ForwardModelFileError` otherwise)."""
    path = Path(path)
    arrays, meta = read_npz(path, ForwardModelFileError, FORMAT)
    try:
        config = ForwardModelConfig(**meta["config"])
        arm_meta: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in meta["arm"].items()}
        arm = ArmConfig(**arm_meta)
        model = LearnedForwardModel(config, {k: arrays[k] for k in ARRAYS if k in arrays})
    except (KeyError, TypeError, ValueError) as exc:
        raise ForwardModelFileError(f"{path}: inconsistent forward model file: {exc}") from None
    if config.n_joints != arm.n_joints:
        raise ForwardModelFileError(f"{path}: a forward model of {config.n_joints} joints for an arm of {arm.n_joints}")
    return ForwardModelFile(model=model, arm=arm, info=dict(meta.get("info") or {}))
