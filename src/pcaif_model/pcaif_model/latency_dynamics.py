"""The body's dynamics as a command meets it in real time: late in its step, on a body that holds
the set-point it was sent before.

In the graph in real time the command cₜ of step t reaches the body a latency L into the step
[Wₜ, Wₜ₊₁) (docs/graph.md#real-time: 2–9 ms at 10 ms a step on a loaded machine, and it varies from
step to step). Until then the body runs towards the set-point it holds, hₜ (the command before, or
an older one when that one missed its window). The linear model of :mod:`pcaif_model.body_dynamics`
is learned for one fixed latency and does not see hₜ, so its prediction is wrong when the command
comes later than it was babbled with. Here the model is, for each latency k physics steps
(k = 0 … K − 1, K = step period / physics step),

    x̂ₜ₊₁ = W_k·[θₜ, θ̇ₜ, τₜ, cₜ, 1],        x = (θ, θ̇),

with τₜ the joints' effort at Wₜ: a position servo's effort kp·(hₜ − θ) − kv·θ̇ says which set-point
the body holds, so the model needs no memory of the commands sent, and a missed command is seen as
it is. Every W_k is learned by least squares on one motor babbling whose commands arrive at a random
whole number of physics steps into each step (:class:`~pcaif_model.plant.LateBody` with a latency drawn each step).

:class:`LatencyForwardModel` is the controller's forward model through it: told the body's state
at the step's boundary (:meth:`~LatencyForwardModel.observe`) and when its command will reach the
body (:meth:`~LatencyForwardModel.expect`: the controller node, from the time elapsed since the
boundary and ``latency_margin``), it predicts the pen at the end of the step and its Jacobian.
"""

from __future__ import annotations

import numpy as np

from pcaif_model.arm import Arm
from pcaif_model.babbling import BabblingConfig, babbling_commands
from pcaif_model.body import Body, BodyState, check_dt
from pcaif_model.body_dynamics import DynamicsConfig
from pcaif_model.plant import LateBody
from pcaif_model.validation import check_array

__all__ = ["LatencyDynamicsModel", "babble_latency_dynamics", "LatencyForwardModel", "LATENCY_MARGIN"]

# s from the start of a step's control to its command reaching the body, in the graph on a loaded
# 2-core machine (the controller's computing and publishing, the transport; docs/graph.md)
LATENCY_MARGIN = 0.001


def _features(x: np.ndarray, c: np.ndarray) -> np.ndarray:
    return np.concatenate([x, c, np.ones((x.shape[0], 1))], axis=1)


class LatencyDynamicsModel:
    """W (K, 2J, 4J + 1): x̂ₜ₊₁ = W_k·[θ, θ̇, τ, c, 1] when the command comes k ``physics_step``
    s into the step of ``step_period`` s."""

    def __init__(self, n_joints: int, step_period: float, physics_step: float, weights: np.ndarray) -> None:
        self.n_joints = int(n_joints)
        self.step_period = check_dt(step_period)
        self.physics_step = check_dt(physics_step)
        k = int(round(self.step_period / self.physics_step))
        if k < 1 or abs(k * self.physics_step - self.step_period) > 1e-9:
            raise ValueError(f"a step period of {step_period} s is no whole number of physics steps of {physics_step} s")
        j = self.n_joints
        self.w = check_array("latency dynamics weights", weights, (k, 2 * j, 4 * j + 1)).copy()

    @property
    def latencies(self) -> int:
        """K: the latencies modelled, 0 … K − 1 physics steps."""
        return int(self.w.shape[0])

    def index(self, latency: float) -> int:
        """The model for a command ``latency`` s into the step: the nearest physics step, within 0 … K − 1."""
        return int(min(max(round(float(latency) / self.physics_step), 0), self.latencies - 1))

    def predict(self, x: np.ndarray, c: np.ndarray, latency: float) -> np.ndarray:
        """x̂ₜ₊₁ (B, 2J) from states x = (θ, θ̇, τ) (B, 3J) and set-points c (B, J)."""
        out: np.ndarray = _features(x, c) @ self.w[self.index(latency)].T
        return out

    def command_gain(self, latency: float) -> np.ndarray:
        """∂θ̂ₜ₊₁/∂c (J, J) for a command ``latency`` s into the step."""
        j = self.n_joints
        gain: np.ndarray = self.w[self.index(latency)][:j, 3 * j: 4 * j]
        return gain


def babble_latency_dynamics(body: Body, arm: Arm, step_period: float, physics_step: float,
                            config: DynamicsConfig | None = None) -> tuple[LatencyDynamicsModel, dict[str, float]]:
    """Learn :class:`LatencyDynamicsModel` by motor babbling on ``body`` (smooth random commands as
    in :func:`~pcaif_model.body_dynamics.babble_dynamics`, each arriving a latency drawn uniformly
    from 0 … K − 1 physics steps, seeded by the babbling's seed); the first half of the streams
    fits, the second measures (RMS of θ, rad; the pen through f, canvas units)."""
    config = DynamicsConfig() if config is None else config
    cfg: BabblingConfig = config.babbling
    j, dt = arm.n_joints, check_dt(step_period)
    k = int(round(dt / check_dt(physics_step)))
    lags = np.random.default_rng([int(cfg.seed), 17]).integers(0, k, size=cfg.steps)
    draws = iter(lags * physics_step)
    late = LateBody(body, lambda: float(next(draws)))
    theta = late.joint_map.to_theta(babbling_commands(cfg, j))  # (T, B, J)
    state = late.reset(cfg.batch)
    xs, nxt = [], []
    for t in range(cfg.steps):
        xs.append(np.concatenate([state.position, state.velocity, state.effort], axis=1))
        late.command(theta[t])
        state = late.advance(dt)
        nxt.append(np.concatenate([state.position, state.velocity], axis=1))
    X, N, C = np.stack(xs), np.stack(nxt), theta[: cfg.steps]  # (T, B, ·)
    half = cfg.batch // 2 if cfg.batch > 1 else 1
    held = slice(half, None) if cfg.batch > 1 else slice(None)
    w = np.zeros((k, 2 * j, 4 * j + 1))
    err_theta, err_pen = [], []
    for lag in range(k):
        at = lags == lag
        if not at.any():
            raise ValueError(f"babbling of {cfg.steps} steps drew no command {lag} physics steps late; babble longer")
        phi = _features(X[at, :half].reshape(-1, 3 * j), C[at, :half].reshape(-1, j))
        scale = np.abs(phi).max(axis=0) + 1e-12  # columns scaled to 1 for the ridge
        ps = phi / scale
        sol = np.linalg.solve(ps.T @ ps + config.ridge * len(ps) * np.eye(ps.shape[1]),
                              ps.T @ N[at, :half].reshape(-1, 2 * j))
        w[lag] = (sol / scale[:, None]).T
        pred = _features(X[at, held].reshape(-1, 3 * j), C[at, held].reshape(-1, j)) @ w[lag].T
        true = N[at, held].reshape(-1, 2 * j)
        err_theta.append(np.mean((pred[:, :j] - true[:, :j]) ** 2))
        err_pen.append(np.linalg.norm(arm.pen(pred[:, :j]) - arm.pen(true[:, :j]), axis=1).mean())
    model = LatencyDynamicsModel(j, dt, physics_step, w)
    return model, {"latency_held_out_rms_theta": float(np.sqrt(np.mean(err_theta))),
                   "latency_held_out_pen_error": float(np.mean(err_pen)), "latency_models": k}


class LatencyForwardModel:
    """The pen at the end of the step when the command m reaches the body the expected latency into
    it, through :class:`LatencyDynamicsModel` from the body's state at the step's boundary (batched
    like the body; the controller's :class:`~pcaif_model.controller.ForwardModel`)."""

    def __init__(self, arm: Arm, dynamics: LatencyDynamicsModel, latency: float = 0.0) -> None:
        if dynamics.n_joints != arm.n_joints:
            raise ValueError(f"a dynamics model of {dynamics.n_joints} joints for an arm of {arm.n_joints}")
        self.arm = arm
        self.dynamics = dynamics
        self.latency = float(latency)
        self._x: np.ndarray | None = None

    @property
    def n_joints(self) -> int:
        return self.arm.n_joints

    def expect(self, latency: float) -> None:
        """The next command reaches the body ``latency`` s into its step."""
        self.latency = float(latency)

    def observe(self, state: BodyState) -> None:
        """The body's state at the step's boundary: the start of the next prediction."""
        self.observe_joints(state.position, state.velocity, state.effort)

    def observe_joints(self, position: np.ndarray, velocity: np.ndarray, effort: np.ndarray) -> None:
        """:meth:`observe` from ros2_control's joint_states: positions, velocities, efforts (B, J)."""
        self._x = np.concatenate([position, velocity, effort], axis=1)

    def forward_and_jacobian(self, m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self._x is None:
            raise RuntimeError("observe() the body's state before predicting through its dynamics")
        m = check_array("motor command m", m, (self._x.shape[0], self.n_joints))
        j = self.n_joints
        theta_next = self.dynamics.predict(self._x, self.arm.joint_map.to_theta(m), self.latency)[:, :j]
        pen, jac_theta = self.arm.pen_and_jacobian(theta_next)
        jac = np.einsum("bik,kj->bij", jac_theta, self.dynamics.command_gain(self.latency)) \
            * self.arm.joint_map.dtheta_dm(m)[:, None, :]
        return pen, jac
