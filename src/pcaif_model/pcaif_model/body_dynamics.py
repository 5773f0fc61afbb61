"""A learned model of the body's dynamics, and the forward model that predicts the pen through it.

Over one step period the body goes from its joint state xₜ = (θₜ, θ̇ₜ) and the set-point cₜ it is
sent to xₜ₊₁. Position servos on a chain without gravity are close to linear in joint space, so
the model is linear, learned by least squares (ridge ``ridge``) on motor babbling with the body:

    x̂ₜ₊₁ = A·xₜ + B·cₜ + b,        cₜ = θ(mₜ) = offset + s·tanh(mₜ)

:class:`DynamicsForwardModel` is the controller's forward model through it: for a motor command m
it predicts the pen one step period after sending it, from the body's latest measured state,

    ô(m) = f(θ̂ₜ₊₁(m)),     θ̂ₜ₊₁(m) = A_θ·xₜ + B_θ·θ(m) + b_θ,     ∂ô/∂m = J_f(θ̂)·B_θ·diag(∂θ/∂m)

so the active-inference correction m*ₜ = mₜ − α_m·∇ₘ‖ô(mₜ) − T(oᵛₜ)‖² is computed on the predicted
consequence of the command being sent (:class:`~pcaif_model.controller.ActiveInferenceController`
runs unchanged). The runner tells it each new body state (:meth:`DynamicsForwardModel.observe`); the
controller node, the joint states the body sends (:mod:`aif_controller_node.body_states`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from pcaif_model.arm import Arm
from pcaif_model.babbling import BabblingConfig, babbling_commands
from pcaif_model.body import Body, BodyState, check_dt
from pcaif_model.validation import check_array, check_finite_scalar

__all__ = ["DynamicsConfig", "BodyDynamicsModel", "DynamicsForwardModel", "babble_dynamics"]


@dataclass(frozen=True)
class DynamicsConfig:
    """ridge: the least-squares regulariser (relative to the data's scale); babbling: the smooth
    random commands the body executes while the model is learned (streams × steps samples)."""

    ridge: float = 1e-8
    babbling: BabblingConfig = BabblingConfig(steps=3000, batch=16, spread=1.0, smoothness=0.9, pull=0.02)

    def __post_init__(self) -> None:
        if check_finite_scalar("ridge", self.ridge) < 0:
            raise ValueError(f"ridge must be ≥ 0, got {self.ridge}")
        if not isinstance(self.babbling, BabblingConfig):
            raise ValueError(f"babbling must be a BabblingConfig, got {self.babbling!r}")


class BodyDynamicsModel:
    """x̂ₜ₊₁ = A·xₜ + B·cₜ + b for one step period ``step_period`` (W = [A B b], (2J, 3J + 1))."""

    def __init__(self, n_joints: int, step_period: float, weights: np.ndarray | None = None) -> None:
        self.n_joints = int(n_joints)
        self.step_period = check_dt(step_period)
        j = self.n_joints
        self.w = (np.hstack([np.eye(2 * j, 2 * j), np.zeros((2 * j, j + 1))]) if weights is None
                  else check_array("dynamics weights", weights, (2 * j, 3 * j + 1)).copy())

    def _features(self, x: np.ndarray, c: np.ndarray) -> np.ndarray:
        return np.concatenate([x, c, np.ones((x.shape[0], 1))], axis=1)

    def fit(self, x: np.ndarray, c: np.ndarray, x_next: np.ndarray, ridge: float = 1e-8) -> float:
        """Least squares on samples (N, 2J), (N, J), (N, 2J); returns the RMS residual of θ (rad)."""
        j = self.n_joints
        x = check_array("joint states", x, (None, 2 * j))
        c = check_array("set-points", c, (x.shape[0], j))
        x_next = check_array("next joint states", x_next, (x.shape[0], 2 * j))
        phi = self._features(x, c)
        scale = np.abs(phi).max(axis=0) + 1e-12  # columns scaled to 1 for the ridge
        ps = phi / scale
        w = np.linalg.solve(ps.T @ ps + ridge * len(ps) * np.eye(ps.shape[1]), ps.T @ x_next)
        self.w = (w / scale[:, None]).T
        return float(np.sqrt(np.mean((phi @ self.w.T - x_next)[:, :j] ** 2)))

    def predict(self, x: np.ndarray, c: np.ndarray) -> np.ndarray:
        """x̂ₜ₊₁ (B, 2J) for states x (B, 2J) and set-points c (B, J)."""
        out: np.ndarray = self._features(x, c) @ self.w.T
        return out

    def to_dict(self) -> dict[str, Any]:
        return {"n_joints": self.n_joints, "step_period": self.step_period, "weights": self.w.tolist()}


def babble_dynamics(body: Body, arm: Arm, step_period: float, config: DynamicsConfig | None = None
                    ) -> tuple[BodyDynamicsModel, dict[str, Any]]:
    """Learn the body's dynamics by motor babbling: ``config.babbling.batch`` bodies execute smooth
    random commands, one set-point per step period; the first half of the streams fits the model,
    the second half measures it (RMS of the predicted θ, and of the pen through f, canvas units)."""
    config = DynamicsConfig() if config is None else config
    cfg = config.babbling
    j = arm.n_joints
    m = babbling_commands(cfg, j)  # (T, B, J)
    theta = body.joint_map.to_theta(m)
    state = body.reset(cfg.batch)
    xs, cs, nxt = [], [], []
    for t in range(cfg.steps):
        x = np.concatenate([state.position, state.velocity], axis=1)
        body.command(theta[t])
        state = body.advance(step_period)
        xs.append(x)
        cs.append(theta[t])
        nxt.append(np.concatenate([state.position, state.velocity], axis=1))
    half = cfg.batch // 2 if cfg.batch > 1 else 1
    X, C, N = (np.stack(a, axis=1) for a in (xs, cs, nxt))  # (B, T, ·)
    model = BodyDynamicsModel(j, step_period)
    fit_rms = model.fit(X[:half].reshape(-1, 2 * j), C[:half].reshape(-1, j), N[:half].reshape(-1, 2 * j),
                        config.ridge)
    held = slice(half, None) if cfg.batch > 1 else slice(None)
    xh, ch, nh = X[held].reshape(-1, 2 * j), C[held].reshape(-1, j), N[held].reshape(-1, 2 * j)
    pred = model.predict(xh, ch)
    theta_rms = float(np.sqrt(np.mean((pred[:, :j] - nh[:, :j]) ** 2)))
    pen_err = float(np.linalg.norm(arm.pen(pred[:, :j]) - arm.pen(nh[:, :j]), axis=1).mean())
    hold = float(np.linalg.norm(arm.pen(xh[:, :j]) - arm.pen(nh[:, :j]), axis=1).mean())
    return model, {"fit_rms_theta": fit_rms, "held_out_rms_theta": theta_rms, "held_out_pen_error": pen_err,
                   "held_out_pen_step": hold, "samples": int(X[:half].size // (2 * j)), "config": {
                       "ridge": config.ridge, "babbling": cfg.__dict__}}


class DynamicsForwardModel:
    """The pen one step period after sending m, predicted through the learned dynamics from the
    body's latest measured state (see the module's docstring); batched like the body."""

    def __init__(self, arm: Arm, dynamics: BodyDynamicsModel) -> None:
        if dynamics.n_joints != arm.n_joints:
            raise ValueError(f"a dynamics model of {dynamics.n_joints} joints for an arm of {arm.n_joints}")
        self.arm = arm
        self.dynamics = dynamics
        self._x: np.ndarray | None = None

    @property
    def n_joints(self) -> int:
        return self.arm.n_joints

    def observe(self, state: BodyState) -> None:
        """The body's state after the last step (or at rest): the start of the next prediction."""
        self.observe_joints(state.position, state.velocity)

    def observe_joints(self, position: np.ndarray, velocity: np.ndarray) -> None:
        """:meth:`observe` from the joints' positions and velocities (B, J) alone (what a body
        behind ros2_control sends on ``joint_states``)."""
        self._x = np.concatenate([position, velocity], axis=1)

    def forward_and_jacobian(self, m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self._x is None:
            raise RuntimeError("observe() the body's state before predicting through its dynamics")
        m = check_array("motor command m", m, (self._x.shape[0], self.n_joints))
        j = self.n_joints
        theta_next = self.dynamics.predict(self._x, self.arm.joint_map.to_theta(m))[:, :j]
        pen, jac_theta = self.arm.pen_and_jacobian(theta_next)
        b_theta = self.dynamics.w[:j, 2 * j: 3 * j]  # ∂θ̂ₜ₊₁/∂c
        jac = np.einsum("bik,kj->bij", jac_theta, b_theta) * self.arm.joint_map.dtheta_dm(m)[:, None, :]
        return pen, jac
